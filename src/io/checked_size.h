#pragma once
// Size arithmetic on counts read from files: a hostile count must fail the check, never wrap.
#include <cstddef>

namespace physface {

inline bool checked_mul(std::size_t a, std::size_t b, std::size_t* out) { return !__builtin_mul_overflow(a, b, out); }
inline bool checked_add(std::size_t a, std::size_t b, std::size_t* out) { return !__builtin_add_overflow(a, b, out); }

}  // namespace physface
