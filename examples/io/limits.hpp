#pragma once
// Limits the examples' readers hold a file's header to, so a hostile or corrupt file cannot
// make them allocate or loop without bound; each refusal names the file and the limit.

#include <algorithm>
#include <cstddef>

namespace posekit_examples {

/// Items per element (points, vertices, faces) a header may declare.
inline constexpr std::size_t kMaxItems = std::size_t(1) << 28;
/// Values per PLY list or per PCD field (COUNT) a header may declare.
inline constexpr std::size_t kMaxListLength = std::size_t(1) << 16;

namespace detail {
/// Items to reserve for a declared count (the file may still be shorter than it says).
inline std::size_t reserve_for(std::size_t declared) { return std::min<std::size_t>(declared, std::size_t(1) << 20); }
}  // namespace detail

}  // namespace posekit_examples
