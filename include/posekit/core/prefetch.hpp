#pragma once
/// \file
/// `prefetch(address)`: a hint to bring a cache line in ahead of a gather at a data-dependent
/// address (projective association, the linearisation's reads of the matched target points).
/// No effect where neither inline assembly nor a prefetch builtin is available.
///
/// On x86 it is the `prefetcht0` instruction as volatile inline assembly, because GCC 12's
/// control-dependent dead-code elimination deletes `__builtin_prefetch` (which it treats as
/// free of side effects) together with any branch that guards it, e.g. `if (i + d < n)`.
/// A prefetch never faults, so any address may be passed.

#include <cstddef>
#include <cstdint>

namespace posekit {

inline void prefetch(const void* address) noexcept {
#if (defined(__GNUC__) || defined(__clang__)) && (defined(__x86_64__) || defined(__i386__))
  asm volatile("prefetcht0 (%0)" : : "r"(address));
#elif defined(__GNUC__) || defined(__clang__)
  __builtin_prefetch(address);
#else
  (void)address;
#endif
}

/// The address of element `index` of an array of `stride`-byte elements at `base`, computed in
/// integers so that no out-of-range pointer is ever formed (for prefetch only).
inline const void* element_address(const void* base, std::size_t index, std::size_t stride_bytes) noexcept {
  return reinterpret_cast<const void*>(reinterpret_cast<std::uintptr_t>(base) + index * stride_bytes);
}

}  // namespace posekit
