#pragma once
// Equation (6), the one definition every splat kernel builds on: voxel i, holding E_i of its
// threshold E_th,i, receives want = w_i·E_ray·α_i and absorbs min(want, E_th,i − E_i).
// Written once over a storage type that is a scalar (float or double energies) or a vector
// of four float energies (GCC vector types: the AVX2 kernel), so that the scalar and the
// vector kernels perform the same IEEE operations in the same order (no fused multiply-add:
// every deposition source is compiled with -ffp-contract=off).
#include <type_traits>

namespace ablate::detail {

// A voxel within this relative distance of its threshold is taken to reach it exactly, so
// exact ties do not depend on the last bit of α.
inline constexpr double kReachTolerance = 1e-12;

using Float4 = float __attribute__((vector_size(16)));    // four float energies
using Double4 = double __attribute__((vector_size(32)));  // the same four, widened

// The storage type's arithmetic: its widened type and the rounding back to storage. In float
// storage the reach test is implied by that rounding (a value within 1e-12 of the threshold
// rounds onto it), so only double storage tests it.
template <class Stored>
struct Lanes;
template <>
struct Lanes<float> {
  using Wide = double;
  static constexpr bool kReachTest = false;
  [[gnu::always_inline]] static float narrow(double x) { return float(x); }
};
template <>
struct Lanes<double> {
  using Wide = double;
  static constexpr bool kReachTest = true;
  [[gnu::always_inline]] static double narrow(double x) { return x; }
};
template <>
struct Lanes<Float4> {
  using Wide = Double4;
  static constexpr bool kReachTest = false;
  [[gnu::always_inline]] static Float4 narrow(const Double4& x) {
    return __builtin_convertvector(x, Float4);
  }
};

// The energy voxel(s) `e` hold after receiving `want` (>= 0, J): e + want rounded to storage,
// capped at the threshold `cap`, and never below e (a saturated voxel, or one whose
// threshold was lowered under its energy, keeps what it holds and absorbs nothing). `eWide`
// is e widened. What was absorbed is exactly the change of the stored value, so the ledger
// matches the state in either precision.
template <class Stored, class Wide = typename Lanes<Stored>::Wide>
[[gnu::always_inline]] inline Stored absorbedEnergy(const Stored& e, const Wide& eWide,
                                                    const Stored& cap, const Wide& want) {
  Stored next = Lanes<Stored>::narrow(eWide + want);
  next = next < cap ? next : cap;
  if constexpr (Lanes<Stored>::kReachTest) {
    next = want >= (Wide(cap) - eWide) * (1.0 - kReachTolerance) ? cap : next;
  }
  return e > next ? e : next;
}

// Equation (6) on one stored voxel: updates it and returns the energy it absorbed, J.
template <class T>
[[gnu::always_inline]] inline double absorbInto(T& stored, T cap, double want) {
  const T e = stored;
  const double eWide = double(e);
  stored = absorbedEnergy<T>(e, eWide, cap, want);
  return double(stored) - eWide;
}

}  // namespace ablate::detail
