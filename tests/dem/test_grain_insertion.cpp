// Grain creation: the truncated Gaussian of diameters (moments, bounds, reproducibility) and
// overlap-free insertion into boxes, cylinders and cones.
#include <catch2/catch.hpp>

#include "base/errors.hpp"
#include "core/dem/grain_insertion.hpp"
#include "core/input/grain_scene.hpp"

#include <cmath>

using namespace barchan;

namespace {

const DiameterDistribution paper{0.2e-3, 0.025e-3, 0.15e-3, 0.25e-3};  // docs/physics.md section 1

void check_no_overlap(const HostGrains& g) {
  std::size_t overlapping = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      const double d =
          std::hypot(g.x[i][0] - g.x[j][0], g.x[i][1] - g.x[j][1], g.x[i][2] - g.x[j][2]);
      overlapping += d < g.radius[i] + g.radius[j];
    }
  CHECK(overlapping == 0);
}

}  // namespace

TEST_CASE("diameters follow the truncated Gaussian and repeat with the seed", "[insertion]") {
  std::mt19937_64 a(42), b(42);
  double sum = 0, sum2 = 0;
  const int n = 200000;
  int outside = 0, different = 0;
  for (int k = 0; k < n; ++k) {
    const double d = draw_diameter(paper, a);
    outside += d < paper.min || d > paper.max;
    different += d != draw_diameter(paper, b);
    sum += d;
    sum2 += d * d;
  }
  CHECK(outside == 0);
  CHECK(different == 0);
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  // Truncation at +-2 sd keeps the mean (symmetric) and shrinks the s.d. to 0.880 sd:
  // sd_t^2 = sd^2 (1 - 2 * 2 phi(2) / (2 Phi(2) - 1)), phi(2) = 0.05399, Phi(2) = 0.97725.
  CHECK(mean == Approx(0.2e-3).epsilon(0.002));
  CHECK(sd == Approx(0.025e-3 * std::sqrt(1 - 4 * 0.05399 / (2 * 0.97725 - 1))).epsilon(0.01));
}

TEST_CASE("insertion fills boxes, cylinders and cones without overlaps", "[insertion]") {
  for (const auto shape : {InsertionRegion::Shape::box, InsertionRegion::Shape::cylinder,
                           InsertionRegion::Shape::cone}) {
    InsertionRequest request{600, paper, {}, {0, -0.1, 0}, 3, 9, 2000};
    request.region.shape = shape;
    request.region.lo = {0, 0, 0};
    request.region.hi = {3e-3, 3e-3, 3e-3};
    request.region.center_x = 1.5e-3;
    request.region.center_z = 1.5e-3;
    request.region.radius = 2.5e-3;
    request.region.height = 3e-3;
    HostGrains g;
    insert_grains(g, request);
    REQUIRE(g.size() == 600);
    check_no_overlap(g);
    for (std::size_t i = 0; i < g.size(); ++i) {
      CHECK(request.region.contains_sphere(g.x[i], g.radius[i]));
      CHECK(g.tag[i] == 3);
      CHECK(g.v[i][1] == -0.1);
      CHECK(g.id[i] == static_cast<std::int64_t>(i));
    }
    HostGrains again;
    insert_grains(again, request);
    CHECK(again.x == g.x);  // same seed, same grains
  }
}

TEST_CASE("a second insertion avoids the grains already there", "[insertion]") {
  InsertionRequest request{300, paper, {}, {}, 0, 1, 2000};
  request.region.lo = {0, 0, 0};
  request.region.hi = {3e-3, 2e-3, 3e-3};
  HostGrains g;
  insert_grains(g, request);
  request.seed = 2;
  request.tag = 1;
  insert_grains(g, request);
  CHECK(g.size() == 600);
  CHECK(g.id.back() == 599);
  check_no_overlap(g);
}

TEST_CASE("a region too small for the grains is a clear error", "[insertion]") {
  InsertionRequest request{5000, paper, {}, {}, 0, 1, 200};
  request.region.lo = {0, 0, 0};
  request.region.hi = {1e-3, 1e-3, 1e-3};
  HostGrains g;
  CHECK_THROWS_WITH(insert_grains(g, request),
                    Catch::Contains("could place only") && Catch::Contains("of 5000 grains"));
}

TEST_CASE("each [[insert]] table adds its grains with its own tag, fixed or free", "[insertion]") {
  const std::string head =
      "[run]\nend_time = 1e-3\ndt = 1e-4\n[domain]\nlx = 4e-3\nly = 4e-3\n"
      "lz = 4e-3\n[grains]\n";
  const std::string base =
      "[[insert]]\ncount = 30\nfixed = true\nhi_x = 4e-3\nhi_y = 0.4e-3\n"
      "hi_z = 4e-3\n";
  const std::string cone =
      "[[insert]]\ncount = 50\nshape = \"cone\"\ncenter_x = 2e-3\n"
      "center_z = 2e-3\nbase_y = 0.5e-3\nradius = 1.5e-3\nheight = 2e-3\n";
  const HostGrains g = initial_grains_from_scene(Scene::parse(head + base + cone, "s.toml", "."));
  REQUIRE(g.size() == 80);
  for (std::size_t i = 0; i < g.size(); ++i) {
    CHECK(g.tag[i] == (i < 30 ? 0 : 1));
    CHECK(g.fixed[i] == (i < 30 ? 1 : 0));
  }
  check_no_overlap(g);

  // A region that cannot be built is named by its table, once.
  const auto error = [&](const std::string& text) {
    try {
      initial_grains_from_scene(Scene::parse(text, "s.toml", "."));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(error(head + base + "[[insert]]\ncount = 5\nshape = \"cone\"\n") ==
        "s.toml:16: [[insert]] table 2: the cone region is empty (set its radius and height)");
  CHECK_THAT(error(head + "[[insert]]\ncount = 100000\nhi_x = 1e-3\nhi_y = 1e-3\nhi_z = 1e-3\n"),
             Catch::Matchers::StartsWith("s.toml:9: [[insert]] table 1: grains: could place only"));
}
