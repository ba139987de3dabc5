#pragma once
/// \file
/// The detection idiom (std::experimental::is_detected, as in the Library Fundamentals TS v2),
/// used to write each policy contract once as a `static_assert` with a readable message.

#include <type_traits>

namespace posekit {
namespace traits {
namespace detail {
template <typename Default, typename AlwaysVoid, template <typename...> class Op, typename... Args>
struct detector {
  using value_t = std::false_type;
  using type = Default;
};
template <typename Default, template <typename...> class Op, typename... Args>
struct detector<Default, std::void_t<Op<Args...>>, Op, Args...> {
  using value_t = std::true_type;
  using type = Op<Args...>;
};
struct nonesuch {};
}  // namespace detail

/// True when `Op<Args...>` is a well-formed type.
template <template <typename...> class Op, typename... Args>
inline constexpr bool is_detected_v = detail::detector<detail::nonesuch, void, Op, Args...>::value_t::value;

/// `Op<Args...>` when it is well-formed, else `nonesuch` (a type no contract accepts).
template <template <typename...> class Op, typename... Args>
using detected_t = typename detail::detector<detail::nonesuch, void, Op, Args...>::type;

}  // namespace traits
}  // namespace posekit
