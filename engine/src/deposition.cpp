#include "ablate/deposition.hpp"

#include <algorithm>
#include <atomic>
#include <functional>
#include <limits>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <numeric>
#include <queue>
#include <string>
#include <thread>
#include <type_traits>


#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define ABLATE_DEPOSIT_X86 1
#include <immintrin.h>
#else
#define ABLATE_DEPOSIT_X86 0
#endif

#include <omp.h>
#include <glm/glm.hpp>

#include "ablate/error.hpp"

namespace ablate {

Ledger& Ledger::operator+=(const Ledger& o) {
  emittedJ += o.emittedJ;
  absorbedJ += o.absorbedJ;
  escapedJ += o.escapedJ;
  cutoffJ += o.cutoffJ;
  rays += o.rays;
  raySteps += o.raySteps;
  return *this;
}

void DepositionSettings::validate(const std::string& where) const {
  if (!(stepMm >= 0.0) || !std::isfinite(stepMm)) {
    throw InputError(
        where + ".stepMm",
        "must be finite and >= 0 mm (0: smallest voxel spacing), got " + std::to_string(stepMm));
  }
  if (!(cutoffFraction >= 0.0 && cutoffFraction < 1.0)) {
    throw InputError(where + ".cutoffFraction",
                     "must lie in [0, 1), got " + std::to_string(cutoffFraction));
  }
  if (threads < 1) {
    throw InputError(where + ".threads", "must be >= 1, got " + std::to_string(threads));
  }
  if (!(minTasksPerWave >= 0.0) || !std::isfinite(minTasksPerWave)) {
    throw InputError(where + ".minTasksPerWave",
                     "must be finite and >= 0, got " + std::to_string(minTasksPerWave));
  }
  if (!(rebuildMinTasksPerWave >= 0.0)) {
    throw InputError(where + ".rebuildMinTasksPerWave",
                     "must be >= 0 (infinity: never for a moving tool), got " +
                         std::to_string(rebuildMinTasksPerWave));
  }
  if (!(alongRaysBelowTasksPerWave >= 0.0)) {
    throw InputError(where + ".alongRaysBelowTasksPerWave",
                     "must be >= 0 (infinity: always along the rays), got " +
                         std::to_string(alongRaysBelowTasksPerWave));
  }
  if (!(minLiveStepFraction >= 0.0 && minLiveStepFraction <= 1.0)) {
    throw InputError(where + ".minLiveStepFraction",
                     "must be in [0, 1], got " + std::to_string(minLiveStepFraction));
  }
  if (segmentSteps < 1) {
    throw InputError(where + ".segmentSteps", "must be >= 1, got " + std::to_string(segmentSteps));
  }
  if (kernel.type == SplatKernelType::Gaussian) {
    if (!(kernel.sigmaVoxels > 0.0) || !std::isfinite(kernel.sigmaVoxels)) {
      throw InputError(where + ".kernel.sigmaVoxels", "must be finite and > 0 voxels");
    }
    if (kernel.radiusVoxels < 1 || kernel.radiusVoxels > 4) {
      throw InputError(where + ".kernel.radiusVoxels",
                       "must lie in [1, 4] voxels, got " + std::to_string(kernel.radiusVoxels));
    }
  }
}

AblationState::AblationState(ClassVolume tissueClass, TissueTable table, EnergyPrecision precision)
    : classes_(std::move(tissueClass)), table_(std::move(table)), precision_(precision) {
  classes_.grid().validate("grid");
  table_.validate("tissues");
  const double voxelMl = classes_.grid().voxelVolumeMl();
  muPerMm_.assign(256, 0.0);
  thresholdJ_.assign(256, 0.0F);
  ablatable_.assign(256, false);
  for (std::size_t c = 0; c < table_.tissues.size(); ++c) {
    const Tissue& t = table_.tissues[c];
    muPerMm_[c] = t.attenuationPerMm;
    const double thrJ = t.thresholdJPerMl * voxelMl;
    if (thrJ > double(std::numeric_limits<float>::max())) {
      throw InputError("tissues[" + std::to_string(c) + "].thresholdJPerMl",
                       "threshold per voxel exceeds the float range");
    }
    thresholdJ_[c] = float(thrJ);
    ablatable_[c] = thrJ > 0.0 && !t.heatSink;
  }
  for (std::uint8_t c : classes_.values()) {
    if (std::size_t(c) >= table_.tissues.size()) {
      throw InputError("tissueClass", "voxel refers to tissue class " + std::to_string(c) +
                                          " but only " + std::to_string(table_.tissues.size()) +
                                          " tissues are defined");
    }
  }
  if (precision_ == EnergyPrecision::Float) {
    energyF_.assign(classes_.size(), 0.0F);
  } else {
    energyD_.assign(classes_.size(), 0.0);
  }
  const glm::ivec3 n = classes_.grid().size;
  bricks_ = (n + ((1 << kBrickLog2) - 1)) >> kBrickLog2;
  brickVersion_.assign(std::size_t(bricks_.x) * std::size_t(bricks_.y) * std::size_t(bricks_.z), 0);
  // A brick's one tissue class over its voxels and the next layer on +x, +y, +z (every
  // trilinear cell whose lower corner lies in the brick), or -1 where they differ.
  brickClass_.assign(brickVersion_.size(), -1);
  const int side = 1 << kBrickLog2;
  for (int bz = 0; bz < bricks_.z; ++bz) {
    for (int by = 0; by < bricks_.y; ++by) {
      for (int bx = 0; bx < bricks_.x; ++bx) {
        const glm::ivec3 lo = glm::ivec3(bx, by, bz) * side;
        const glm::ivec3 hi = glm::min(lo + side, n - 1);
        const std::uint8_t c0 = classes_.at(lo.x, lo.y, lo.z);
        bool one = true;
        for (int z = lo.z; z <= hi.z && one; ++z) {
          for (int y = lo.y; y <= hi.y && one; ++y) {
            const std::uint8_t* row = &classes_.at(0, y, z);
            for (int x = lo.x; x <= hi.x; ++x) {
              one = one && row[x] == c0;
            }
          }
        }
        if (one) {
          brickClass_[std::size_t(bx) + std::size_t(bricks_.x) *
                                            (std::size_t(by) + std::size_t(bricks_.y) * std::size_t(bz))] =
              std::int16_t(c0);
        }
      }
    }
  }
}

double AblationState::fill(std::size_t voxel) const {
  const double t = thresholdJ(voxel);
  if (!(t > 0.0)) {
    return 1.0;
  }
  return std::min(1.0, energyJ(voxel) / t);
}

Volume<float> AblationState::energyVolume() const {
  if (precision_ == EnergyPrecision::Float) {
    return Volume<float>(grid(), energyF_);
  }
  std::vector<float> v(energyD_.size());
  std::transform(energyD_.begin(), energyD_.end(), v.begin(), [](double e) { return float(e); });
  return Volume<float>(grid(), std::move(v));
}

std::size_t AblationState::ablatedCount() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < classes_.size(); ++i) {
    n += ablated(i) ? 1 : 0;
  }
  return n;
}

double AblationState::totalEnergyJ() const {
  double s = 0.0;
  if (precision_ == EnergyPrecision::Float) {
    for (float e : energyF_) {
      s += double(e);
    }
  } else {
    for (double e : energyD_) {
      s += e;
    }
  }
  return s;
}

bool AblationState::allFinite() const {
  if (precision_ == EnergyPrecision::Float) {
    return std::all_of(energyF_.begin(), energyF_.end(), [](float e) { return std::isfinite(e); });
  }
  return std::all_of(energyD_.begin(), energyD_.end(), [](double e) { return std::isfinite(e); });
}

std::uint64_t AblationState::stateHash() const {
  std::uint64_t h = 1469598103934665603ULL;
  auto eat = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ULL;
    }
  };
  if (precision_ == EnergyPrecision::Float) {
    eat(energyF_.data(), energyF_.size() * sizeof(float));
  } else {
    eat(energyD_.data(), energyD_.size() * sizeof(double));
  }
  return h;
}

std::size_t AblationState::stateBytes() const {
  return classes_.size() * sizeof(std::uint8_t) + energyF_.size() * sizeof(float) +
         energyD_.size() * sizeof(double) + brickVersion_.size() * sizeof(std::uint32_t) +
         brickClass_.size() * sizeof(std::int16_t);
}

void AblationState::setTissueResponse(std::uint8_t tissueClass, double attenuationPerMm,
                                      double thresholdJPerMl) {
  const std::size_t c = tissueClass;
  if (c >= table_.tissues.size()) {
    throw InputError("tissueClass", "no tissue class " + std::to_string(c) + " (only " +
                                        std::to_string(table_.tissues.size()) + " defined)");
  }
  const std::string where = "tissues[" + std::to_string(c) + "]";
  Tissue t = table_.tissues[c];
  t.attenuationPerMm = attenuationPerMm;
  t.thresholdJPerMl = thresholdJPerMl;
  t.validate(where);
  const double thrJ = thresholdJPerMl * classes_.grid().voxelVolumeMl();
  if (thrJ > double(std::numeric_limits<float>::max())) {
    throw InputError(where + ".thresholdJPerMl", "threshold per voxel exceeds the float range");
  }
  const bool thresholdChanged =
      float(thrJ) != thresholdJ_[c] || (thrJ > 0.0 && !t.heatSink) != ablatable_[c];
  table_.tissues[c] = t;
  muPerMm_[c] = attenuationPerMm;
  thresholdJ_[c] = float(thrJ);
  ablatable_[c] = thrJ > 0.0 && !t.heatSink;
  if (!thresholdChanged) {
    return;  // nothing stored or derived changes; μ applies from the next step
  }
  ++version_;
  const glm::ivec3 n = classes_.grid().size;
  const std::uint8_t* cls = classes_.data();
  for (int z = 0; z < n.z; ++z) {
    for (int y = 0; y < n.y; ++y) {
      const std::size_t row =
          std::size_t(n.x) * (std::size_t(y) + std::size_t(n.y) * std::size_t(z));
      const std::size_t brickRow =
          std::size_t(bricks_.x) *
          (std::size_t(y >> kBrickLog2) + std::size_t(bricks_.y) * std::size_t(z >> kBrickLog2));
      for (int x = 0; x < n.x; ++x) {
        if (cls[row + std::size_t(x)] == tissueClass) {
          brickVersion_[brickRow + std::size_t(x >> kBrickLog2)] = version_;
        }
      }
    }
  }
}

namespace {

constexpr double kReachTolerance = 1e-12;

// The eight-voxel update of an interior trilinear sample, voxels numbered
// v = dx + 2·dy + 4·dz from `base`. Each voxel follows equation (6) as absorb() does, with
// the received share computed as want = ((w_yz·w_x)·α)·E (the ray's energy E last, so that
// only one product waits for it):
//     stored = e            where e ≥ cap (saturated, or a zero threshold),
//              cap          where want ≥ (cap − e)·(1 − kReachTolerance),
//              min(T(e + want), cap)  otherwise,
// and takes up double(stored) − double(e). In float storage the middle case is implied by
// the last (a value within 1e-12 of cap rounds to cap), so the AVX2 kernel computes
// max(e, min(T(e + want), cap)), which equals the three cases there. The eight uptakes are summed in the fixed order
// ((t0+t4) + (t2+t6)) + ((t1+t5) + (t3+t7)). The scalar and the AVX2 kernel perform the
// same IEEE operations in the same order (no fused multiply-add), so they agree bit for bit.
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
      const T capT = T(cap[c]);
      const T ev = en[idx];
      const double want = ((wyz[v >> 1] * wx[v & 1]) * alpha[c]) * e;
      const double room = double(capT) - double(ev);
      T stored = ev;
      if (ev < capT) {
        if (want >= room * (1.0 - kReachTolerance)) {
          stored = capT;
        } else {
          const T next = T(double(ev) + want);
          stored = next < capT ? next : capT;
        }
      }
      en[idx] = stored;
      took[v] = double(stored) - double(ev);
    }
    return ((took[0] + took[4]) + (took[2] + took[6])) + ((took[1] + took[5]) + (took[3] + took[7]));
  }
};

#if ABLATE_DEPOSIT_X86
bool hasAvx2() {
  static const bool yes = __builtin_cpu_supports("avx2") != 0;
  return yes;
}

// Float energies, double arithmetic, four voxels (one z plane: dx + 2·dy) per vector.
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
  // One plane: caps capf (float), coefficients c = w·α, the ray's energy E in every lane;
  // stores the new energies and returns the uptakes.
  [[gnu::target("avx2"), gnu::always_inline]] inline static __m256d plane(float* p,
                                                                          std::size_t sy,
                                                                          __m128 capf, __m256d c,
                                                                          __m256d e) {
    const __m128 ef = loadPlane(p, sy);
    const __m256d ed = _mm256_cvtps_pd(ef);
    const __m128 next = _mm256_cvtpd_ps(_mm256_add_pd(ed, _mm256_mul_pd(c, e)));
    const __m128 stored = _mm_max_ps(ef, _mm_min_ps(next, capf));
    storePlane(p, sy, stored);
    return _mm256_sub_pd(_mm256_cvtps_pd(stored), ed);
  }

  [[gnu::target("avx2")]] inline double operator()(
      float* __restrict en, const std::uint8_t* __restrict cl, std::size_t base, std::size_t sy,
      std::size_t sz, double e, double fx, double fy, double fz, int uniformClass) const {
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
    // The same products as the scalar kernel, lane by lane: wx = (1−fx, fx, 1−fx, fx),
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
    const __m256d s = _mm256_add_pd(t0, t1);                                   // t_v + t_{v+4}
    const __m128d h = _mm_add_pd(_mm256_castpd256_pd128(s), _mm256_extractf128_pd(s, 1));
    return _mm_cvtsd_f64(_mm_add_sd(h, _mm_unpackhi_pd(h, h)));  // (s0+s2) + (s1+s3)
  }
};
#endif

struct RayResult {
  double absorbedJ = 0.0;
  double escapedJ = 0.0;
  double cutoffJ = 0.0;
  std::uint64_t steps = 0;
};

// The part of a ray inside the grid, in index space: p(t) = p0 + t·dir, t in mm along the ray.
struct Clipped {
  glm::dvec3 p0;
  glm::dvec3 dir;
  double tEnter = 0.0;
  double tExit = -1.0;
  [[nodiscard]] bool hit() const { return tExit > tEnter; }
};

Clipped clip(const Grid& g, const glm::dmat3& w2i, const Ray& ray) {
  Clipped c;
  c.p0 = w2i * (ray.originMm - g.originMm);
  c.dir = w2i * ray.direction;
  double t0 = 0.0;  // rays start at their origin
  double t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    const double lo = -0.5;
    const double hi = double(g.size[a]) - 0.5;
    if (c.dir[a] == 0.0) {
      if (c.p0[a] < lo || c.p0[a] > hi) {
        return c;  // parallel to the slab and outside it
      }
      continue;
    }
    double ta = (lo - c.p0[a]) / c.dir[a];
    double tb = (hi - c.p0[a]) / c.dir[a];
    if (ta > tb) {
      std::swap(ta, tb);
    }
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  c.tEnter = t0;
  c.tExit = t1;
  return c;
}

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

// Marches rays (or segments of them) through one deposition step's state; the schedule that
// orders them is in depositImpl.
template <class T>
struct Marcher {
  const Grid& grid;
  glm::ivec3 n;
  std::size_t sy, sz;
  const std::uint8_t* cls;
  T* energy;
  const double* mu;
  const float* thr;
  const double* alphaFull;  // per class, for a full step
  std::uint32_t* brickVersion;
  const std::int16_t* brickClass;  // per brick: its one tissue class, or -1
  std::uint32_t version;
  bool simd;  // the AVX2 kernel where the CPU has it
  glm::ivec3 bricks;
  SplatKernel kernel;
  double stepMm;
  double cutoffFraction;
  // Per copy (one per ray, or per segment task with threads): the brick box marked last.
  mutable glm::ivec3 lastMarkedLo{-1};
  mutable glm::ivec3 lastMarkedHi{-1};

  // Writes only when the value changes: neighbouring bricks marked by other threads share
  // cache lines, and a store per sample would bounce them between cores.
  void setVersion(std::size_t brick) const {
    if (brickVersion[brick] != version) {
      brickVersion[brick] = version;
    }
  }

  void markChanged(glm::ivec3 lo, glm::ivec3 hi) const {
    hi = glm::min(hi, n - 1);
    lo >>= AblationState::kBrickLog2;
    hi >>= AblationState::kBrickLog2;
    if (lo == lastMarkedLo && hi == lastMarkedHi) {
      return;
    }
    lastMarkedLo = lo;
    lastMarkedHi = hi;
    for (int z = lo.z; z <= hi.z; ++z) {
      for (int y = lo.y; y <= hi.y; ++y) {
        for (int x = lo.x; x <= hi.x; ++x) {
          setVersion(std::size_t(x) +
                     std::size_t(bricks.x) *
                         (std::size_t(y) + std::size_t(bricks.y) * std::size_t(z)));
        }
      }
    }
  }

  // Equation (6) for one voxel; returns the energy the voxel took up, which is exactly the
  // change in its stored value (so the ledger matches the state in float and double).
  template <class AlphaOf>
  inline double absorb(std::size_t idx, double receivedJ, const AlphaOf& alphaOf) const {
    const std::uint8_t c = cls[idx];
    const T cap = T(thr[c]);
    const T e = energy[idx];
    if (!(e < cap)) {
      return 0.0;  // saturated, or a zero threshold: absorbs nothing
    }
    const double want = receivedJ * alphaOf(c);
    const double room = double(cap) - double(e);
    // Reaching the threshold to within kReachTolerance (relative) counts as reaching it, so
    // exact ties do not depend on the last bit of α; the voxel takes `room`, the ledger agrees.
    if (want >= room * (1.0 - kReachTolerance)) {
      energy[idx] = cap;
      return room;
    }
    const T next = T(double(e) + want);
    if (next >= cap) {  // rounded up onto the threshold
      energy[idx] = cap;
      return room;
    }
    energy[idx] = next;
    return double(next) - double(e);
  }

  template <class AlphaOf>
  inline double splatTrilinear(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf) const {
    int i0 = 0, j0 = 0, k0 = 0;
    double fx = 0.0, fy = 0.0, fz = 0.0;
    if (p.x >= 0.0 && p.y >= 0.0 && p.z >= 0.0 && p.x < double(n.x - 1) && p.y < double(n.y - 1) &&
        p.z < double(n.z - 1)) {
      i0 = int(p.x);  // interior: all eight neighbours exist (the common case)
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
    // Zero weights absorb nothing (want = 0 < room), so the eight updates run unconditionally.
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
      const int bx = i0 >> AblationState::kBrickLog2, by = j0 >> AblationState::kBrickLog2,
                bz = k0 >> AblationState::kBrickLog2;
      const int bx1 = std::min(i0 + 1, n.x - 1) >> AblationState::kBrickLog2;
      const int by1 = std::min(j0 + 1, n.y - 1) >> AblationState::kBrickLog2;
      const int bz1 = std::min(k0 + 1, n.z - 1) >> AblationState::kBrickLog2;
      if ((bx ^ bx1) | (by ^ by1) | (bz ^ bz1)) {
        markChanged({i0, j0, k0}, {i0 + 1, j0 + 1, k0 + 1});
      } else {  // one brick: the common case
        setVersion(std::size_t(bx) +
                   std::size_t(bricks.x) *
                       (std::size_t(by) + std::size_t(bricks.y) * std::size_t(bz)));
      }
    }
    return took;
  }

  static void gaussAxis(double p, int n, int r, double sigma, int& lo, int& hi, double* g,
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

  template <class AlphaOf>
  inline double splatGaussian(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf) const {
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
      markChanged(lo, hi);
    }
    return took;
  }

  template <class AlphaOf>
  inline double splat(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf) const {
    return kernel.type == SplatKernelType::Trilinear ? splatTrilinear(p, eRay, alphaOf)
                                                     : splatGaussian(p, eRay, alphaOf);
  }

  // Step layout along a clipped ray: nFull steps of stepMm, then one shorter step of remMm.
  struct Steps {
    std::int64_t full = 0;
    double remMm = 0.0;
  };
  [[nodiscard]] Steps stepsOf(const Clipped& c) const {
    const double len = c.tExit - c.tEnter;
    Steps s;
    s.full = std::int64_t(std::floor(len / stepMm));
    s.remMm = len - double(s.full) * stepMm;
    if (s.remMm < 1e-9 * stepMm) {
      s.remMm = 0.0;
    } else if (stepMm - s.remMm < 1e-9 * stepMm) {
      ++s.full;
      s.remMm = 0.0;
    }
    return s;
  }

  // One ray's march along its full steps: sample k sits at a + k·b in index space (the
  // midpoint of the k-th step), and the samples in [kIn, kOut) have all eight trilinear
  // neighbours inside the grid.
  struct RayMarch {
    Clipped c;
    Steps s;
    glm::dvec3 a{0.0}, b{0.0};
    std::int64_t kIn = 0, kOut = 0;
    std::int64_t k = 0;  // next full step
    double e = 0.0;      // energy the ray carries, J
    double stopBelow = 0.0;
    bool cutOff = false;
    std::size_t brick = ~std::size_t{0};  // brick of the last interior sample's lower corner
    int uniformClass = -1;                // its one tissue class, or -1 when mixed
    std::uint64_t markedKey = ~std::uint64_t{0};  // bricks last marked changed by this ray
    RayResult r;
  };

  [[nodiscard]] glm::dvec3 fullSample(const RayMarch& m, std::int64_t k) const {
    return m.a + double(k) * m.b;
  }
  [[nodiscard]] bool interior(const glm::dvec3& p) const {
    return p.x >= 0.0 && p.y >= 0.0 && p.z >= 0.0 && p.x < double(n.x - 1) &&
           p.y < double(n.y - 1) && p.z < double(n.z - 1);
  }

  // The full steps k in [0, full) whose sample lies in [0, n − 1) along one axis. The
  // sample coordinate a + k·b is monotonic in k (rounding is monotonic), so the set is an
  // interval: estimated by division, then settled with the exact test.
  static void axisInterior(double a, double b, int n, std::int64_t full, std::int64_t& lo,
                           std::int64_t& hi) {
    const double top = double(n - 1);
    auto in = [&](std::int64_t k) {
      const double q = a + double(k) * b;
      return q >= 0.0 && q < top;
    };
    if (b == 0.0) {
      lo = 0;
      hi = in(0) ? full : 0;
      return;
    }
    const double u = (0.0 - a) / b, v = (top - a) / b;
    auto clampK = [full](double x) {
      return x <= 0.0 ? std::int64_t{0} : x >= double(full) ? full : std::int64_t(x);
    };
    lo = clampK(std::ceil(std::min(u, v)));
    hi = std::max(lo, clampK(std::floor(std::max(u, v)) + 1.0));
    while (lo > 0 && in(lo - 1)) {
      --lo;
    }
    while (lo < full && !in(lo)) {
      ++lo;
    }
    hi = std::max(hi, lo);
    while (hi < full && in(hi)) {
      ++hi;
    }
    while (hi > lo && !in(hi - 1)) {
      --hi;
    }
  }

  // Sets a march up for `ray` (with no full steps when it has no energy, misses the grid or
  // is shorter than one step); finish() completes it either way.
  void start(RayMarch& m, const Ray& ray) const {
    m = RayMarch{};
    m.e = ray.energyJ;
    if (!(m.e > 0.0)) {
      m.e = 0.0;
      return;
    }
    m.c = clip(grid, grid.worldToIndexMatrix(), ray);
    if (!m.c.hit()) {
      return;
    }
    m.s = stepsOf(m.c);
    m.stopBelow = cutoffFraction * ray.energyJ;
    m.a = m.c.p0 + (m.c.tEnter + 0.5 * stepMm) * m.c.dir;
    m.b = stepMm * m.c.dir;
    m.kIn = 0;
    m.kOut = m.s.full;
    for (int ax = 0; ax < 3; ++ax) {
      std::int64_t lo = 0, hi = 0;
      axisInterior(m.a[ax], m.b[ax], n[ax], m.s.full, lo, hi);
      m.kIn = std::max(m.kIn, lo);
      m.kOut = std::min(m.kOut, hi);
    }
    if (m.kOut < m.kIn) {
      m.kIn = m.kOut = 0;
    }
  }

  // Takes up `took` from the ray; true when that cut it off.
  static bool account(RayMarch& m, double took) {
    m.r.absorbedJ += took;
    m.e -= took;
    ++m.r.steps;
    ++m.k;
    if (m.e < m.stopBelow || m.e <= 0.0) {
      m.cutOff = true;
      return true;
    }
    return false;
  }

  // The full steps of a started march up to kEnd (at most s.full). Trilinear samples before
  // kIn and from kOut on may lie at the grid's edge and are tested; those between are
  // interior by construction (the hot loop). Stops early when the ray is cut off.
  template <class Splat8>
  inline void stepsTo(RayMarch& m, std::int64_t kEnd, const Splat8& splat8) {
    kEnd = std::min(kEnd, m.s.full);
    if (m.cutOff) {
      return;
    }
    auto full = [this](std::uint8_t cc) { return alphaFull[cc]; };
    if (kernel.type != SplatKernelType::Trilinear) {
      while (m.k < kEnd) {
        if (account(m, splat(fullSample(m, m.k), m.e, full))) {
          return;
        }
      }
      return;
    }
    auto checked = [&](std::int64_t end) {
      while (m.k < end) {
        const glm::dvec3 p = fullSample(m, m.k);
        if (interior(p)) {  // all eight neighbours exist: one step of the interior loop
          if (!interiorRun(m, m.k + 1, splat8)) {
            return false;
          }
        } else if (account(m, splatTrilinear(p, m.e, full))) {
          return false;
        }
      }
      return true;
    };
    if (!checked(std::min(m.kIn, kEnd))) {
      return;
    }
    if (!interiorRun(m, std::min(m.kOut, kEnd), splat8)) {
      return;
    }
    checked(kEnd);
  }

  // The interior samples [m.k, end) (all eight neighbours exist) through the Splat8 kernel,
  // each taken up as account() does, with the march's and the marcher's state in locals: the
  // kernel's vector stores may alias anything, so fields read through `this` or `m` would be
  // reloaded (and m.e stored and reloaded) at every step. Marks the bricks it changed (a cell
  // reaches into the next brick along an axis where its lower corner is the brick's last
  // voxel). False when cut off.
  template <class Splat8>
  [[gnu::always_inline]] inline bool interiorRun(RayMarch& m, std::int64_t end,
                                                 const Splat8& splat8) {
    constexpr int kLog = AblationState::kBrickLog2;
    constexpr int kMask = (1 << kLog) - 1;
    constexpr std::int64_t kPrefetch = 8;  // samples ahead
    T* const en = energy;
    const std::uint8_t* const cl = cls;
    const std::size_t syL = sy, szL = sz;
    const std::size_t nbx = std::size_t(bricks.x), nbxy = nbx * std::size_t(bricks.y);
    const std::int16_t* const bc = brickClass;
    const glm::dvec3 a = m.a, b = m.b;
    // account()'s test `e < stopBelow || e <= 0` as one comparison: with stopBelow = 0 it is
    // e <= 0, i.e. e below the smallest positive double.
    const double stopAt = m.stopBelow > 0.0 ? m.stopBelow : std::numeric_limits<double>::denorm_min();
    double e = m.e, absorbed = m.r.absorbedJ;
    const std::int64_t k0Run = m.k;
    std::int64_t k = m.k;
    std::size_t brick = m.brick;
    int uniform = m.uniformClass;
    std::uint64_t markedKey = m.markedKey;
    bool cut = false;
    const std::int64_t last = end - 1;
    while (k < end) {
      {
        // Prefetch the cell kPrefetch samples ahead (clamped to this run, so it is an
        // interior cell). A ray that crosses rows or planes meets new cache lines at every
        // step; where no neighbouring ray brought them in (a needle's spread rays, large
        // volumes, whose power-of-two plane strides also put the planes in the same cache
        // sets) the step otherwise waits for memory. Measured on one thread: the needle
        // 1.2-1.6x faster, parallel beams through 512x512x256 1.0-2x, other beams through
        // 128^3 and 256^3 within +-8 %.
        const glm::dvec3 q = a + double(std::min(k + kPrefetch, last)) * b;
        const T* c = en + (std::size_t(int(q.x)) + std::size_t(int(q.y)) * syL +
                           std::size_t(int(q.z)) * szL);
        __builtin_prefetch(c);
        __builtin_prefetch(c + syL);
        __builtin_prefetch(c + szL);
        __builtin_prefetch(c + szL + syL);
      }
      const glm::dvec3 p = a + double(k) * b;
      const int i0 = int(p.x), j0 = int(p.y), k0 = int(p.z);
      const std::size_t base = std::size_t(i0) + std::size_t(j0) * syL + std::size_t(k0) * szL;
      const std::size_t b0 = std::size_t(i0 >> kLog) + nbx * std::size_t(j0 >> kLog) +
                             nbxy * std::size_t(k0 >> kLog);
      if (b0 != brick) {
        brick = b0;
        uniform = bc[b0];
      }
      const double took = splat8(en, cl, base, syL, szL, e, p.x - double(i0), p.y - double(j0),
                                 p.z - double(k0), uniform);
      // The bricks this cell changed: b0, and the next one along each axis where the cell's
      // lower corner is its brick's last voxel. Marked again only when that set changes.
      if (took > 0.0 && ((std::uint64_t(b0) << 3) != markedKey ||
                         (i0 & kMask) == kMask || (j0 & kMask) == kMask || (k0 & kMask) == kMask)) {
        const unsigned dx = (i0 & kMask) == kMask ? 1U : 0U;
        const unsigned dy = (j0 & kMask) == kMask ? 1U : 0U;
        const unsigned dz = (k0 & kMask) == kMask ? 1U : 0U;
        const std::uint64_t key = (std::uint64_t(b0) << 3) | dx | (dy << 1) | (dz << 2);
        if (key != markedKey) {
          markedKey = key;
          for (unsigned z = 0; z <= dz; ++z) {
            for (unsigned y = 0; y <= dy; ++y) {
              for (unsigned x = 0; x <= dx; ++x) {
                setVersion(b0 + x + nbx * y + nbxy * z);
              }
            }
          }
        }
      }
      absorbed += took;
      e -= took;
      ++k;
      if (e < stopAt) {
        cut = true;
        break;
      }
    }
    m.e = e;
    m.r.absorbedJ = absorbed;
    m.r.steps += std::uint64_t(k - k0Run);
    m.k = k;
    m.brick = brick;
    m.uniformClass = uniform;
    m.markedKey = markedKey;
    m.cutOff = cut;
    return !cut;
  }

  // After the full steps: the shorter last step, then what is left escapes.
  void finish(RayMarch& m, const Ray& ray) {
    RayResult& r = m.r;
    if (!(ray.energyJ > 0.0)) {
      return;
    }
    if (!m.c.hit()) {
      r.escapedJ = ray.energyJ;
      return;
    }
    if (m.cutOff) {
      r.cutoffJ = m.e;  // may be a rounding residue of a few ulp below zero; kept so the ledger closes
      return;
    }
    if (m.s.remMm > 0.0) {
      const double rem = m.s.remMm;
      auto partial = [this, rem](std::uint8_t cl) { return -std::expm1(-mu[cl] * rem); };
      const double t = m.c.tEnter + double(m.s.full) * stepMm + 0.5 * rem;
      const double took = splat(m.c.p0 + t * m.c.dir, m.e, partial);
      r.absorbedJ += took;
      m.e -= took;
      ++r.steps;
      if (m.e < m.stopBelow || m.e <= 0.0) {
        r.cutoffJ = m.e;
        return;
      }
    }
    r.escapedJ = m.e;
  }

  // One segment of a ray's march: sets it up when `first`, marches the full steps up to kEnd,
  // and completes it (the shorter last step, escape, cut-off) when `last`.
  template <class Splat8>
  void segmentWith(RayMarch& m, const Ray& ray, bool first, std::int64_t kEnd, bool last,
                   const Splat8& splat8) {
    if (first) {
      start(m, ray);
    }
    stepsTo(m, kEnd, splat8);
    if (last) {
      finish(m, ray);
    }
  }

  // Marches the full steps [m.k, kEnd) of `ray` (see segmentWith); call on a copy of the
  // Marcher per ray or task (it caches the last marked brick box).
  void segment(RayMarch& m, const Ray& ray, bool first, std::int64_t kEnd, bool last) {
#if ABLATE_DEPOSIT_X86
    if constexpr (std::is_same_v<T, float>) {
      if (simd && hasAvx2()) {
        segmentAvx2(m, ray, first, kEnd, last);
        return;
      }
    }
#endif
    segmentWith(m, ray, first, kEnd, last, Splat8Scalar<T>{alphaFull, thr});
  }

  RayResult march(const Ray& ray) {
    RayMarch m;
    segment(m, ray, true, std::numeric_limits<std::int64_t>::max(), true);
    return m.r;
  }

#if ABLATE_DEPOSIT_X86
  // flatten: the loop and its kernel are inlined here and compiled for AVX2 as one.
  [[gnu::target("avx2"), gnu::flatten]] void segmentAvx2(RayMarch& m, const Ray& ray, bool first,
                                                         std::int64_t kEnd, bool last) {
    segmentWith(m, ray, first, kEnd, last, Splat8Avx2{alphaFull, thr});
  }
#endif

  // Cuts `ray` into nSeg segments of segSteps full steps (at least one; the last also carries
  // the shorter step and the escape) and returns the steps the ray has inside the grid (0
  // when it carries no energy or misses). For each segment: a superset of the bricks its
  // splats can touch, whatever the ray's energy does. Segment s's bricks are
  // out[offsets[s] .. offsets[s + 1]) (offsets gets nSeg + 1 entries). Coarse points every few voxels along the segment; each covers the samples within
  // half a coarse step of it, dilated by the splat kernel's reach. A superset is all the
  // scheduler needs: a larger footprint only adds waiting, never a wrong order.
  // `seen[b] == stamp` marks bricks already listed for the segment (a new stamp per segment).
  std::uint64_t footprints(const Ray& ray, std::int64_t segSteps, std::vector<std::uint32_t>& out,
                           std::vector<std::uint32_t>& offsets, std::vector<std::uint32_t>& seen,
                           std::uint32_t& stamp) const {
    out.clear();
    offsets.assign(1, 0);
    const Clipped c = ray.energyJ > 0.0 ? clip(grid, grid.worldToIndexMatrix(), ray) : Clipped{};
    if (!(ray.energyJ > 0.0) || !c.hit()) {
      offsets.push_back(0);  // one segment that touches nothing
      return 0;
    }
    const Steps steps = stepsOf(c);
    const std::int64_t nSeg = std::max<std::int64_t>(1, (steps.full + segSteps - 1) / segSteps);
    const double maxComp = std::max({std::abs(c.dir.x), std::abs(c.dir.y), std::abs(c.dir.z)});
    const double coarseT = 4.0 / maxComp;  // at most 4 voxels per axis between coarse points
    const double reach =
        kernel.type == SplatKernelType::Trilinear ? 1.0 : double(kernel.radiusVoxels) + 0.5;
    glm::dvec3 half;
    for (int a = 0; a < 3; ++a) {
      half[a] = std::abs(c.dir[a]) * 0.5 * coarseT + reach + 1e-9;
    }
    for (std::int64_t sg = 0; sg < nSeg; ++sg) {
      ++stamp;
      const double tA = std::min(c.tEnter + double(sg * segSteps) * stepMm, c.tExit);
      const double tB =
          sg + 1 == nSeg ? c.tExit : std::min(c.tEnter + double((sg + 1) * segSteps) * stepMm, c.tExit);
      const auto nCoarse = std::int64_t(std::ceil((tB - tA) / coarseT));
      glm::ivec3 lastLo(-1), lastHi(-1);
      for (std::int64_t k = 0; k <= nCoarse; ++k) {
        const double t = std::min(tA + double(k) * coarseT, tB);
        const glm::dvec3 p = c.p0 + t * c.dir;
        glm::ivec3 lo, hi;
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::clamp(int(std::floor(p[a] - half[a])), 0, n[a] - 1) >>
                  AblationState::kBrickLog2;
          hi[a] = std::clamp(int(std::floor(p[a] + half[a])) + 1, 0, n[a] - 1) >>
                  AblationState::kBrickLog2;
        }
        if (lo == lastLo && hi == lastHi) {
          continue;
        }
        lastLo = lo;
        lastHi = hi;
        for (int z = lo.z; z <= hi.z; ++z) {
          for (int y = lo.y; y <= hi.y; ++y) {
            for (int x = lo.x; x <= hi.x; ++x) {
              const auto b = std::uint32_t(x + bricks.x * (y + bricks.y * z));
              if (seen[b] != stamp) {
                seen[b] = stamp;
                out.push_back(b);
              }
            }
          }
        }
      }
      offsets.push_back(std::uint32_t(out.size()));
    }
    return std::uint64_t(steps.full) + (steps.remMm > 0.0 ? 1U : 0U);
  }
};

// Rays' geometry as the schedule sees it: footprints depend on where a ray goes and on
// whether it carries energy, not on how much.
bool sameGeometry(const Ray& a, const Ray& b) {
  return a.originMm == b.originMm && a.direction == b.direction &&
         (a.energyJ > 0.0) == (b.energyJ > 0.0);
}

// A 64-bit digest of what a task graph depends on: each ray's geometry as sameGeometry()
// compares it, the step and the settings fits() compares. It only tells a tool that stayed
// put from one that moved; a collision costs time, never bits (fits() decides whether a
// graph is reused).
std::uint64_t geometryKey(std::span<const Ray> rays, double stepMm, const DepositionSettings& s) {
  std::uint64_t h = 0x9E3779B97F4A7C15ULL;
  auto eat = [&h](double v) {
    std::uint64_t x = 0;
    std::memcpy(&x, &v, sizeof x);
    h ^= x + 0x9E3779B97F4A7C15ULL + (h << 6) + (h >> 2);
    h *= 0xFF51AFD7ED558CCDULL;
    h ^= h >> 32;
  };
  for (const Ray& r : rays) {
    for (int a = 0; a < 3; ++a) {
      eat(r.originMm[a]);
      eat(r.direction[a]);
    }
    eat(r.energyJ > 0.0 ? 1.0 : 0.0);
  }
  eat(stepMm);
  eat(double(s.segmentSteps));
  eat(s.minTasksPerWave);
  eat(double(int(s.kernel.type)));
  eat(s.kernel.type == SplatKernelType::Gaussian ? double(s.kernel.radiusVoxels) : 0.0);
  return h;
}

}  // namespace

// The threaded deposition's task graph for one set of rays (see deposition.hpp): tasks are
// the rays' segments, numbered in ray order, then segment order; each task's predecessors
// are its ray's previous segment and, for every brick its footprint may touch, the last
// earlier task whose footprint may touch it. It depends only on the rays' geometry, the grid
// and the step settings, so a tool that stays put reuses it from step to step.
struct detail::DepositionSchedule {
  static constexpr std::size_t kRayBlock = 64;  // rays per block of one owner thread
  std::vector<Ray> rays;                        // the geometry it was built for
  double stepMm = 0.0;
  SplatKernel kernel;
  std::int64_t segSteps = 0;
  std::size_t nTasks = 0;
  std::vector<std::size_t> taskBase;   // ray r's tasks: [taskBase[r], taskBase[r + 1])
  std::vector<std::uint32_t> taskRay;  // per task
  std::vector<std::size_t>
      predStart;  // task t's predecessors: preds[predStart[t] .. predStart[t + 1])
  std::vector<std::uint32_t> preds;
  std::vector<std::uint32_t> order;  // tasks by wave (a task's wave: 1 + its predecessors' latest)
  double minTasksPerWave = 0.0;      // the setting it was built with
  double tasksPerWave = 0.0;         // nTasks / nWaves: the bound on its speed-up
  std::uint64_t coveredSteps = 0;    // the steps its rays have inside the grid
  std::uint64_t geometry = 0;        // geometryKey() of the rays it was built for
  bool serial = false;               // too little parallelism: run sequentially

  [[nodiscard]] bool fits(std::span<const Ray> r, double step, const DepositionSettings& s) const {
    const SplatKernel& k = s.kernel;
    if (r.size() != rays.size() || step != stepMm || s.segmentSteps != segSteps ||
        s.minTasksPerWave != minTasksPerWave || k.type != kernel.type ||
        (k.type == SplatKernelType::Gaussian && k.radiusVoxels != kernel.radiusVoxels)) {
      return false;
    }
    for (std::size_t i = 0; i < r.size(); ++i) {
      if (!sameGeometry(r[i], rays[i])) {
        return false;
      }
    }
    return true;
  }
};

namespace {

using Schedule = detail::DepositionSchedule;

template <class T>
Schedule buildSchedule(const Marcher<T>& m, std::span<const Ray> rays, double stepMm,
                       const DepositionSettings& s, std::size_t nBricks) {
  constexpr std::uint32_t kNone = ~std::uint32_t{0};
  const std::size_t nRays = rays.size();
  Schedule sc;
  sc.rays.assign(rays.begin(), rays.end());
  sc.stepMm = stepMm;
  sc.kernel = s.kernel;
  sc.segSteps = s.segmentSteps;
  sc.minTasksPerWave = s.minTasksPerWave;
  // Footprints (parallel), then the graph in task order.
  std::vector<std::vector<std::uint32_t>> fp(nRays);
  std::vector<std::vector<std::uint32_t>> fpOffsets(nRays);
  std::vector<std::uint64_t> covered(nRays);
#pragma omp parallel num_threads(s.threads)
  {
    std::vector<std::uint32_t> seen(nBricks, kNone);
    std::uint32_t stamp = 0;
#pragma omp for schedule(dynamic, 16)
    for (std::size_t i = 0; i < nRays; ++i) {
      covered[i] = m.footprints(rays[i], sc.segSteps, fp[i], fpOffsets[i], seen, stamp);
    }
  }
  sc.taskBase.assign(nRays + 1, 0);
  for (std::size_t i = 0; i < nRays; ++i) {
    sc.taskBase[i + 1] = sc.taskBase[i] + (fpOffsets[i].size() - 1);
    sc.coveredSteps += covered[i];
  }
  const std::size_t nTasks = sc.taskBase[nRays];
  sc.nTasks = nTasks;
  sc.taskRay.resize(nTasks);
  sc.predStart.assign(nTasks + 1, 0);
  std::vector<std::uint32_t> lastTask(nBricks, kNone);
  std::vector<std::uint32_t> lastWave(nBricks, 0);
  std::vector<std::uint32_t> wave(nTasks, 0);
  std::vector<std::uint32_t> predSeen(nTasks, kNone);  // predSeen[p] == t: p listed for task t
  std::uint32_t nWaves = 0;
  for (std::size_t i = 0; i < nRays; ++i) {
    for (std::size_t sg = 0; sg + 1 < fpOffsets[i].size(); ++sg) {
      const auto t = std::uint32_t(sc.taskBase[i] + sg);
      sc.taskRay[t] = std::uint32_t(i);
      std::uint32_t w = 0;
      if (sg > 0) {
        w = wave[t - 1];
        predSeen[t - 1] = t;
        sc.preds.push_back(t - 1);
      }
      const auto bricksOf =
          std::span(fp[i]).subspan(fpOffsets[i][sg], fpOffsets[i][sg + 1] - fpOffsets[i][sg]);
      for (std::uint32_t b : bricksOf) {
        w = std::max(w, lastWave[b]);
        const std::uint32_t p = lastTask[b];
        if (p != kNone && predSeen[p] != t) {
          predSeen[p] = t;
          sc.preds.push_back(p);
        }
      }
      sc.predStart[t + 1] = sc.preds.size();
      ++w;
      for (std::uint32_t b : bricksOf) {
        lastWave[b] = w;
        lastTask[b] = t;
      }
      wave[t] = w;
      nWaves = std::max(nWaves, w);
    }
  }
  // A wave is one link of the longest chain of tasks, so tasks per wave bounds the speed-up
  // (see DepositionSettings::minTasksPerWave).
  sc.tasksPerWave = nWaves > 0 ? double(nTasks) / double(nWaves) : 0.0;
  sc.serial = double(nWaves) * s.minTasksPerWave > double(nTasks) || std::size_t(nWaves) == nTasks;
  if (!sc.serial) {
    std::vector<std::size_t> start(std::size_t(nWaves) + 2, 0);
    for (std::size_t t = 0; t < nTasks; ++t) {
      ++start[wave[t] + 1];
    }
    for (std::size_t w = 1; w < start.size(); ++w) {
      start[w] += start[w - 1];
    }
    sc.order.resize(nTasks);
    for (std::size_t t = 0; t < nTasks; ++t) {
      sc.order[start[wave[t]]++] = std::uint32_t(t);
    }
  }
  return sc;
}

}  // namespace

double AblationState::scheduleTasksPerWave() const {
  return schedule_ ? schedule_->tasksPerWave : 0.0;
}

Ledger AblationState::deposit(std::span<const Ray> rays, const DepositionSettings& settings) {
  settings.validate();
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Ray& r = rays[i];
    if (!(r.energyJ >= 0.0) || !std::isfinite(r.energyJ)) {
      throw InputError("rays[" + std::to_string(i) + "].energyJ",
                       "must be finite and >= 0 J, got " + std::to_string(r.energyJ));
    }
    const double len = glm::length(r.direction);
    if (!std::isfinite(len) || std::abs(len - 1.0) > 1e-6) {
      throw InputError("rays[" + std::to_string(i) + "].direction", "must be a unit vector");
    }
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(r.originMm[a])) {
        throw InputError("rays[" + std::to_string(i) + "].originMm", "must be finite");
      }
    }
  }
  const Ledger step = precision_ == EnergyPrecision::Float
                          ? depositImpl(rays, settings, energyF_.data())
                          : depositImpl(rays, settings, energyD_.data());
  total_ += step;
  ++version_;
#ifdef ABLATE_CHECK_STATE_EVERY_STEP
  ABLATE_CHECK(allFinite());
  ABLATE_CHECK(std::isfinite(total_.imbalanceJ()));
#endif
  return step;
}

template <class T>
Ledger AblationState::depositImpl(std::span<const Ray> rays, const DepositionSettings& s,
                                  T* energy) {
  const Grid& g = grid();
  const double stepMm = s.stepMm > 0.0 ? s.stepMm : g.minSpacingMm();
  if (stepMm < 1e-3 * g.minSpacingMm()) {
    throw InputError("deposition.stepMm", "must be at least 1/1000 of the smallest voxel spacing");
  }
  std::vector<double> alphaFull(256);
  for (std::size_t c = 0; c < 256; ++c) {
    alphaFull[c] = -std::expm1(-muPerMm_[c] * stepMm);
  }

  const Marcher<T> m{g,
                     g.size,
                     std::size_t(g.size.x),
                     std::size_t(g.size.x) * std::size_t(g.size.y),
                     classes_.data(),
                     energy,
                     muPerMm_.data(),
                     thresholdJ_.data(),
                     alphaFull.data(),
                     brickVersion_.data(),
                     brickClass_.data(),
                     version_ + 1,
                     s.simd,
                     bricks_,
                     s.kernel,
                     stepMm,
                     s.cutoffFraction};

  const std::size_t nRays = rays.size();
  std::vector<RayResult> results(nRays);
  // Few rays are not worth a thread team; any schedule gives the same bits.
  constexpr std::size_t kMinRaysPerThread = 128;
  auto sequential = [&] {
    for (std::size_t i = 0; i < nRays; ++i) {
      results[i] = Marcher<T>(m).march(rays[i]);
    }
  };
  if (s.threads == 1 || nRays < kMinRaysPerThread * std::size_t(s.threads)) {
    sequential();
  } else {
    const auto segSteps = std::int64_t(s.segmentSteps);
    bool skip = false;  // the rays moved and the last graph was narrow: one thread, no graph
    bool shortRays = false;  // the last step with these rays marched little of the graph
    bool sameRaysAsLast = false;  // the last step had these rays
    auto diedEarly = [&] {   // (that step's rays were these: see minLiveStepFraction)
      const std::uint64_t marched =
          std::accumulate(lastRaySteps_.begin(), lastRaySteps_.end(), std::uint64_t{0});
      return double(marched) < s.minLiveStepFraction * double(schedule_->coveredSteps);
    };
    if (schedule_ && schedule_->fits(rays, stepMm, s)) {
      sameRaysAsLast = lastGeometry_ == schedule_->geometry;
      shortRays = sameRaysAsLast && diedEarly();
      lastGeometry_ = schedule_->geometry;
    } else {
      const std::uint64_t key = geometryKey(rays, stepMm, s);
      const bool heldStill = key == lastGeometry_;
      lastGeometry_ = key;
      // Before the first graph there is no width to go by: taken as narrow.
      const double lastWidth = schedule_ ? schedule_->tasksPerWave : 0.0;
      if (!heldStill && lastWidth < s.rebuildMinTasksPerWave) {
        skip = true;
      } else {
        auto built = buildSchedule(m, rays, stepMm, s, brickVersion_.size());
        built.geometry = key;
        schedule_ = std::make_shared<const Schedule>(std::move(built));
        ++scheduleBuilds_;
        sameRaysAsLast = heldStill;
        shortRays = heldStill && diedEarly();
      }
    }
    if (skip || shortRays || schedule_->serial) {
      sequential();  // no graph this step, too little work per task, or too narrow a graph
    } else {
      ++threadedSteps_;
      const Schedule& sc = *schedule_;
      // Each thread owns a list of tasks (below: blocks of neighbouring rays, or parts along
      // every ray) and takes them in the schedule's wave order; it may run any of its next
      // kLookAhead tasks whose predecessors are done, and when none is ready it takes a ready
      // one from another thread's window. Each task is claimed once (an atomic exchange) and
      // runs only after its predecessors, so the bits are the sequential ones. Progress, for
      // any owners: the earliest unfinished task in wave order has its predecessors done and
      // heads its owner's window.
      using March = typename Marcher<T>::RayMarch;
      std::vector<March> marches(nRays);
      std::unique_ptr<std::atomic<bool>[]> done(new std::atomic<bool>[sc.nTasks]);
      std::unique_ptr<std::atomic<bool>[]> claimed(new std::atomic<bool>[sc.nTasks]);
      for (std::size_t t = 0; t < sc.nTasks; ++t) {
        done[t].store(false, std::memory_order_relaxed);
        claimed[t].store(false, std::memory_order_relaxed);
      }
      const auto nThreads = std::size_t(s.threads);
      std::vector<std::vector<std::uint32_t>> lists(nThreads);
      for (auto& v : lists) {
        v.reserve(sc.nTasks / nThreads + 1);
      }
      // Owners: in a wide graph (many tasks per wave) each thread owns blocks of kRayBlock
      // neighbouring rays, b ≡ thread (mod threads), and the blocks rarely wait for each
      // other. In a narrow one (alongRaysBelowTasksPerWave) the longest chain runs through
      // the segments of consecutive rays that cross one region (a focus, a needle's tip), and
      // blocks would hand it from core to core with its cache lines; there thread i owns part
      // i of every ray instead (its live steps split evenly: those the last step with these
      // rays marched, else all it has in the grid), so each part of the chain stays on one
      // core and the threads work as a pipeline along the rays.
      const bool alongRays = sc.tasksPerWave < s.alongRaysBelowTasksPerWave;
      const bool knownSteps = sameRaysAsLast && lastRaySteps_.size() == nRays;
      for (const std::uint32_t t : sc.order) {
        const std::uint32_t r = sc.taskRay[t];
        std::size_t owner = (r / Schedule::kRayBlock) % nThreads;
        if (alongRays) {
          const std::size_t sg = t - sc.taskBase[r];
          const auto seg = std::size_t(segSteps);
          const std::size_t live =
              knownSteps ? std::max<std::size_t>(1, (std::size_t(lastRaySteps_[r]) + seg - 1) / seg)
                         : sc.taskBase[r + 1] - sc.taskBase[r];
          owner = std::min(nThreads - 1, sg * nThreads / live);
        }
        lists[owner].push_back(t);
      }
      std::unique_ptr<std::atomic<std::size_t>[]> heads(new std::atomic<std::size_t>[nThreads]);
      for (std::size_t i = 0; i < nThreads; ++i) {
        heads[i].store(0, std::memory_order_relaxed);
      }
      auto ready = [&](std::uint32_t t) {
        for (std::size_t q = sc.predStart[t]; q < sc.predStart[t + 1]; ++q) {
          if (!done[sc.preds[q]].load(std::memory_order_acquire)) {
            return false;
          }
        }
        return true;
      };
      auto run = [&](std::uint32_t t) {
        const std::uint32_t r = sc.taskRay[t];
        const std::size_t sg = t - sc.taskBase[r];
        const bool last = t + 1 == sc.taskBase[r + 1];
        const std::int64_t kEnd =
            last ? std::numeric_limits<std::int64_t>::max() : std::int64_t(sg + 1) * segSteps;
        Marcher<T>(m).segment(marches[r], rays[r], sg == 0, kEnd, last);
        if (last) {
          results[r] = marches[r].r;
        }
        done[t].store(true, std::memory_order_release);
      };
      // The first ready, unclaimed task in list `w`'s window, claimed; or false.
      constexpr std::size_t kLookAhead = 64;
      auto take = [&](std::size_t w) {
        const std::vector<std::uint32_t>& v = lists[w];
        std::size_t i = heads[w].load(std::memory_order_relaxed);
        const std::size_t end = std::min(v.size(), i + kLookAhead);
        for (; i < end; ++i) {
          const std::uint32_t t = v[i];
          if (!claimed[t].load(std::memory_order_relaxed) && ready(t) &&
              !claimed[t].exchange(true, std::memory_order_acq_rel)) {
            run(t);
            return true;
          }
        }
        return false;
      };
#pragma omp parallel num_threads(s.threads)
      {
        const auto tid = std::size_t(omp_get_thread_num());
        const std::vector<std::uint32_t>& mine = lists[tid];
        for (int idle = 0;;) {
          // Move this thread's head past its tasks that have run (only the owner moves it).
          std::size_t h = heads[tid].load(std::memory_order_relaxed);
          while (h < mine.size() && done[mine[h]].load(std::memory_order_acquire)) {
            ++h;
          }
          heads[tid].store(h, std::memory_order_relaxed);
          bool any = take(tid);
          for (std::size_t o = 1; !any && o < nThreads; ++o) {
            any = take((tid + o) % nThreads);
          }
          if (any) {
            idle = 0;
            continue;
          }
          bool left = h < mine.size();
          for (std::size_t o = 1; !left && o < nThreads; ++o) {
            const std::size_t w = (tid + o) % nThreads;
            left = heads[w].load(std::memory_order_relaxed) < lists[w].size();
          }
          if (!left) {
            break;
          }
          if (++idle > 64) {
            std::this_thread::yield();
          }
        }
      }
    }
  }

  Ledger l;
  for (std::size_t i = 0; i < nRays; ++i) {
    l.emittedJ += rays[i].energyJ;
    l.absorbedJ += results[i].absorbedJ;
    l.escapedJ += results[i].escapedJ;
    l.cutoffJ += results[i].cutoffJ;
    l.raySteps += results[i].steps;
  }
  l.rays = nRays;
  if (s.threads > 1) {
    lastRaySteps_.resize(nRays);  // with lastGeometry_: this step's rays
    for (std::size_t i = 0; i < nRays; ++i) {
      lastRaySteps_[i] = std::uint32_t(std::min<std::uint64_t>(results[i].steps, ~std::uint32_t{0}));
    }
  }
  return l;
}

}  // namespace ablate
