// Scene parsing against the schema: every error kind names file:line and the key; overrides,
// defaults, modules and the schema reference.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "core/input/scene.hpp"
#include "core/input/scene_schema.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

using namespace barchan;
using Catch::Matchers::Contains;

namespace {

const char* minimal = R"([run]
end_time = 1e-3
dt = 1e-4
)";

std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    Scene::parse(text, "cases/test.toml", ".", overrides);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("a minimal scene takes defaults and leaves modules off", "[scene]") {
  const Scene scene = Scene::parse(minimal, "cases/tiny.toml", ".");
  CHECK(scene.name() == "tiny");
  CHECK(scene.real("run.end_time") == 1e-3);
  CHECK(scene.real("domain.lx") == 0.4);
  CHECK(scene.integer("output.timeseries_every") == 1);
  CHECK_FALSE(scene.enabled("fluid"));
  CHECK_FALSE(scene.enabled("grains"));
  CHECK_FALSE(scene.enabled("coupling"));
}

TEST_CASE("a present module section is enabled unless it says otherwise", "[scene]") {
  CHECK(Scene::parse(std::string(minimal) + "[fluid]\n", "s.toml", ".").enabled("fluid"));
  CHECK_FALSE(Scene::parse(std::string(minimal) + "[fluid]\nenabled = false\n", "s.toml", ".")
                  .enabled("fluid"));
}

TEST_CASE("unknown key names file:line, the key and a suggestion", "[scene]") {
  const auto message = error_of(std::string(minimal) + "[fluid]\nviscosty = 1e-6\n");
  CHECK_THAT(message, Contains("cases/test.toml:5:"));
  CHECK_THAT(message, Contains("unknown key 'fluid.viscosty'"));
  CHECK_THAT(message, Contains("did you mean 'fluid.viscosity'?"));
}

TEST_CASE("unknown section and keys outside sections are errors", "[scene]") {
  const auto section = error_of(std::string(minimal) + "[fluidd]\n");
  CHECK_THAT(section, Contains("cases/test.toml:4:"));
  CHECK_THAT(section, Contains("unknown section [fluidd] (did you mean [fluid]?)"));
  const auto loose = error_of(std::string("dt = 1\n") + minimal);
  CHECK_THAT(loose, Contains("cases/test.toml:1:"));
  CHECK_THAT(loose, Contains("outside any section"));
}

TEST_CASE("wrong type names the key, the expected and the given type", "[scene]") {
  const auto message = error_of("[run]\nend_time = \"long\"\ndt = 1e-4\n");
  CHECK_THAT(message, Contains("cases/test.toml:2:"));
  CHECK_THAT(message, Contains("run.end_time"));
  CHECK_THAT(message, Contains("expected a real number (s), got string \"long\""));
  CHECK_THAT(error_of(std::string(minimal) + "[output]\ntimeseries_every = 1.5\n"),
             Contains("expected an integer"));
  CHECK_THAT(error_of(std::string(minimal) + "[fluid]\nenabled = 1\n"),
             Contains("expected true or false, got integer 1"));
  CHECK_THAT(error_of(std::string(minimal) + "[fluid]\ndensity = [1, 2]\n"),
             Contains("got an array"));
}

TEST_CASE("integer literals are accepted for real keys", "[scene]") {
  const Scene scene = Scene::parse("[run]\nend_time = 2\ndt = 1\n", "s.toml", ".");
  CHECK(scene.real("run.end_time") == 2.0);
}

TEST_CASE("out of range names the key, the value and the range", "[scene]") {
  const auto message = error_of("[run]\nend_time = 1e-3\ndt = -1e-4\n");
  CHECK_THAT(message, Contains("cases/test.toml:3:"));
  CHECK_THAT(message, Contains("run.dt: -0.0001 is out of range (0, 1] s"));
  CHECK_THAT(error_of(std::string(minimal) + "[coupling]\ndrag = \"stokes\"\n"),
             Contains("'stokes' is not allowed, expected one of: di_felice, schiller_naumann"));
}

TEST_CASE("an infinity or a NaN is refused for every real key, in a file and by --set", "[scene]") {
  const auto message = error_of("[run]\nend_time = inf\ndt = 1e-4\n");
  CHECK_THAT(message, Contains("cases/test.toml:2:") &&
                          Contains("run.end_time: inf is not a finite number"));
  CHECK_THAT(error_of(minimal, {"domain.lx=-inf"}),
             Contains("domain.lx: -inf is not a finite number"));
  CHECK_THAT(error_of(minimal, {"fluid.density=nan"}),
             Contains("fluid.density: nan is not a finite number"));
  int real_keys = 0;
  for (const KeySpec& key : scene_schema().keys) {
    const SectionSpec* section = scene_schema().find_section(key.section);
    if (key.type != ValueType::real_number || section->repeated) continue;
    ++real_keys;
    INFO(key.full_name());
    CHECK_THAT(error_of(minimal, {key.full_name() + "=inf"}),
               Contains(key.full_name() + ": inf is not a finite number"));
  }
  CHECK(real_keys >= 40);  // the loop did visit the schema's real keys (47 of them today)
}

namespace {

// The values just past a range's finite ends, and its inclusive ends themselves: an exclusive end
// is the first refused value; past an inclusive end, the next representable value (the next
// integer for an integer key).
struct RangeProbe {
  double value;
  bool refused;
};
std::vector<RangeProbe> range_probes(const KeySpec& key) {
  const bool integer = key.type == ValueType::integer;
  std::vector<RangeProbe> probes;
  const auto probe_end = [&](double end, bool inclusive, double outward) {
    if (!std::isfinite(end)) return;
    if (!inclusive) {
      probes.push_back({end, true});
      return;
    }
    probes.push_back({end, false});
    probes.push_back({integer ? end + outward : std::nextafter(end, outward * HUGE_VAL), true});
  };
  probe_end(key.range.min, key.range.min_inclusive, -1);
  probe_end(key.range.max, key.range.max_inclusive, +1);
  return probes;
}

std::string written(const KeySpec& key, double value) {
  return key.type == ValueType::integer ? std::to_string(static_cast<std::int64_t>(value))
                                        : fmt::format("{:.17g}", value);
}

// How many [[name]] tables a scene file holds.
int tables_in(const std::string& text, const std::string& section) {
  int n = 0;
  for (std::size_t at = 0; (at = text.find("[[" + section + "]]", at)) != std::string::npos; ++at)
    n += at == 0 || text[at - 1] == '\n';
  return n;
}

}  // namespace

// Issue 17's corpus, generated from the schema so that a new key is covered without a new test:
// every numeric key of every shipped scene (each [[insert]] table's keys too) is set to inf, -inf,
// nan and to the first value past each finite end of its range, and each is refused with one line
// that names the option and the key; an inclusive end itself is not refused as out of range.
TEST_CASE("every numeric key of every shipped scene refuses non-finite and out-of-range values",
          "[scene]") {
  const std::filesystem::path cases = std::filesystem::path(BARCHAN_SOURCE_DIR) / "cases";
  int scenes = 0, refusals = 0;
  for (const auto& entry : std::filesystem::directory_iterator(cases)) {
    if (entry.path().extension() != ".toml") continue;
    ++scenes;
    std::ifstream in(entry.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string file = entry.path().string();
    const auto load_error = [&](const std::string& option) {
      try {
        Scene::load(file, {option});
      } catch (const InputError& e) {
        return std::string(e.what());
      }
      return std::string();
    };
    for (const KeySpec& key : scene_schema().keys) {
      if (key.type != ValueType::real_number && key.type != ValueType::integer) continue;
      std::vector<std::string> shown_names;
      if (scene_schema().find_section(key.section)->repeated) {
        for (int i = 1; i <= tables_in(text, key.section); ++i)
          shown_names.push_back(Scene::instance(key.section, i) + "." + key.name);
      } else {
        shown_names.push_back(key.full_name());
      }
      for (const std::string& shown : shown_names) {
        for (const char* bad : {"inf", "-inf", "nan"}) {
          const std::string option = shown + "=" + bad;
          const std::string message = load_error(option);
          INFO(file << ": --set " << option << " gave: " << message);
          CHECK_THAT(message, Contains("--set " + option + ": " + shown + ": "));
          CHECK(message.find('\n') == std::string::npos);
          if (key.type == ValueType::real_number)
            CHECK_THAT(message, Contains(std::string(bad) + " is not a finite number"));
          ++refusals;
        }
        for (const RangeProbe& probe : range_probes(key)) {
          const std::string option = shown + "=" + written(key, probe.value);
          const std::string message = load_error(option);
          INFO(file << ": --set " << option << " gave: " << message);
          if (probe.refused) {
            CHECK_THAT(message, Contains("--set " + option + ": " + shown + ": ") &&
                                    Contains(" is out of range " + key.range.describe()));
            CHECK(message.find('\n') == std::string::npos);
            ++refusals;
          } else {
            const bool out_of_range = message.find(shown + ": ") != std::string::npos &&
                                      message.find("is out of range") != std::string::npos;
            CHECK_FALSE(out_of_range);
          }
        }
      }
    }
  }
  CHECK(scenes >= 14);  // cases/ holds the shipped scenes
  INFO("refusals: " << refusals);
  CHECK(refusals > 14 * 150);
}

TEST_CASE("missing required key or section is named with where it belongs", "[scene]") {
  const auto key = error_of("# a comment\n[run]\nend_time = 1e-3\n");
  CHECK_THAT(key, Contains("cases/test.toml:2:"));
  CHECK_THAT(key, Contains("missing required key 'run.dt'"));
  const auto section = error_of("[domain]\nlx = 1\n");
  CHECK_THAT(section, Contains("cases/test.toml:1:"));
  CHECK_THAT(section, Contains("missing required section [run]"));
}

TEST_CASE("a file the scene names must exist, relative to the scene", "[scene]") {
  const auto dir = std::filesystem::temp_directory_path() / "barchan_test_scene_files";
  std::filesystem::create_directories(dir);
  { std::ofstream(dir / "field.h5") << "x"; }
  const std::string text = std::string(minimal) + "[fluid]\nenabled = false\ninitial_field = ";
  const Scene ok = Scene::parse(text + "\"field.h5\"\n", "s.toml", dir.string());
  CHECK(*ok.path("fluid.initial_field") == (dir / "field.h5").string());
  std::string message;
  try {
    Scene::parse(text + "\"nothere.h5\"\n", "cases/test.toml", dir.string());
  } catch (const InputError& e) {
    message = e.what();
  }
  CHECK_THAT(message, Contains("cases/test.toml:6:"));
  CHECK_THAT(message, Contains("fluid.initial_field: file '"));
  CHECK_THAT(message, Contains("nothere.h5' does not exist"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("TOML syntax errors give file:line:column", "[scene]") {
  const auto message = error_of("[run]\nend_time = = 1\n");
  CHECK_THAT(message, Contains("cases/test.toml:2:"));
  CHECK_THAT(message, Contains("TOML syntax error"));
}

TEST_CASE("--set overrides are applied and checked like the file", "[scene]") {
  const Scene scene = Scene::parse(minimal, "s.toml", ".",
                                   {"run.dt=2e-4", "run.name=renamed", "fluid.enabled=false"});
  CHECK(scene.real("run.dt") == 2e-4);
  CHECK(scene.name() == "renamed");
  CHECK_THAT(scene.origin("run.dt"), Contains("--set run.dt=2e-4"));
  CHECK_THAT(error_of(minimal, {"run.dtt=1"}),
             Contains("--set run.dtt=1: unknown key 'run.dtt' (did you mean 'run.dt'?)"));
  CHECK_THAT(error_of(minimal, {"run.dt=abc"}),
             Contains("--set run.dt=abc: run.dt: expected a real number (s), got 'abc'"));
  CHECK_THAT(error_of(minimal, {"run.dt=5"}),
             Contains("--set run.dt=5: run.dt: 5 is out of range"));
  CHECK_THAT(error_of(minimal, {"rundt=5"}), Contains("expected section.key=value"));
}

TEST_CASE("cross-key relations are checked", "[scene]") {
  const auto message = error_of(std::string(minimal) + "[grains]\ndiameter_mean = 3e-4\n");
  CHECK_THAT(message, Contains("cases/test.toml:5:"));
  CHECK_THAT(message, Contains("grains.diameter_mean"));
}

TEST_CASE("the resolved scene reads back to the same values", "[scene]") {
  const Scene scene = Scene::parse(std::string(minimal) + "[grains]\ndensity = 2650\n", "s.toml",
                                   ".", {"run.dt=1.25e-4"});
  const Scene again = Scene::parse(scene.resolved_toml(), "resolved.toml", ".");
  CHECK(again.real("run.dt") == 1.25e-4);
  CHECK(again.real("grains.density") == 2650.0);
  CHECK(again.enabled("grains"));
  CHECK_FALSE(again.enabled("fluid"));
  CHECK(again.name() == "s");
}

TEST_CASE("repeated [[insert]] tables are read, defaulted, overridden and checked each",
          "[scene]") {
  const std::string two = std::string(minimal) +
                          "[grains]\n"
                          "[[insert]]\ncount = 10\nshape = \"cone\"\nradius = 1e-3\n"  // lines 5-8
                          "[[insert]]\ncount = 20\nfixed = true\n";                    // lines 9-11
  const Scene scene = Scene::parse(two, "s.toml", ".", {"insert[2].count=25"});
  REQUIRE(scene.instances("insert") == 2);
  CHECK(scene.integer("insert[1].count") == 10);
  CHECK(scene.text("insert[1].shape") == "cone");
  CHECK(scene.text("insert[2].shape") == "box");  // default, per table
  CHECK(scene.integer("insert[2].count") == 25);
  CHECK(scene.boolean("insert[2].fixed"));
  CHECK_FALSE(scene.boolean("insert[1].fixed"));
  CHECK(scene.origin("insert[1].radius") == "s.toml:8");
  CHECK(scene.origin("insert[2]") == "s.toml:9");

  // The resolved scene keeps the tables apart and in order.
  const Scene again = Scene::parse(scene.resolved_toml(), "resolved.toml", ".");
  REQUIRE(again.instances("insert") == 2);
  CHECK(again.integer("insert[2].count") == 25);
  CHECK(again.real("insert[1].radius") == 1e-3);

  CHECK_THAT(
      error_of(two, {"insert[3].count=1"}),
      Contains("--set insert[3].count=1: say which [[insert]] table") && Contains("from 1 to 2"));
  CHECK_THAT(error_of(two, {"insert.count=1"}), Contains("say which [[insert]] table"));
  CHECK_THAT(error_of(minimal, {"insert[1].count=1"}),
             Contains("--set insert[1].count=1: the scene has no [[insert]] table to set"));
  CHECK_THAT(error_of(two, {"grains[1].density=1"}), Contains("[grains] is a single table"));
  CHECK_THAT(error_of(two, {"insert[1].cont=1"}),
             Contains("unknown key 'insert[1].cont' (did you mean 'insert[1].count'?)"));
  CHECK_THAT(error_of(std::string(minimal) + "[grains]\n[[insert]]\nshape = \"box\"\n"),
             Contains("cases/test.toml:5: missing required key 'insert[1].count' in [[insert]] "
                      "table 1"));
  CHECK_THAT(error_of(std::string(minimal) + "[grains]\n[[insert]]\ncount = 0\n"),
             Contains("cases/test.toml:6: insert[1].count: 0 is out of range >= 1"));
  CHECK_THAT(error_of(std::string(minimal) + "[insert]\ncount = 3\n"),
             Contains("cases/test.toml:4: [insert] is a list of tables: write each one as "
                      "[[insert]]"));
  CHECK_THAT(error_of(std::string(minimal) + "[[grains]]\n"),
             Contains("[grains] is a single table"));
  CHECK_THAT(error_of(std::string(minimal) + "[[insert]]\ncount = 3\n"),
             Contains("cases/test.toml:4: [[insert]] places grains but [grains] is absent"));
}

TEST_CASE("did_you_mean finds close names only", "[scene]") {
  CHECK(did_you_mean("viscosty", {"density", "viscosity"}) == std::string("viscosity"));
  CHECK_FALSE(did_you_mean("temperature", {"density", "viscosity"}));
}

TEST_CASE("the schema reference documents every key", "[scene]") {
  const std::string doc = schema_reference_markdown(scene_schema());
  for (const auto& key : scene_schema().keys) {
    CHECK_THAT(doc, Contains("`" + key.name + "`"));
    CHECK_FALSE(key.doc.empty());
  }
}
