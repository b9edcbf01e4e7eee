// Scene parsing and checking: TOML (toml++) against the schema, --set overrides, defaults, input
// files.
#include "core/input/scene.hpp"

#include "base/errors.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;

namespace barchan {

namespace {

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string suggestion(const std::string& word, const std::vector<std::string>& candidates,
                       const std::string& decorate_open = "'",
                       const std::string& decorate_close = "'") {
  const auto best = did_you_mean(word, candidates);
  return best ? fmt::format(" (did you mean {}{}{}?)", decorate_open, *best, decorate_close) : "";
}

std::string describe_node(const toml::node& node) {
  if (auto s = node.as_string()) return fmt::format("string \"{}\"", s->get());
  if (auto i = node.as_integer()) return fmt::format("integer {}", i->get());
  if (auto f = node.as_floating_point()) return fmt::format("real {}", f->get());
  if (auto b = node.as_boolean()) return fmt::format("boolean {}", b->get() ? "true" : "false");
  if (node.is_table()) return "a table";
  if (node.is_array()) return "an array";
  return "a date/time";
}

std::string expected_phrase(const KeySpec& key) {
  const std::string unit = key.unit.empty() ? "" : fmt::format(" ({})", key.unit);
  switch (key.type) {
    case ValueType::boolean:
      return "expected true or false";
    case ValueType::integer:
      return "expected an integer" + unit;
    case ValueType::real_number:
      return "expected a real number" + unit;
    case ValueType::string:
      return "expected a string";
    case ValueType::path:
      return "expected a file path (string)";
    case ValueType::choice: {
      std::string list;
      for (const auto& c : key.choices) list += (list.empty() ? "" : ", ") + c;
      return "expected one of: " + list;
    }
  }
  return "unexpected type";
}

// Converts one TOML value to the key's type and checks range and choices. `where` is "file:line" or
// "--set ...": every message starts with it and names the key.
// `shown` names the key in messages ("section.key", or "name[i].key" in a repeated section).
SceneValue convert(const KeySpec& key, const toml::node& node, const std::string& where,
                   const std::string& shown) {
  const auto fail = [&](const std::string& what) {
    return InputError(fmt::format("{}: {}: {}", where, shown, what));
  };
  const auto wrong_type = [&] {
    return fail(fmt::format("{}, got {}", expected_phrase(key), describe_node(node)));
  };
  const auto check_range = [&](double x, const std::string& as_written) {
    // No key takes an infinity or a NaN: an "unbounded" range means any finite value.
    if (!std::isfinite(x)) throw fail(fmt::format("{} is not a finite number", as_written));
    if (!key.range.contains(x))
      throw fail(fmt::format("{} is out of range {}{}", as_written, key.range.describe(),
                             key.unit.empty() ? "" : " " + key.unit));
  };
  switch (key.type) {
    case ValueType::boolean:
      if (auto b = node.as_boolean()) return b->get();
      throw wrong_type();
    case ValueType::integer:
      if (auto i = node.as_integer()) {
        check_range(static_cast<double>(i->get()), std::to_string(i->get()));
        return static_cast<std::int64_t>(i->get());
      }
      throw wrong_type();
    case ValueType::real_number: {
      double x;
      if (auto f = node.as_floating_point())
        x = f->get();
      else if (auto i = node.as_integer())
        x = static_cast<double>(i->get());
      else
        throw wrong_type();
      check_range(x, fmt::format("{:g}", x));
      return x;
    }
    case ValueType::string:
    case ValueType::path:
      if (auto s = node.as_string()) {
        if (key.type == ValueType::path && s->get().empty()) throw fail("empty path");
        return std::string(s->get());
      }
      throw wrong_type();
    case ValueType::choice:
      if (auto s = node.as_string()) {
        const std::string value(s->get());
        if (std::find(key.choices.begin(), key.choices.end(), value) == key.choices.end())
          throw fail(fmt::format("'{}' is not allowed, {}{}", value, expected_phrase(key),
                                 suggestion(value, key.choices)));
        return value;
      }
      throw wrong_type();
  }
  throw wrong_type();
}

std::vector<std::string> section_names(const SceneSchema& schema) {
  std::vector<std::string> names;
  for (const auto& s : schema.sections) names.push_back(s.name);
  return names;
}

std::vector<std::string> key_names(const SceneSchema& schema, const std::string& section) {
  std::vector<std::string> names;
  for (const KeySpec* k : schema.keys_of(section)) names.push_back(k->name);
  return names;
}

std::vector<std::string> full_key_names(const SceneSchema& schema) {
  std::vector<std::string> names;
  for (const auto& k : schema.keys) names.push_back(k.full_name());
  return names;
}

std::string location(const std::string& source, const toml::source_region& region) {
  return fmt::format("{}:{}", source, region.begin.line);
}

// "name[i]" -> ("name", i); a plain section name -> (name, 0); a malformed index -> (name, -1).
std::pair<std::string, int> split_instance(const std::string& section) {
  const auto open = section.find('[');
  if (open == std::string::npos) return {section, 0};
  const std::string name = section.substr(0, open);
  const std::string index = section.substr(open + 1);
  if (index.size() < 2 || index.back() != ']') return {name, -1};
  const std::string digits = index.substr(0, index.size() - 1);
  if (digits.empty() || digits.size() > 6 ||
      digits.find_first_not_of("0123456789") != std::string::npos)
    return {name, -1};
  return {name, std::stoi(digits)};
}

}  // namespace

std::optional<std::string> did_you_mean(const std::string& word,
                                        const std::vector<std::string>& candidates) {
  std::optional<std::string> best;
  std::size_t best_distance = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_distance) {
      best_distance = d;
      best = c;
    }
  }
  return best;
}

// Assembles a Scene step by step: file values, overrides, defaults, files, cross-key checks.
class SceneBuilder {
 public:
  SceneBuilder(std::string source, fs::path base_dir)
      : schema_(scene_schema()), base_dir_(std::move(base_dir)) {
    scene_.source_ = std::move(source);
  }

  void read_document(const std::string& text) {
    toml::table document;
    try {
      document = toml::parse(text, scene_.source_);
    } catch (const toml::parse_error& e) {
      throw InputError(fmt::format("{}:{}:{}: TOML syntax error: {}", scene_.source_,
                                   e.source().begin.line, e.source().begin.column,
                                   e.description()));
    }
    for (auto&& [section_key, section_node] : document) {
      const std::string section(section_key.str());
      const std::string where = location(scene_.source_, section_key.source());
      const SectionSpec* spec = schema_.find_section(section);
      if (spec && spec->repeated) {
        const toml::array* tables = section_node.as_array();
        if (!tables || !tables->is_array_of_tables())
          throw InputError(fmt::format("{}: [{}] is a list of tables: write each one as [[{}]]",
                                       where, section, section));
        scene_.present_sections_.insert(section);
        int index = 0;
        for (auto&& table : *tables) {
          const std::string instance = Scene::instance(section, ++index);
          scene_.section_origins_[instance] = location(scene_.source_, table.source());
          read_table(section, instance, *table.as_table());
        }
        scene_.instances_[section] = index;
        continue;
      }
      if (spec && section_node.is_array())
        throw InputError(fmt::format("{}: [{}] is a single table: write it as [{}], not [[{}]]",
                                     where, section, section, section));
      if (!section_node.is_table()) {
        throw InputError(
            fmt::format("{}: key '{}' is outside any section: scene keys belong in a [section]{}",
                        where, section, suggestion(section, full_key_names(schema_))));
      }
      if (!spec)
        throw InputError(fmt::format("{}: unknown section [{}]{}", where, section,
                                     suggestion(section, section_names(schema_), "[", "]")));
      scene_.present_sections_.insert(section);
      scene_.section_origins_[section] = where;
      read_table(section, section, *section_node.as_table());
    }
  }

  // The keys of one table of `section`, stored as "instance.key" (instance: the section name, or
  // "name[i]" for table i of a repeated section).
  void read_table(const std::string& section, const std::string& instance,
                  const toml::table& table) {
    for (auto&& [key_key, value_node] : table) {
      const std::string name(key_key.str());
      const std::string key_where = location(scene_.source_, key_key.source());
      const KeySpec* key = schema_.find_key(section, name);
      if (!key)
        throw InputError(
            fmt::format("{}: unknown key '{}.{}'{}", key_where, instance, name,
                        suggestion(name, key_names(schema_, section), "'" + instance + ".", "'")));
      set(instance, *key, convert(*key, value_node, key_where, instance + "." + name), key_where);
    }
  }

  void apply_override(const std::string& option) {
    const std::string where = "--set " + option;
    const auto equals = option.find('=');
    const auto dot = option.find('.');
    if (equals == std::string::npos || dot == std::string::npos || dot > equals)
      throw InputError(fmt::format("{}: expected section.key=value", where));
    const std::string instance = option.substr(0, dot);
    const std::string name = option.substr(dot + 1, equals - dot - 1);
    const std::string value_text = option.substr(equals + 1);
    const auto [section, index] = split_instance(instance);
    const SectionSpec* spec = schema_.find_section(section);
    if (!spec)
      throw InputError(fmt::format("{}: unknown section [{}]{}", where, section,
                                   suggestion(section, section_names(schema_), "[", "]")));
    const int tables = scene_.instances(section);
    if (spec->repeated && tables == 0)
      throw InputError(fmt::format("{}: the scene has no [[{}]] table to set", where, section));
    if (spec->repeated && (index < 1 || index > tables))
      throw InputError(
          fmt::format("{}: say which [[{}]] table to set, as {}[i].{} with i from 1 to {}", where,
                      section, section, name, tables));
    if (!spec->repeated && index != 0)
      throw InputError(
          fmt::format("{}: [{}] is a single table; write {}.{}", where, section, section, name));
    const KeySpec* key = schema_.find_key(section, name);
    if (!key)
      throw InputError(
          fmt::format("{}: unknown key '{}.{}'{}", where, instance, name,
                      suggestion(name, key_names(schema_, section), "'" + instance + ".", "'")));

    // The value is read as TOML; text keys also take it bare (--set run.name=my_run).
    toml::table parsed;
    bool parsed_ok = true;
    try {
      parsed = toml::parse("v = " + value_text);
    } catch (const toml::parse_error&) {
      parsed_ok = false;
    }
    const bool text_key = key->type == ValueType::string || key->type == ValueType::choice ||
                          key->type == ValueType::path;
    const toml::node* node = parsed_ok ? parsed.get("v") : nullptr;
    toml::value<std::string> bare(value_text);
    if (text_key && (!node || !node->is_string())) node = &bare;
    if (!node)
      throw InputError(fmt::format("{}: {}.{}: {}, got '{}'", where, instance, name,
                                   expected_phrase(*key), value_text));
    scene_.present_sections_.insert(section);
    scene_.section_origins_.emplace(instance, where);
    set(instance, *key, convert(*key, *node, where, instance + "." + name), where,
        /*relative_to_cwd=*/true);
  }

  Scene finish() {
    for (const auto& section : schema_.sections) {
      const bool present = scene_.present_sections_.count(section.name) > 0;
      if (section.required && !present)
        throw InputError(fmt::format("{}:1: missing required section [{}] ({})", scene_.source_,
                                     section.name, section.doc));
      if (!present && section.is_module) {
        scene_.values_[section.name + ".enabled"] = {false, "section absent"};
        continue;
      }
      if (section.repeated) {
        for (int i = 1; i <= scene_.instances(section.name); ++i)
          fill_defaults(section, Scene::instance(section.name, i));
      } else {
        fill_defaults(section, section.name);
      }
    }
    check_input_files();
    check_relations();
    auto& name = scene_.values_
                     .try_emplace("run.name", Entry{fs::path(scene_.source_).stem().string(),
                                                    "scene file name"})
                     .first->second;
    scene_.name_ = std::get<std::string>(name.value);
    if (scene_.name_.empty() || scene_.name_ == "." || scene_.name_ == ".." ||
        scene_.name_.find('/') != std::string::npos)
      throw InputError(fmt::format("{}: run.name: '{}' cannot name an output directory",
                                   name.origin, scene_.name_));
    return std::move(scene_);
  }

 private:
  // Defaults of every key of one table not given; a missing required key is an error.
  void fill_defaults(const SectionSpec& section, const std::string& instance) {
    const auto origin = scene_.section_origins_.find(instance);
    const std::string where =
        origin != scene_.section_origins_.end() ? origin->second : scene_.source_ + ":1";
    for (const KeySpec* key : schema_.keys_of(section.name)) {
      const std::string stored = instance + "." + key->name;
      if (scene_.values_.count(stored)) continue;
      if (key->default_value) {
        scene_.values_[stored] = {*key->default_value, "default"};
      } else if (key->required()) {
        const std::string table = section.repeated ? fmt::format("[[{}]] table {}", section.name,
                                                                 split_instance(instance).second)
                                                   : "[" + section.name + "]";
        throw InputError(fmt::format("{}: missing required key '{}' in {} ({}{})", where, stored,
                                     table, key->doc, key->unit.empty() ? "" : ", " + key->unit));
      }
    }
  }

  void set(const std::string& instance, const KeySpec& key, SceneValue value,
           const std::string& where, bool relative_to_cwd = false) {
    if (key.type == ValueType::path) {
      const fs::path given(std::get<std::string>(value));
      const fs::path base = relative_to_cwd ? fs::current_path() : base_dir_;
      value = fs::absolute(given.is_absolute() ? given : base / given).lexically_normal().string();
    }
    scene_.values_[instance + "." + key.name] = {std::move(value), where};
  }

  // Every file a scene names must exist, whether or not the module reading it is enabled.
  void check_input_files() const {
    for (const auto& key : schema_.keys) {
      if (key.type != ValueType::path) continue;
      const auto it = scene_.values_.find(key.full_name());
      if (it == scene_.values_.end()) continue;
      const auto& file = std::get<std::string>(it->second.value);
      if (!fs::is_regular_file(file))
        throw InputError(fmt::format("{}: {}: file '{}' does not exist", it->second.origin,
                                     key.full_name(), file));
    }
  }

  void check_fluid_relations() const {
    const auto text_of = [&](const char* k) {
      return std::get<std::string>(scene_.values_.at(k).value);
    };
    const auto real_of = [&](const char* k) {
      return std::get<double>(scene_.values_.at(k).value);
    };
    if (real_of("fluid.top_velocity") != 0 && text_of("fluid.top") != "no_slip")
      throw InputError(
          fmt::format("{}: fluid.top_velocity moves the top wall, which needs fluid.top = "
                      "\"no_slip\" (it is \"{}\")",
                      scene_.values_.at("fluid.top_velocity").origin, text_of("fluid.top")));
    if (real_of("fluid.stretching") > 0 && text_of("fluid.top") != "no_slip" &&
        text_of("fluid.bottom") != "no_slip")
      throw InputError(
          fmt::format("{}: fluid.stretching clusters cells at the no-slip walls, but both "
                      "fluid.bottom and fluid.top are free_slip (set stretching = 0)",
                      scene_.values_.at("fluid.stretching").origin));
  }

  void check_relations() const {
    if (scene_.instances("insert") > 0 && !scene_.enabled("grains"))
      throw InputError(
          fmt::format("{}: [[insert]] places grains but [grains] is {}",
                      scene_.section_origins_.at(Scene::instance("insert", 1)),
                      scene_.present_sections_.count("grains") ? "disabled" : "absent"));
    if (scene_.enabled("fluid")) check_fluid_relations();
    if (!scene_.enabled("grains")) return;
    if (scene_.enabled("fluid") &&
        std::get<std::string>(scene_.values_.at("grains.still_water").value) != "none")
      throw InputError(fmt::format(
          "{}: grains.still_water is for settling without a fluid; with [fluid] enabled the "
          "coupling gives the water's forces (set grains.still_water = \"none\")",
          scene_.values_.at("grains.still_water").origin));
    const auto real_of = [&](const char* k) {
      return std::get<double>(scene_.values_.at(k).value);
    };
    const double lo = real_of("grains.diameter_min"), mean = real_of("grains.diameter_mean"),
                 hi = real_of("grains.diameter_max");
    if (!(lo <= mean && mean <= hi))
      throw InputError(fmt::format(
          "{}: grains.diameter_mean: {:g} m must lie within [diameter_min, diameter_max] = "
          "[{:g}, {:g}] m",
          scene_.values_.at("grains.diameter_mean").origin, mean, lo, hi));
  }

  const SceneSchema& schema_;
  fs::path base_dir_;
  Scene scene_;
  using Entry = Scene::Entry;
};

Scene Scene::parse(const std::string& text, const std::string& source_name,
                   const std::string& base_dir, const std::vector<std::string>& overrides) {
  SceneBuilder builder(source_name, base_dir);
  builder.read_document(text);
  for (const auto& o : overrides) builder.apply_override(o);
  return builder.finish();
}

Scene Scene::load(const std::string& path, const std::vector<std::string>& overrides) {
  if (!fs::exists(path)) throw InputError(fmt::format("scene file '{}' does not exist", path));
  if (!fs::is_regular_file(path))
    throw InputError(fmt::format("scene file '{}' is not a regular file", path));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("scene file '{}' cannot be read", path));
  std::ostringstream text;
  text << in.rdbuf();
  return parse(text.str(), path, fs::absolute(path).parent_path().string(), overrides);
}

bool Scene::enabled(const std::string& section) const {
  const auto it = values_.find(section + ".enabled");
  return it != values_.end() && std::get<bool>(it->second.value);
}

int Scene::instances(const std::string& section) const {
  const auto it = instances_.find(section);
  return it == instances_.end() ? 0 : it->second;
}

std::string Scene::instance(const std::string& section, int i) {
  return fmt::format("{}[{}]", section, i);
}

const Scene::Entry* Scene::find(const std::string& key, ValueType expected) const {
  const auto dot = key.find('.');
  const KeySpec* spec =
      dot == std::string::npos
          ? nullptr
          : scene_schema().find_key(split_instance(key.substr(0, dot)).first, key.substr(dot + 1));
  const bool text_like = [&] {
    if (!spec) return false;
    if (expected == ValueType::string)
      return spec->type == ValueType::string || spec->type == ValueType::choice;
    return spec->type == expected;
  }();
  if (!text_like)
    throw std::logic_error("scene key '" + key + "' is not declared as " + type_name(expected));
  const auto it = values_.find(key);
  return it == values_.end() ? nullptr : &it->second;
}

bool Scene::boolean(const std::string& key) const {
  const Entry* e = find(key, ValueType::boolean);
  if (!e) throw std::logic_error("scene key '" + key + "' read from a section that is absent");
  return std::get<bool>(e->value);
}

std::int64_t Scene::integer(const std::string& key) const {
  const Entry* e = find(key, ValueType::integer);
  if (!e) throw std::logic_error("scene key '" + key + "' read from a section that is absent");
  return std::get<std::int64_t>(e->value);
}

double Scene::real(const std::string& key) const {
  const Entry* e = find(key, ValueType::real_number);
  if (!e) throw std::logic_error("scene key '" + key + "' read from a section that is absent");
  return std::get<double>(e->value);
}

double Scene::guarded_real(const std::string& key, double guard, const std::string& allow_key,
                           const std::string& why) const {
  const double value = real(key);
  if (value > guard && !boolean(allow_key))
    throw InputError(fmt::format("{}: {} = {:g} is above {:g} ({}; {} = true runs anyway)",
                                 origin(key), key, value, guard, why, allow_key));
  return value;
}

const std::string& Scene::text(const std::string& key) const {
  const Entry* e = find(key, ValueType::string);
  if (!e) throw std::logic_error("scene key '" + key + "' has no value");
  return std::get<std::string>(e->value);
}

std::optional<std::string> Scene::path(const std::string& key) const {
  const Entry* e = find(key, ValueType::path);
  if (!e) return std::nullopt;
  return std::get<std::string>(e->value);
}

std::string Scene::origin(const std::string& key_or_section) const {
  if (const auto v = values_.find(key_or_section);
      v != values_.end() && v->second.origin != "default")
    return v->second.origin;
  const std::string section = key_or_section.substr(0, key_or_section.find('.'));
  if (const auto s = section_origins_.find(section); s != section_origins_.end()) return s->second;
  return source_;
}

std::string Scene::resolved_toml() const {
  std::ostringstream out;
  out << "# Resolved scene '" << name_ << "' from " << source_
      << ": every value in force, with where it came from.\n";
  const auto write_table = [&](const std::string& header, const SectionSpec& section,
                               const std::string& instance) {
    bool header_written = false;
    for (const KeySpec* key : scene_schema().keys_of(section.name)) {
      const auto it = values_.find(instance + "." + key->name);
      if (it == values_.end()) continue;
      if (!header_written) {
        out << "\n" << header << "\n";
        header_written = true;
      }
      out << key->name << " = " << format_value(it->second.value) << "  # " << it->second.origin
          << "\n";
    }
  };
  for (const auto& section : scene_schema().sections) {
    if (section.repeated)
      for (int i = 1; i <= instances(section.name); ++i)
        write_table("[[" + section.name + "]]", section, instance(section.name, i));
    else
      write_table("[" + section.name + "]", section, section.name);
  }
  return out.str();
}

}  // namespace barchan
