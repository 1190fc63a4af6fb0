// The project's one hash: 64-bit FNV-1a (Fowler–Noll–Vo), for stream keys and file digests. Not
// cryptographic: it tells files apart, it does not authenticate them.
#pragma once

#include <cstdint>
#include <string_view>

namespace hmd::core {

inline constexpr std::uint64_t kFnv1aOffset = 0xcbf29ce484222325ull;  ///< the FNV-1a 64 offset basis
inline constexpr std::uint64_t kFnv1aPrime = 0x100000001b3ull;        ///< the FNV 64 prime

/// FNV-1a of `bytes`, continuing from `h` (pass the last result to hash a stream in pieces).
constexpr std::uint64_t fnv1a(std::string_view bytes, std::uint64_t h = kFnv1aOffset) {
  for (const char c : bytes) h = (h ^ static_cast<std::uint8_t>(c)) * kFnv1aPrime;
  return h;
}

}  // namespace hmd::core
