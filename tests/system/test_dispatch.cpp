// base/dispatch.hpp: every combination of bools and listed enum values reaches the
// lambda as the matching compile-time constants, and a value outside its list is refused.
#include <catch2/catch.hpp>

#include "base/dispatch.hpp"

#include <stdexcept>
#include <string>
#include <type_traits>

using namespace barchan;

namespace {

enum class Colour { red, green, blue };

// The compile-time constants a dispatch delivered, back as run-time values.
struct Seen {
  bool first, second;
  Colour colour;
};

}  // namespace

TEST_CASE("dispatch turns each bool into std::true_type or std::false_type", "[common]") {
  for (const bool a : {false, true})
    for (const bool b : {false, true}) {
      const Seen seen = dispatch(
          [](auto first, auto second) {
            static_assert(std::is_same_v<typename decltype(first)::value_type, bool>);
            constexpr bool f = decltype(first)::value, s = decltype(second)::value;
            return Seen{f, s, Colour::red};
          },
          a, b);
      CHECK(seen.first == a);
      CHECK(seen.second == b);
    }
}

TEST_CASE("dispatch turns a one_of value into its std::integral_constant", "[common]") {
  using Colours = one_of<Colour::red, Colour::green, Colour::blue>;
  for (const Colour c : {Colour::red, Colour::green, Colour::blue})
    for (const bool a : {false, true}) {
      const Seen seen = dispatch(
          [](auto colour, auto first) {
            static_assert(std::is_same_v<typename decltype(colour)::value_type, Colour>);
            constexpr Colour k = decltype(colour)::value;
            return Seen{decltype(first)::value, false, k};
          },
          Colours{c}, a);
      CHECK(seen.colour == c);
      CHECK(seen.first == a);
    }
}

TEST_CASE("dispatch returns the lambda's value, or nothing, and refuses an unlisted value",
          "[common]") {
  int calls = 0;
  dispatch([&](auto) { ++calls; }, true);  // a void lambda
  CHECK(calls == 1);
  const std::string name =
      dispatch([](auto on) { return std::string(decltype(on)::value ? "on" : "off"); }, false);
  CHECK(name == "off");
  CHECK(dispatch([] { return 7; }) == 7);  // no choices: called once as it is
  using RedOrGreen = one_of<Colour::red, Colour::green>;
  CHECK_THROWS_AS(dispatch([](auto) {}, RedOrGreen{Colour::blue}), std::logic_error);
}
