// The Pennes stencil and the damage integrals over the solved box. Compiled with
// -ffp-contract=off: each voxel's result is the same IEEE operations in the same order
// whatever the SIMD width the loop is vectorised to, so the AVX2 clone and the baseline
// agree bit for bit, and so do thread counts (threads own whole z-slices).
#include <cmath>
#include <cstddef>

#include "bioheat_detail.hpp"

namespace ablate::detail {

namespace {

constexpr int kLanes = 8;  // fixed lanes of the perfusion sum (independent of SIMD width)

struct Row {
  const double* t;
  double* next;
  const float* invC;
  const float* perf;
  const float* gx;
  const float* gy;
  const float* gz;
  std::ptrdiff_t sy;
  std::ptrdiff_t sz;
  int n;
};

// One row of the stencil: the x loop vectorises (float coefficients widened to double).
__attribute__((target_clones("avx2", "default"))) double sweepRow(const Row& r, double dtS,
                                                                  double bloodC) {
  const double* __restrict t = r.t;
  double* __restrict next = r.next;
  const float* __restrict invC = r.invC;
  const float* __restrict perf = r.perf;
  const float* __restrict gx = r.gx;
  const float* __restrict gy = r.gy;
  const float* __restrict gz = r.gz;
  const std::ptrdiff_t sy = r.sy;
  const std::ptrdiff_t sz = r.sz;
#pragma omp simd
  for (int i = 0; i < r.n; ++i) {
    const double ti = t[i];
    const double fx = double(gx[i - 1]) * (t[i - 1] - ti) + double(gx[i]) * (t[i + 1] - ti);
    const double fy = double(gy[i - sy]) * (t[i - sy] - ti) + double(gy[i]) * (t[i + sy] - ti);
    const double fz = double(gz[i - sz]) * (t[i - sz] - ti) + double(gz[i]) * (t[i + sz] - ti);
    const double flux = ((fx + fy) + fz) - double(perf[i]) * (ti - bloodC);
    next[i] = ti + (double(invC[i]) * dtS) * flux;
  }
  double lane[kLanes] = {};
  int i = 0;
  for (; i + kLanes <= r.n; i += kLanes) {
    for (int l = 0; l < kLanes; ++l) {
      lane[l] += double(perf[i + l]) * (t[i + l] - bloodC);
    }
  }
  for (int l = 0; i + l < r.n; ++l) {
    lane[l] += double(perf[i + l]) * (t[i + l] - bloodC);
  }
  return ((lane[0] + lane[1]) + (lane[2] + lane[3])) + ((lane[4] + lane[5]) + (lane[6] + lane[7]));
}

}  // namespace

double bioheatSweep(BioheatBox& box, double dtS, double bloodC, int threads) {
  const glm::ivec3 p = box.padded;
  std::vector<double> perSlice(std::size_t(p.z), 0.0);
  const std::ptrdiff_t sy = p.x;
  const std::ptrdiff_t sz = std::ptrdiff_t(p.x) * p.y;
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int z = 1; z < p.z - 1; ++z) {
    double slice = 0.0;
    for (int y = 1; y < p.y - 1; ++y) {
      const std::size_t o = box.at(1, y, z);
      const Row r{box.tempC.data() + o,
                  box.nextC.data() + o,
                  box.invCapacity.data() + o,
                  box.perfusion.data() + o,
                  box.gx.data() + o,
                  box.gy.data() + o,
                  box.gz.data() + o,
                  sy,
                  sz,
                  p.x - 2};
      slice += sweepRow(r, dtS, bloodC);
    }
    perSlice[std::size_t(z)] = slice;
  }
  double sum = 0.0;
  for (const double s : perSlice) {
    sum += s;
  }
  return sum;
}

void bioheatDamage(BioheatBox& box, const DamageConstants& d, double dtS, int threads) {
  const glm::ivec3 p = box.padded;
  const double dtMin = dtS / 60.0;
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int z = 1; z < p.z - 1; ++z) {
    for (int y = 1; y < p.y - 1; ++y) {
      for (int x = 1; x < p.x - 1; ++x) {
        const std::size_t i = box.at(x, y, z);
        if (box.kind[i] != kFree) {
          continue;
        }
        const double t = box.tempC[i];
        // CEM43 = Σ R^(43 − T)·Δt, R = 0.5 at or above 43 °C and 0.25 below.
        const double log2R = t >= 43.0 ? -1.0 : -2.0;  // R = 2^log2R
        box.cem43Min[i] = float(double(box.cem43Min[i]) + std::exp2(log2R * (43.0 - t)) * dtMin);
        if (t >= d.minArrheniusC) {
          const std::uint8_t c = box.tissue[i];
          const double rate = d.aPerS[c] * std::exp(-d.eaOverR[c] / (t + 273.15));
          box.omega[i] = float(double(box.omega[i]) + rate * dtS);
        }
      }
    }
  }
}

}  // namespace ablate::detail
