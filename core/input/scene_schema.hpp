// The scene schema: every section and key a scene may hold, declared once with its type, default,
// allowed values or range, unit and a one-line doc. The parser (scene.cpp) checks against it and
// `barchan params` prints it; nothing else in the code names a key that is not declared here.
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace barchan {

enum class ValueType { boolean, integer, real_number, string, choice, path };

// A scalar scene value. Integers stay integers; a real key also accepts an integer literal.
using SceneValue = std::variant<bool, std::int64_t, double, std::string>;

struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_inclusive = true;
  bool max_inclusive = true;
  bool contains(double x) const;
  std::string describe() const;  // "(0, 1]", ">= 1", ...
};

struct KeySpec {
  std::string section;
  std::string name;
  ValueType type;
  std::optional<SceneValue> default_value;  // none and !optional: the key is required
  bool optional = false;                    // may be absent with no default (e.g. an input file)
  Range range;                              // integer and real keys
  std::vector<std::string> choices;         // choice keys
  std::string unit;                         // SI unit, "" when dimensionless
  std::string doc;

  std::string full_name() const { return section + "." + name; }
  bool required() const { return !default_value && !optional; }
};

struct SectionSpec {
  std::string name;
  std::string doc;
  bool is_module;  // has an `enabled` key; absent or enabled = false means never constructed
  bool required;   // the scene must contain it
  // A list of tables, each written [[name]] (e.g. one per insertion region); its keys are read as
  // "name[i].key" with i counting from 1.
  bool repeated = false;
};

struct SceneSchema {
  std::vector<SectionSpec> sections;
  std::vector<KeySpec> keys;

  const SectionSpec* find_section(const std::string& name) const;
  const KeySpec* find_key(const std::string& section, const std::string& name) const;
  std::vector<const KeySpec*> keys_of(const std::string& section) const;
};

// The schema of this build.
const SceneSchema& scene_schema();

std::string type_name(ValueType type);
std::string format_value(const SceneValue& value);

// The documented schema as Markdown (what `barchan params` prints and docs/params.md holds).
std::string schema_reference_markdown(const SceneSchema& schema);

}  // namespace barchan
