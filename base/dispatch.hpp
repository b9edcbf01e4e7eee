// Run-time choices made compile-time once: dispatch(f, choices...) calls f with one
// std::integral_constant per choice, so a kernel instance is picked by a generic lambda instead
// of nested if/switch cascades. A choice is a bool (std::true_type or std::false_type) or an enum
// value among a listed few (one_of<E::a, E::b, ...>{value}: std::integral_constant<E, value>).
// Host code only: the lambda runs once per choice, never inside a kernel.
//
//   dispatch([&](auto full, auto rolling) { return pair_forces<Law<decltype(rolling)::value>,
//                                                              decltype(full)::value>(...); },
//            full_list, one_of<R::none, R::epsd2, R::cdt>{settings.rolling});
#pragma once

#include <stdexcept>
#include <type_traits>
#include <utility>

namespace barchan {

// An enum value known to be one of `Values` (all of one type), to be made compile-time.
template <auto First, auto... Others>
struct one_of {
  using type = decltype(First);
  static_assert((std::is_same_v<type, decltype(Others)> && ...), "one_of: values of one type");
  type value;
};

template <class F>
decltype(auto) dispatch(F&& f) {
  return std::forward<F>(f)();
}

template <class F, class... Rest>
decltype(auto) dispatch(F&& f, bool first, Rest... rest);
template <class F, auto First, auto... Others, class... Rest>
decltype(auto) dispatch(F&& f, one_of<First, Others...> first, Rest... rest);

namespace detail {

// f with its first argument fixed to `constant`, the later ones still open.
template <class F, class Constant>
auto bind_first(F& f, Constant constant) {
  return [&f, constant](auto... later) -> decltype(auto) { return f(constant, later...); };
}

template <class F, auto Value, auto... Others, class... Rest>
decltype(auto) dispatch_value(F& f, decltype(Value) value, Rest... rest) {
  if constexpr (sizeof...(Others) == 0) {
    if (value != Value) throw std::logic_error("dispatch: a value outside its one_of list");
    return dispatch(bind_first(f, std::integral_constant<decltype(Value), Value>{}), rest...);
  } else {
    if (value == Value)
      return dispatch(bind_first(f, std::integral_constant<decltype(Value), Value>{}), rest...);
    return dispatch_value<F, Others...>(f, value, rest...);
  }
}

}  // namespace detail

template <class F, class... Rest>
decltype(auto) dispatch(F&& f, bool first, Rest... rest) {
  if (first) return dispatch(detail::bind_first(f, std::true_type{}), rest...);
  return dispatch(detail::bind_first(f, std::false_type{}), rest...);
}

template <class F, auto First, auto... Others, class... Rest>
decltype(auto) dispatch(F&& f, one_of<First, Others...> first, Rest... rest) {
  return detail::dispatch_value<F, First, Others...>(f, first.value, rest...);
}

}  // namespace barchan
