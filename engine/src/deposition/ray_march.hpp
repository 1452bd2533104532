#pragma once
// The ray march of one deposition step (paper section 3.2): a ray clipped to the grid takes
// steps of stepMm and a shorter last one, splats its energy at each step's midpoint, loses
// what the voxels took up, and stops when it leaves the grid (escaped) or falls below
// cutoffFraction of its starting energy (cut off). A march may run in segments (the
// threaded scheduler's tasks): RayMarch carries a ray's state from one segment to the next.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include <glm/glm.hpp>

#include "ablate/beam.hpp"
#include "ray_steps.hpp"
#include "splat_kernels.hpp"

namespace ablate::detail {

// One ray's march: full step k's sample sits at a + k·b in index space, and the samples in
// [kIn, kOut) have all eight trilinear neighbours inside the grid.
struct RayMarch {
  Clipped c;
  Steps s;
  glm::dvec3 a{0.0}, b{0.0};
  std::int64_t kIn = 0, kOut = 0;
  std::int64_t k = 0;  // next full step
  double e = 0.0;      // energy the ray carries, J
  // The cut-off: the ray stops once e < stopAt, J (cutoffFraction of its starting energy;
  // with cutoffFraction 0 the smallest positive double, so that it stops at e <= 0).
  double stopAt = 0.0;
  bool cutOff = false;
  std::size_t brick = ~std::size_t{0};          // brick of the last interior sample's corner
  int uniformClass = -1;                        // its one tissue class, or -1 when mixed
  std::uint64_t markedKey = ~std::uint64_t{0};  // the bricks this ray marked last
  RayResult r;
};

// The full steps k in [0, full) whose sample a + k·b lies in [0, n − 1) along one axis. The
// sample coordinate is monotonic in k (rounding is monotonic), so the set is an interval:
// estimated by division, then settled with the exact test.
inline void axisInterior(double a, double b, int n, std::int64_t full, std::int64_t& lo,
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

template <class T>
struct Marcher {
  Splatter<T> splatter;
  const Grid* grid;
  const double* mu;                // per class, 1/mm
  const double* alphaFull;         // per class, for a full step
  const std::int16_t* brickClass;  // per brick: its one tissue class, or -1
  double stepMm;
  double cutoffFraction;
  bool simd;  // the AVX2 kernel where the CPU has it

  // Sets a march up for `ray` (with no full steps when it has no energy, misses the grid or
  // is shorter than one step); finish() completes it either way.
  void start(RayMarch& m, const Ray& ray) const {
    m = RayMarch{};
    m.e = ray.energyJ;
    if (!(m.e > 0.0)) {
      m.e = 0.0;
      return;
    }
    m.c = clipToGrid(*grid, ray);
    if (!m.c.hit()) {
      return;
    }
    m.s = stepsOf(m.c, stepMm);
    const double stopBelow = cutoffFraction * ray.energyJ;
    m.stopAt = stopBelow > 0.0 ? stopBelow : std::numeric_limits<double>::denorm_min();
    m.a = m.c.p0 + (m.c.tEnter + 0.5 * stepMm) * m.c.dir;
    m.b = stepMm * m.c.dir;
    m.kIn = 0;
    m.kOut = m.s.full;
    for (int ax = 0; ax < 3; ++ax) {
      std::int64_t lo = 0, hi = 0;
      axisInterior(m.a[ax], m.b[ax], splatter.n[ax], m.s.full, lo, hi);
      m.kIn = std::max(m.kIn, lo);
      m.kOut = std::min(m.kOut, hi);
    }
    if (m.kOut < m.kIn) {
      m.kIn = m.kOut = 0;
    }
  }

  // Takes `took` from the ray for one step; true when that cut it off.
  static bool account(RayMarch& m, double took) {
    m.r.absorbedJ += took;
    m.e -= took;
    ++m.r.steps;
    ++m.k;
    m.cutOff = m.e < m.stopAt;
    return m.cutOff;
  }

  // The full steps of a started march up to kEnd (at most s.full). Trilinear samples before
  // kIn and from kOut on may lie at the grid's edge and are tested; those between are
  // interior by construction (the hot loop). Stops early when the ray is cut off.
  template <class Splat8>
  inline void stepsTo(RayMarch& m, std::int64_t kEnd, const Splat8& splat8) const {
    kEnd = std::min(kEnd, m.s.full);
    if (m.cutOff) {
      return;
    }
    auto full = [this](std::uint8_t cc) { return alphaFull[cc]; };
    if (splatter.kernel.type != SplatKernelType::Trilinear) {
      while (m.k < kEnd) {
        if (account(m, splatter.gaussian(m.a + double(m.k) * m.b, m.e, full, m.markedKey))) {
          return;
        }
      }
      return;
    }
    auto checked = [&](std::int64_t end) {
      while (m.k < end) {
        const glm::dvec3 p = m.a + double(m.k) * m.b;
        if (splatter.interior(p)) {  // all eight neighbours exist: one step of the hot loop
          if (!interiorRun(m, m.k + 1, splat8)) {
            return false;
          }
        } else if (account(m, splatter.trilinear(p, m.e, full, m.markedKey))) {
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

  // The interior samples [m.k, end) through the Splat8 kernel, each taken up as account()
  // does, with the march's and the marcher's state in locals: the kernel's vector stores may
  // alias anything, so fields read through `this` or `m` would be reloaded (and m.e stored
  // and reloaded) at every step. A cell changes its lower corner's brick and the next one
  // along each axis where that corner is its brick's last voxel. False when cut off.
  template <class Splat8>
  [[gnu::always_inline]] inline bool interiorRun(RayMarch& m, std::int64_t end,
                                                 const Splat8& splat8) const {
    // Samples ahead whose cell is prefetched: a ray that crosses rows or planes meets new
    // cache lines at every step, which no neighbouring ray may have brought in.
    constexpr std::int64_t kPrefetch = 8;
    T* const en = splatter.energy;
    const std::uint8_t* const cl = splatter.cls;
    const std::size_t syL = splatter.sy, szL = splatter.sz;
    const BrickMarks marks = splatter.marks;
    const std::size_t nbx = std::size_t(marks.bricks.x), nbxy = nbx * std::size_t(marks.bricks.y);
    const std::int16_t* const bc = brickClass;
    const glm::dvec3 a = m.a, b = m.b;
    const double stopAt = m.stopAt;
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
        // Clamped to this run, so it is an interior cell.
        const glm::dvec3 q = a + double(std::min(k + kPrefetch, last)) * b;
        const T* c = en + (std::size_t(int(q.x)) + std::size_t(int(q.y)) * syL +
                           std::size_t(int(q.z)) * szL);
        __builtin_prefetch(c);
        __builtin_prefetch(c + syL);
        __builtin_prefetch(c + szL);
        __builtin_prefetch(c + szL + syL);
      }
      const glm::dvec3 p = a + double(k) * b;
      const glm::ivec3 cell(int(p.x), int(p.y), int(p.z));
      const std::size_t base =
          std::size_t(cell.x) + std::size_t(cell.y) * syL + std::size_t(cell.z) * szL;
      const std::size_t b0 = std::size_t(cell.x >> kBrickLog) +
                             nbx * std::size_t(cell.y >> kBrickLog) +
                             nbxy * std::size_t(cell.z >> kBrickLog);
      if (b0 != brick) {
        brick = b0;
        uniform = bc[b0];
      }
      const double took = splat8(en, cl, base, syL, szL, e, p.x - double(cell.x),
                                 p.y - double(cell.y), p.z - double(cell.z), uniform);
      if (took > 0.0) {
        marks.markIfNew(BrickMarks::key(b0, cell, cell + 1), markedKey);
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
  void finish(RayMarch& m, const Ray& ray) const {
    RayResult& r = m.r;
    if (!(ray.energyJ > 0.0)) {
      return;
    }
    if (!m.c.hit()) {
      r.escapedJ = ray.energyJ;
      return;
    }
    if (!m.cutOff && m.s.remMm > 0.0) {
      const double rem = m.s.remMm;
      auto partial = [this, rem](std::uint8_t cl) { return -std::expm1(-mu[cl] * rem); };
      const double t = m.c.tEnter + double(m.s.full) * stepMm + 0.5 * rem;
      account(m, splatter.splat(m.c.p0 + t * m.c.dir, m.e, partial, m.markedKey));
    }
    if (m.cutOff) {
      r.cutoffJ =
          m.e;  // may be a rounding residue of a few ulp below zero; kept so the ledger closes
      return;
    }
    r.escapedJ = m.e;
  }

  // One segment of a ray's march: sets it up when `first`, marches the full steps up to kEnd,
  // and completes it (the shorter last step, escape, cut-off) when `last`.
  template <class Splat8>
  void segmentWith(RayMarch& m, const Ray& ray, bool first, std::int64_t kEnd, bool last,
                   const Splat8& splat8) const {
    if (first) {
      start(m, ray);
    }
    stepsTo(m, kEnd, splat8);
    if (last) {
      finish(m, ray);
    }
  }

  // Marches the full steps [m.k, kEnd) of `ray` (see segmentWith).
  void segment(RayMarch& m, const Ray& ray, bool first, std::int64_t kEnd, bool last) const {
#if ABLATE_DEPOSIT_X86
    if constexpr (std::is_same_v<T, float>) {
      if (simd && hasAvx2()) {
        segmentAvx2(m, ray, first, kEnd, last);
        return;
      }
    }
#endif
    segmentWith(m, ray, first, kEnd, last, Splat8Scalar<T>{alphaFull, splatter.thr});
  }

  RayResult march(const Ray& ray) const {
    RayMarch m;
    segment(m, ray, true, std::numeric_limits<std::int64_t>::max(), true);
    return m.r;
  }

#if ABLATE_DEPOSIT_X86
  // flatten: the loop and its kernel are inlined here and compiled for AVX2 as one.
  [[gnu::target("avx2"), gnu::flatten]] void segmentAvx2(RayMarch& m, const Ray& ray, bool first,
                                                         std::int64_t kEnd, bool last) const {
    segmentWith(m, ray, first, kEnd, last, Splat8Avx2{alphaFull, splatter.thr});
  }
#endif
};

}  // namespace ablate::detail
