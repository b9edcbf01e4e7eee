// A scene: a TOML file checked against the schema (scene_schema.hpp), with --set overrides applied,
// defaults filled in and input files resolved. Any problem is an InputError of one line naming
// file:line (or the --set option), the key and what is wrong; nothing runs before a scene is valid.
#pragma once

#include "core/input/scene_schema.hpp"

#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace barchan {

class Scene {
 public:
  // Reads `path`, then applies each override "section.key=value" in order. Throws InputError.
  static Scene load(const std::string& path, const std::vector<std::string>& overrides = {});
  // As load, from TOML text; `source_name` stands for the file name in messages and paths resolve
  // against `base_dir`.
  static Scene parse(const std::string& text, const std::string& source_name,
                     const std::string& base_dir, const std::vector<std::string>& overrides = {});

  const std::string& name() const { return name_; }
  const std::string& source() const { return source_; }

  // True when a module section is present with enabled = true (false for absent sections).
  bool enabled(const std::string& section) const;

  // How many tables a repeated section ([[name]]) holds; table i's keys are "name[i].key".
  int instances(const std::string& section) const;
  static std::string instance(const std::string& section, int i);  // "name[i]"

  // Typed access by full key "section.key"; the key must be declared with that type.
  bool boolean(const std::string& key) const;
  std::int64_t integer(const std::string& key) const;
  double real(const std::string& key) const;
  // A real key with a stability guard: a value above `guard` is refused (InputError naming where
  // it was set, the guard, `why` and `allow_key`) unless the boolean `allow_key` is true.
  double guarded_real(const std::string& key, double guard, const std::string& allow_key,
                      const std::string& why) const;
  const std::string& text(const std::string& key) const;          // string and choice keys
  std::optional<std::string> path(const std::string& key) const;  // absolute, checked to exist

  // Where a key's value (or a section, given without a key) came from: "file:line", "--set ...",
  // "default"; for messages about values that are valid alone but not together.
  std::string origin(const std::string& key_or_section) const;

  // The resolved scene (every key with its value and where it came from) as TOML.
  std::string resolved_toml() const;

 private:
  struct Entry {
    SceneValue value;
    std::string origin;  // "file:line", "--set ..." or "default"
  };
  const Entry* find(const std::string& key, ValueType expected) const;

  std::string source_;
  std::string name_;
  std::set<std::string> present_sections_;
  std::map<std::string, std::string> section_origins_;  // also "name[i]" of repeated sections
  std::map<std::string, int> instances_;
  std::map<std::string, Entry> values_;

  friend class SceneBuilder;
};

// Closest candidate by edit distance, if close enough to be a plausible misspelling.
std::optional<std::string> did_you_mean(const std::string& word,
                                        const std::vector<std::string>& candidates);

}  // namespace barchan
