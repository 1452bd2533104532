#pragma once
// The splat kernels (paper section 3.3): how one sample's energy reaches its voxels, each
// voxel taking its share by equation (6) (absorption.hpp), and the bricks they mark changed.
//  - trilinear: the eight voxels around the sample, weights (1−f, f) per axis; an interior
//    sample (all eight inside the grid) goes through an eight-voxel kernel, scalar or AVX2,
//    samples at the grid's edge through the general form below;
//  - Gaussian: a box of (2r+1)³ voxels around the nearest one, weights normalised over the
//    voxels inside the grid.
// The eight-voxel kernels compute a voxel's share as ((w_yz·w_x)·α)·E (the ray's energy E
// last, so that one product waits for it) and sum the uptakes in the fixed order
// ((t0+t4) + (t2+t6)) + ((t1+t5) + (t3+t7)), voxels v = dx + 2·dy + 4·dz; the edge form
// computes (w_yz·(w_x·E))·α and sums t0 … t7 in order. Those orders are part of the result.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define ABLATE_DEPOSIT_X86 1
#include <immintrin.h>
#else
#define ABLATE_DEPOSIT_X86 0
#endif

#include <glm/glm.hpp>

#include "ablate/deposition.hpp"
#include "absorption.hpp"

namespace ablate::detail {

inline constexpr int kBrickLog = AblationState::kBrickLog2;

// Marks the bricks a deposition step changed with its version (AblationState::brickVersion).
// A box of bricks is keyed by its lowest brick's index and its extent along x, y, z (two
// bits each); a ray remembers the key it marked last and marks a box again only when the
// key changes. Marks are idempotent within a step, so that memory only saves stores.
struct BrickMarks {
  std::uint32_t* version = nullptr;  // per brick
  std::uint32_t stepVersion = 0;
  glm::ivec3 bricks{0};  // brick counts
  glm::ivec3 n{0};       // voxel counts

  [[nodiscard]] std::size_t index(glm::ivec3 b) const {
    return std::size_t(b.x) +
           std::size_t(bricks.x) * (std::size_t(b.y) + std::size_t(bricks.y) * std::size_t(b.z));
  }
  // The key of the bricks holding voxels [lo, hi] (hi inside the grid), `first` the index of
  // lo's brick.
  [[gnu::always_inline]] static std::uint64_t key(std::size_t first, glm::ivec3 lo, glm::ivec3 hi) {
    const glm::ivec3 ext = (hi >> kBrickLog) - (lo >> kBrickLog);
    return (std::uint64_t(first) << 6) | std::uint64_t(ext.x) | (std::uint64_t(ext.y) << 2) |
           (std::uint64_t(ext.z) << 4);
  }
  // Writes only when the value changes: neighbouring bricks marked by other threads share
  // cache lines, and a store per sample would bounce them between cores.
  void set(std::size_t brick) const {
    if (version[brick] != stepVersion) {
      version[brick] = stepVersion;
    }
  }
  // Marks the box `boxKey` unless it is `last`, the box this ray marked last; then it is.
  [[gnu::always_inline]] void markIfNew(std::uint64_t boxKey, std::uint64_t& last) const {
    if (boxKey == last) {
      return;
    }
    last = boxKey;
    const std::size_t first = std::size_t(boxKey >> 6);
    const std::size_t nbx = std::size_t(bricks.x), nbxy = nbx * std::size_t(bricks.y);
    for (std::uint64_t z = 0; z <= ((boxKey >> 4) & 3U); ++z) {
      for (std::uint64_t y = 0; y <= ((boxKey >> 2) & 3U); ++y) {
        for (std::uint64_t x = 0; x <= (boxKey & 3U); ++x) {
          set(first + std::size_t(x) + nbx * std::size_t(y) + nbxy * std::size_t(z));
        }
      }
    }
  }
  // The voxels [lo, hi] (hi clamped into the grid) changed.
  void markVoxels(glm::ivec3 lo, glm::ivec3 hi, std::uint64_t& last) const {
    hi = glm::min(hi, n - 1);
    markIfNew(key(index(lo >> kBrickLog), lo, hi), last);
  }
};

// The eight-voxel update of an interior trilinear sample, voxels numbered
// v = dx + 2·dy + 4·dz from `base`; `uniformClass` >= 0 when one tissue fills the cell.
template <class T>
struct Splat8Scalar {
  const double* alpha;  // per class, for a full step
  const float* cap;     // per class, J per voxel
  [[gnu::always_inline]] inline double operator()(T* __restrict en,
                                                  const std::uint8_t* __restrict cl,
                                                  std::size_t base, std::size_t sy, std::size_t sz,
                                                  double e, double fx, double fy, double fz,
                                                  int uniformClass) const {
    const double wx[2] = {1.0 - fx, fx};
    const double wyz[4] = {(1.0 - fy) * (1.0 - fz), fy * (1.0 - fz), (1.0 - fy) * fz, fy * fz};
    const std::size_t off[8] = {0, 1, sy, sy + 1, sz, sz + 1, sz + sy, sz + sy + 1};
    double took[8];
    for (int v = 0; v < 8; ++v) {
      const std::size_t idx = base + off[v];
      const std::uint8_t c = uniformClass >= 0 ? std::uint8_t(uniformClass) : cl[idx];
      took[v] = absorbInto<T>(en[idx], T(cap[c]), ((wyz[v >> 1] * wx[v & 1]) * alpha[c]) * e);
    }
    return ((took[0] + took[4]) + (took[2] + took[6])) +
           ((took[1] + took[5]) + (took[3] + took[7]));
  }
};

#if ABLATE_DEPOSIT_X86
inline bool hasAvx2() {
  static const bool yes = __builtin_cpu_supports("avx2") != 0;
  return yes;
}

// Splat8Scalar<float> on AVX2: float energies, double arithmetic, four voxels (one z plane:
// dx + 2·dy) per vector, lane by lane the scalar kernel's operations.
struct Splat8Avx2 {
  const double* alpha;
  const float* cap;

  [[gnu::target("avx2"), gnu::always_inline]] inline static __m128 loadPlane(const float* p,
                                                                             std::size_t sy) {
    // movlps/movhps builtins: two floats from any 4-byte aligned address (a double load
    // would need 8-byte alignment).
    const __m128 lo = _mm_loadl_pi(_mm_setzero_ps(), reinterpret_cast<const __m64*>(p));
    return _mm_loadh_pi(lo, reinterpret_cast<const __m64*>(p + sy));
  }
  [[gnu::target("avx2"), gnu::always_inline]] inline static void storePlane(float* p,
                                                                            std::size_t sy,
                                                                            __m128 v) {
    _mm_storel_pi(reinterpret_cast<__m64*>(p), v);
    _mm_storeh_pi(reinterpret_cast<__m64*>(p + sy), v);
  }
  // One plane: caps capf, coefficients c = w·α, the ray's energy E in every lane; stores the
  // new energies and returns the uptakes.
  [[gnu::target("avx2"), gnu::always_inline]] inline static __m256d plane(float* p, std::size_t sy,
                                                                          __m128 capf, __m256d c,
                                                                          __m256d e) {
    const __m128 ef = loadPlane(p, sy);
    const __m256d ed = _mm256_cvtps_pd(ef);
    const __m128 stored = absorbedEnergy<Float4>(ef, ed, capf, _mm256_mul_pd(c, e));
    storePlane(p, sy, stored);
    return _mm256_sub_pd(_mm256_cvtps_pd(stored), ed);
  }

  [[gnu::target("avx2")]] inline double operator()(float* __restrict en,
                                                   const std::uint8_t* __restrict cl,
                                                   std::size_t base, std::size_t sy, std::size_t sz,
                                                   double e, double fx, double fy, double fz,
                                                   int uniformClass) const {
    __m256d a0, a1;
    __m128 k0, k1;
    std::uint16_t c0 = 0, c1 = 0, c2 = 0, c3 = 0;  // class pairs (dx = 0, 1) of the four rows
    if (uniformClass < 0) {
      std::memcpy(&c0, cl + base, 2);
      std::memcpy(&c1, cl + base + sy, 2);
      std::memcpy(&c2, cl + base + sz, 2);
      std::memcpy(&c3, cl + base + sz + sy, 2);
      if (((c0 ^ c1) | (c0 ^ c2) | (c0 ^ c3) | ((c0 ^ (c0 >> 8)) & 0xFF)) == 0) {
        uniformClass = cl[base];  // one tissue around this sample
      }
    }
    if (uniformClass >= 0) {  // the common case: one tissue around the sample
      a0 = a1 = _mm256_set1_pd(alpha[uniformClass]);
      k0 = k1 = _mm_set1_ps(cap[uniformClass]);
    } else {
      const std::uint8_t* q0 = cl + base;
      const std::uint8_t* q1 = cl + base + sy;
      const std::uint8_t* q2 = cl + base + sz;
      const std::uint8_t* q3 = cl + base + sz + sy;
      a0 = _mm256_setr_pd(alpha[q0[0]], alpha[q0[1]], alpha[q1[0]], alpha[q1[1]]);
      a1 = _mm256_setr_pd(alpha[q2[0]], alpha[q2[1]], alpha[q3[0]], alpha[q3[1]]);
      k0 = _mm_setr_ps(cap[q0[0]], cap[q0[1]], cap[q1[0]], cap[q1[1]]);
      k1 = _mm_setr_ps(cap[q2[0]], cap[q2[1]], cap[q3[0]], cap[q3[1]]);
    }
    // The scalar kernel's products, lane by lane: wx = (1−fx, fx, 1−fx, fx),
    // w0 = (1−fy, 1−fy, fy, fy)·(1−fz), w1 = (1−fy, 1−fy, fy, fy)·fz.
    const __m256d one = _mm256_set1_pd(1.0);
    const __m256d fxv = _mm256_set1_pd(fx), fyv = _mm256_set1_pd(fy), fzv = _mm256_set1_pd(fz);
    const __m256d wx = _mm256_blend_pd(_mm256_sub_pd(one, fxv), fxv, 0b1010);
    const __m256d wy = _mm256_blend_pd(_mm256_sub_pd(one, fyv), fyv, 0b1100);
    const __m256d w0 = _mm256_mul_pd(wy, _mm256_sub_pd(one, fzv));
    const __m256d w1 = _mm256_mul_pd(wy, fzv);
    const __m256d q0 = _mm256_mul_pd(_mm256_mul_pd(w0, wx), a0);
    const __m256d q1 = _mm256_mul_pd(_mm256_mul_pd(w1, wx), a1);
    const __m256d ev = _mm256_set1_pd(e);
    const __m256d t0 = plane(en + base, sy, k0, q0, ev);
    const __m256d t1 = plane(en + base + sz, sy, k1, q1, ev);
    const __m256d s = _mm256_add_pd(t0, t1);  // t_v + t_{v+4}
    const __m128d h = _mm_add_pd(_mm256_castpd256_pd128(s), _mm256_extractf128_pd(s, 1));
    return _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)));  // (s0+s2) + (s1+s3)
  }
};
#endif

// Splat neighbourhood along one axis for trilinear weights: voxels i0 and i0+1 with weights
// 1−f and f. Positions outside [0, n−1] are clamped, which is the same as renormalising the
// weights over the voxels inside the grid.
inline void trilinearAxis(double p, int n, int& i0, double& f) {
  if (n == 1) {
    i0 = 0;
    f = 0.0;
    return;
  }
  p = std::clamp(p, 0.0, double(n - 1));
  i0 = std::min(int(p), n - 2);
  f = p - double(i0);
}

// Gaussian weights g along one axis over voxels [lo, hi] around p, and their sum.
inline void gaussAxis(double p, int n, int r, double sigma, int& lo, int& hi, double* g,
                      double& sum) {
  const int c = std::clamp(int(std::floor(p + 0.5)), 0, n - 1);
  lo = std::max(0, c - r);
  hi = std::min(n - 1, c + r);
  sum = 0.0;
  for (int i = lo; i <= hi; ++i) {
    const double d = double(i) - p;
    g[i - lo] = std::exp(-d * d / (2.0 * sigma * sigma));
    sum += g[i - lo];
  }
}

// The general splats of one sample at index-space position p with the ray's energy eRay; α
// per tissue class from `alphaOf` (a full step's, or the shorter last step's). Each returns
// the energy taken up and marks the bricks it changed (`markedKey`: the ray's last box).
template <class T>
struct Splatter {
  glm::ivec3 n;
  std::size_t sy, sz;  // voxel strides
  const std::uint8_t* cls;
  T* energy;
  const float* thr;  // per class, J per voxel
  BrickMarks marks;
  SplatKernel kernel;

  template <class AlphaOf>
  [[gnu::always_inline]] double absorb(std::size_t idx, double receivedJ,
                                       const AlphaOf& alphaOf) const {
    const std::uint8_t c = cls[idx];
    return absorbInto<T>(energy[idx], T(thr[c]), receivedJ * alphaOf(c));
  }

  [[nodiscard]] bool interior(const glm::dvec3& p) const {
    return p.x >= 0.0 && p.y >= 0.0 && p.z >= 0.0 && p.x < double(n.x - 1) &&
           p.y < double(n.y - 1) && p.z < double(n.z - 1);
  }

  template <class AlphaOf>
  double trilinear(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf,
                   std::uint64_t& markedKey) const {
    int i0 = 0, j0 = 0, k0 = 0;
    double fx = 0.0, fy = 0.0, fz = 0.0;
    if (interior(p)) {
      i0 = int(p.x);  // all eight neighbours exist
      j0 = int(p.y);
      k0 = int(p.z);
      fx = p.x - double(i0);
      fy = p.y - double(j0);
      fz = p.z - double(k0);
    } else {
      trilinearAxis(p.x, n.x, i0, fx);
      trilinearAxis(p.y, n.y, j0, fy);
      trilinearAxis(p.z, n.z, k0, fz);
    }
    const std::size_t base = std::size_t(i0) + std::size_t(j0) * sy + std::size_t(k0) * sz;
    // On a one-voxel axis the second neighbour has weight 0; point it at the first.
    const std::size_t ox = n.x > 1 ? 1 : 0;
    const std::size_t oy = n.y > 1 ? sy : 0;
    const std::size_t oz = n.z > 1 ? sz : 0;
    // Zero weights absorb nothing (want = 0), so the eight updates run unconditionally.
    const double ex0 = (1.0 - fx) * eRay, ex1 = fx * eRay;
    const double wy0z0 = (1.0 - fy) * (1.0 - fz), wy1z0 = fy * (1.0 - fz);
    const double wy0z1 = (1.0 - fy) * fz, wy1z1 = fy * fz;
    double took = absorb(base, wy0z0 * ex0, alphaOf);
    took += absorb(base + ox, wy0z0 * ex1, alphaOf);
    took += absorb(base + oy, wy1z0 * ex0, alphaOf);
    took += absorb(base + oy + ox, wy1z0 * ex1, alphaOf);
    took += absorb(base + oz, wy0z1 * ex0, alphaOf);
    took += absorb(base + oz + ox, wy0z1 * ex1, alphaOf);
    took += absorb(base + oz + oy, wy1z1 * ex0, alphaOf);
    took += absorb(base + oz + oy + ox, wy1z1 * ex1, alphaOf);
    if (took > 0.0) {
      marks.markVoxels({i0, j0, k0}, {i0 + 1, j0 + 1, k0 + 1}, markedKey);
    }
    return took;
  }

  template <class AlphaOf>
  double gaussian(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf,
                  std::uint64_t& markedKey) const {
    double gx[9], gy[9], gz[9];
    glm::ivec3 lo(0), hi(0);
    double sx = 0.0, sY = 0.0, sZ = 0.0;
    gaussAxis(p.x, n.x, kernel.radiusVoxels, kernel.sigmaVoxels, lo.x, hi.x, gx, sx);
    gaussAxis(p.y, n.y, kernel.radiusVoxels, kernel.sigmaVoxels, lo.y, hi.y, gy, sY);
    gaussAxis(p.z, n.z, kernel.radiusVoxels, kernel.sigmaVoxels, lo.z, hi.z, gz, sZ);
    const double norm = eRay / (sx * sY * sZ);  // weights normalised over in-grid voxels
    double took = 0.0;
    for (int k = lo.z; k <= hi.z; ++k) {
      const double wz = gz[k - lo.z] * norm;
      for (int j = lo.y; j <= hi.y; ++j) {
        const double wzy = wz * gy[j - lo.y];
        const std::size_t row = std::size_t(j) * sy + std::size_t(k) * sz;
        for (int i = lo.x; i <= hi.x; ++i) {
          took += absorb(row + std::size_t(i), wzy * gx[i - lo.x], alphaOf);
        }
      }
    }
    if (took > 0.0) {
      marks.markVoxels(lo, hi, markedKey);
    }
    return took;
  }

  template <class AlphaOf>
  double splat(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf,
               std::uint64_t& markedKey) const {
    return kernel.type == SplatKernelType::Trilinear ? trilinear(p, eRay, alphaOf, markedKey)
                                                     : gaussian(p, eRay, alphaOf, markedKey);
  }
};

}  // namespace ablate::detail
