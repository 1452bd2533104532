#pragma once
// Four-lane float and int vectors for the ray march (GCC/Clang vector extensions: SSE2 on
// x86-64, NEON on arm64, scalar code elsewhere), and the AVX2+FMA compilation of a function.
// Everything is inline: the tile loop is compiled into one body per instruction set.
#include <array>
#include <bit>
#include <cstdint>
#include <cstring>

namespace ablate::render::detail {

// One lane per line of voxels through a sample's cell.
using F4 = float __attribute__((vector_size(16)));
using I4 = std::int32_t __attribute__((vector_size(16)));

inline float hsum(F4 v) {
  return (v[0] + v[1]) + (v[2] + v[3]);
}

// The sums of three vectors' lanes, in lanes 0..2, each added as hsum adds.
inline F4 hsum3(F4 a, F4 b, F4 c) {
  const F4 ab =
      __builtin_shufflevector(a, b, 0, 4, 2, 6) + __builtin_shufflevector(a, b, 1, 5, 3, 7);
  const F4 cc =
      __builtin_shufflevector(c, c, 0, 2, 0, 2) + __builtin_shufflevector(c, c, 1, 3, 1, 3);
  // ab = (a0+a1, b0+b1, a2+a3, b2+b3), cc = (c0+c1, c2+c3, ..)
  return __builtin_shufflevector(ab, cc, 0, 1, 4, 4) + __builtin_shufflevector(ab, cc, 2, 3, 5, 5);
}

// Four unaligned 32-bit words, one per lane: the four bytes (or two int16) a line holds.
template <class T>
inline I4 words(const T* a, const T* b, const T* c, const T* d) {
  std::array<std::int32_t, 4> w{};
  std::memcpy(&w[0], a, 4);
  std::memcpy(&w[1], b, 4);
  std::memcpy(&w[2], c, 4);
  std::memcpy(&w[3], d, 4);
  return I4{w[0], w[1], w[2], w[3]};
}

// Byte t (in memory order) of each lane's word, as float.
inline F4 byteLane(I4 w, int t) {
  const int shift = std::endian::native == std::endian::little ? 8 * t : 8 * (3 - t);
  return __builtin_convertvector((w >> shift) & 0xFF, F4);
}

// int16 t (0 or 1, in memory order) of each lane's word, as float.
inline F4 shortLane(I4 w, int t) {
  const bool low = (std::endian::native == std::endian::little) == (t == 0);
  return __builtin_convertvector(low ? (w << 16) >> 16 : w >> 16, F4);
}

// The gradient (lanes x, y, z) of the trilinearly interpolated central-difference field, from
// the x-lines of a cell in wYZ's lane order, (y, z) = (0,0) (1,0) (0,1) (1,1): each core line's
// value and interpolated x-difference, and the values of the lines beside the cell, ys at
// (−1,0) (2,0) (−1,1) (2,1) and zs at (0,−1) (1,−1) (0,2) (1,2).
inline F4 lineGradient(F4 lineW, F4 lineDx, F4 ysW, F4 zsW, F4 wYZ) {
  // Lane (j, k) of wYZ pairs with y-line j ± 1 and z-line k ± 1 of the core; the sign turns
  // "core − outer" into "outer − core" where the outer line lies above.
  const F4 signY = {1.0F, -1.0F, 1.0F, -1.0F};
  const F4 signZ = {1.0F, 1.0F, -1.0F, -1.0F};
  const F4 swapY = __builtin_shufflevector(lineW, lineW, 1, 0, 3, 2);
  const F4 swapZ = __builtin_shufflevector(lineW, lineW, 2, 3, 0, 1);
  return hsum3(lineDx * wYZ, (swapY - ysW) * signY * wYZ, (swapZ - zsW) * signZ * wYZ);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
inline bool hasAvx2Fma() {
  static const bool yes = __builtin_cpu_supports("avx2") != 0 && __builtin_cpu_supports("fma") != 0;
  return yes;
}
// Calls f with everything it calls inlined and compiled for AVX2 and FMA.
template <class F, class... Args>
[[gnu::target("avx2,fma"), gnu::flatten]] void runAvx2Fma(const F& f, Args&... args) {
  f(args...);
}
#else
inline bool hasAvx2Fma() {
  return false;
}
template <class F, class... Args>
void runAvx2Fma(const F& f, Args&... args) {
  f(args...);
}
#endif

}  // namespace ablate::render::detail
