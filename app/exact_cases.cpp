#include "exact_cases.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/glm.hpp>

#include "ablate/error.hpp"

namespace ablate::exact {
namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Deposits the rays once, timing the step alone.
double timedDeposit(AblationState& st, const std::vector<Ray>& rays, const DepositionSettings& ds) {
  const auto t0 = Clock::now();
  st.deposit(rays, ds);
  return secondsSince(t0);
}

}  // namespace

DepositionSettings Knobs::deposition() const {
  DepositionSettings ds;
  ds.kernel = kernel;
  ds.stepMm = stepFactor * voxelMm;
  ds.cutoffFraction = 0.0;  // exact laws assume rays run to the end of the block
  ds.threads = threads;
  return ds;
}

double Outcome::relativeError() const {
  return std::abs(value - exact) / std::abs(exact);
}

AblationState homogeneousBlock(glm::ivec3 size, double voxelMm, double muPerMm,
                               double thresholdJPerMl, EnergyPrecision precision) {
  Grid g;
  g.size = size;
  g.spacingMm = glm::dvec3(voxelMm);
  TissueTable t;
  t.tissues.push_back(Tissue{"vacuum", 0.0, 0.0, false});
  t.tissues.push_back(Tissue{"tissue", muPerMm, thresholdJPerMl, false});
  return {ClassVolume(g, std::uint8_t{1}), t, precision};
}

ToolState poseAt(glm::dvec3 tipMm, glm::dvec3 direction) {
  ToolState s;
  s.tipMm = tipMm;
  s.orientation = orientationFromDirection(direction);
  s.energyOn = true;
  return s;
}

Outcome halfSpaceDepth(const Knobs& k, int fluenceOffsets) {
  ABLATE_CHECK(fluenceOffsets >= 1);
  const double h = k.voxelMm, mu = 0.5, eth = 1.0, fluence = 10.0;
  const double w = 4.0, depth = 14.0;
  const glm::ivec3 n(int(std::lround(w / h)), int(std::lround(w / h)), int(std::lround(depth / h)));
  // The aperture tiles the block's cross-section exactly with m × m rays.
  const int m = std::max(1, int(std::lround(w / (k.raySpacingFactor * h))));
  const double s = w / m;
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Square, 0.5 * (m - 1) * s + 1e-9};
  b.raySpacingMm = s;
  const double c = 0.5 * w - 0.5 * h;  // block spans [-h/2, W - h/2] laterally
  const ToolState pose = poseAt({c, c, -0.5 * h - 1.0}, {0, 0, 1});
  const DepositionSettings ds = k.deposition();
  Outcome o;
  o.exact = fluence / eth - 1.0 / mu;
  double signedErr = 0.0;
  for (int i = 0; i < fluenceOffsets; ++i) {
    const double f = fluence + i * eth * h / fluenceOffsets;
    AblationState st = homogeneousBlock(n, h, mu, eth * 1000.0, k.precision);  // J/mm³ -> J/mL
    const auto rays = castRays(b, pose, f * w * w);
    o.depositS = std::min(o.depositS, timedDeposit(st, rays, ds));
    const double d = double(st.ablatedCount()) * h * h * h / (w * w);
    signedErr += (d - (f / eth - 1.0 / mu)) / fluenceOffsets;
    o.stateHash = st.stateHash();
  }
  o.value = o.exact + signedErr;
  return o;
}

Outcome gaussianBeamVolume(const Knobs& k, double incidenceDeg, int offsets) {
  ABLATE_CHECK(offsets >= 1);
  const double h = k.voxelMm, sigma = 2.0, f0 = 10.0, mu = 0.5, eth = 1.0;
  const glm::ivec3 n(int(std::lround(24.0 / h)), int(std::lround(24.0 / h)),
                     int(std::lround(12.0 / h)));
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Disk, 4.5 * sigma};
  b.profile = Profile::Gaussian;
  b.sigmaMm = sigma;
  b.raySpacingMm = k.raySpacingFactor * h;
  const double q = 2.0 * std::numbers::pi * sigma * sigma * f0;
  const double th = incidenceDeg * std::numbers::pi / 180.0;
  const glm::dvec3 dir(std::sin(th), 0.0, std::cos(th));
  const DepositionSettings ds = k.deposition();
  Outcome o;
  o.exact =
      q / eth - (2.0 * std::numbers::pi * sigma * sigma / mu) * (1.0 + std::log(f0 * mu / eth));
  double sum = 0.0;
  for (int i = 0; i < offsets; ++i) {
    AblationState st = homogeneousBlock(n, h, mu, eth * 1000.0, k.precision);
    const double shift = h * double(i) / offsets;
    // Aim near the centre of the top face (the lesion centred for oblique beams too); the tip
    // sits 5 mm back along the beam.
    const glm::dvec3 entry(0.5 * (n.x - 1) * h - 2.0 * std::tan(th) + shift,
                           0.5 * (n.y - 1) * h + shift, -0.5 * h);
    const auto rays = castRays(b, poseAt(entry - 5.0 * dir, dir), q);
    o.depositS = std::min(o.depositS, timedDeposit(st, rays, ds));
    sum += double(st.ablatedCount()) * h * h * h / offsets;
    o.stateHash = st.stateHash();
  }
  o.value = sum;
  return o;
}

Outcome chainLength(const Knobs& k) {
  const double h = k.voxelMm, mu = 0.25, tauJPerMm = 1.0, q = 20.0;
  const int voxels = int(std::ceil(30.0 / h));
  // Threshold per voxel τ·h J on a voxel of h³ mm³ = h³/1000 mL.
  const double thresholdJPerMl = tauJPerMm * h / (h * h * h * 1e-3);
  const DepositionSettings ds = k.deposition();
  Outcome o;
  auto count = [&](double energyJ) {
    AblationState st = homogeneousBlock({voxels, 1, 1}, h, mu, thresholdJPerMl, k.precision);
    const std::vector<Ray> rays{Ray{{-2.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, energyJ}};
    o.depositS = std::min(o.depositS, timedDeposit(st, rays, ds));
    o.stateHash = st.stateHash();
    return double(st.ablatedCount());
  };
  // The ablated count is a non-decreasing step function of the energy: equal counts at both
  // ends of an interval mean it is constant there, so bisecting only around the jumps gives
  // the exact mean over one quantisation period [q, q + τh).
  const double period = tauJPerMm * h;
  const double tol = 1e-9 * period;
  auto integrate = [&](auto&& self, double a, double b, double na, double nb) -> double {
    if (na == nb) {
      return na * (b - a);
    }
    if (b - a < tol) {
      return 0.5 * (na + nb) * (b - a);
    }
    const double m = 0.5 * (a + b);
    const double nm = count(m);
    return self(self, a, m, na, nm) + self(self, m, b, nm, nb);
  };
  const double meanCount =
      integrate(integrate, q, q + period, count(q), count(q + period)) / period;
  // Over the same period the exact length averages Q/τ + h/2 − 1/μ.
  o.exact = (q + 0.5 * period) / tauJPerMm - 1.0 / mu;
  o.value = meanCount * h;
  return o;
}

}  // namespace ablate::exact
