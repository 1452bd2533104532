#include "ablate/deposition.hpp"

#include <cmath>
#include <limits>
#include <numbers>

#include <gtest/gtest.h>
#include <glm/glm.hpp>

#include "ablate/error.hpp"
#include "engine_test_util.hpp"

using namespace ablate;
using ablate::testing::homogeneousState;
using ablate::testing::poseAt;

namespace {

// One ray along +x through the centres of a chain of N voxels of 10 mm (1 mL each), so a
// threshold of T J/mL is T J per voxel and one step (10 mm) absorbs α = 1 − exp(−10 μ).
struct Chain {
  int n;
  double alpha;
  double thresholdJ;
  AblationState state;
  Chain(int voxels, double a, double t, EnergyPrecision p = EnergyPrecision::Double)
      : n(voxels),
        alpha(a),
        thresholdJ(t),
        state(homogeneousState({voxels, 1, 1}, 10.0, a >= 1.0 ? 1e3 : -std::log1p(-a) / 10.0, t,
                               p)) {}
  Ledger shoot(double q, int pulses = 1) {
    Ray r;
    r.originMm = {-30.0, 0.0, 0.0};
    r.direction = {1.0, 0.0, 0.0};
    r.energyJ = q / pulses;
    DepositionSettings s;
    s.cutoffFraction = 0.0;
    Ledger total;
    for (int i = 0; i < pulses; ++i) total += state.deposit(std::span(&r, 1), s);
    return total;
  }
  [[nodiscard]] int ablated() const { return int(state.ablatedCount()); }
};

int expectedAblated(double q, double t, double a) {
  if (a * q < t) return 0;
  return int(std::floor(q / t - 1.0 / a)) + 1;
}

}  // namespace

TEST(Chain, AblatedCountFollowsTheClosedForm) {
  for (double a : {0.1, 0.25, 0.5, 0.9}) {
    for (double q : {0.5, 3.0, 5.3, 12.7, 40.0}) {
      Chain c(64, a, 1.0);
      c.shoot(q);
      EXPECT_EQ(c.ablated(), std::max(0, std::min(64, expectedAblated(q, 1.0, a))))
          << "alpha " << a << " Q " << q;
    }
  }
}

TEST(Chain, TailDecaysGeometricallyBehindTheAblatedVoxels) {
  const double a = 0.5, t = 1.0, q = 5.3;
  Chain c(40, a, t);
  c.shoot(q);
  const int n = expectedAblated(q, t, a);
  ASSERT_EQ(n, 4);
  for (int i = 0; i < n; ++i) EXPECT_EQ(c.state.energyJ(std::size_t(i)), t);
  for (int j = 0; n + j < 40; ++j) {
    const double expected = a * (q - n * t) * std::pow(1.0 - a, j);
    EXPECT_NEAR(c.state.energyJ(std::size_t(n + j)), expected, 1e-12 * q) << "j " << j;
  }
  // What leaves the chain: (Q − nT)(1 − α)^(N−n).
  EXPECT_NEAR(c.state.total().escapedJ, (q - n * t) * std::pow(1.0 - a, 40 - n), 1e-12);
}

TEST(Chain, NothingAblatesBelowAlphaQEqualsT) {
  Chain c(16, 0.25, 1.0);
  c.shoot(3.99);  // αQ < T
  EXPECT_EQ(c.ablated(), 0);
  EXPECT_NEAR(c.state.energyJ(0), 0.25 * 3.99, 1e-15);
}

TEST(Chain, ReachingTheThresholdExactlyCountsAsAblated) {
  // α = 1/2, T = 1, Q = 3: voxel 1 takes 1, voxel 2 receives exactly 2·α = 1 = T.
  Chain c(8, 0.5, 1.0, EnergyPrecision::Float);
  c.shoot(3.0);
  EXPECT_EQ(c.state.energyJ(1), 1.0);
  EXPECT_TRUE(c.state.ablated(1));
  EXPECT_EQ(c.ablated(), 2);
}

TEST(Chain, FullAbsorptionStopsWithExactlyZeroEnergy) {
  Chain c(16, 1.0, 1.0);
  const Ledger l = c.shoot(5.75);
  EXPECT_EQ(c.ablated(), 5);  // ⌊Q/T⌋
  EXPECT_EQ(c.state.energyJ(5), 0.75);
  EXPECT_EQ(c.state.energyJ(6), 0.0);
  EXPECT_EQ(l.escapedJ, 0.0);
  EXPECT_EQ(l.cutoffJ, 0.0);
  EXPECT_EQ(l.absorbedJ, 5.75);
}

TEST(Chain, SplittingIntoPulsesChangesNothing) {
  for (double a : {0.3, 0.5, 0.8}) {
    Chain one(48, a, 2.0), many(48, a, 2.0);
    one.shoot(23.0, 1);
    many.shoot(23.0, 64);
    EXPECT_EQ(one.ablated(), many.ablated());
    for (int i = 0; i < 48; ++i)
      EXPECT_NEAR(one.state.energyJ(std::size_t(i)), many.state.energyJ(std::size_t(i)), 1e-12)
          << "voxel " << i << " alpha " << a;
  }
}

// ---------------------------------------------------------------------------------------------
// Continuum laws

namespace {
// Uniform parallel beam of fluence F (J/mm²) normally into a W×W×D mm half-space block; the
// aperture tiles the block's cross-section exactly. Returns the mean ablated depth in mm.
double halfSpaceDepth(double h, double raySpacingFactor, double stepFactor, double fluence,
                      double mu, double eth) {
  const double w = 4.0;
  const double depth = 14.0;
  const glm::ivec3 n(int(std::lround(w / h)), int(std::lround(w / h)), int(std::lround(depth / h)));
  AblationState st = homogeneousState(n, h, mu, eth * 1000.0);  // J/mm³ -> J/mL
  const int m = int(std::lround(w / (raySpacingFactor * h)));
  const double s = w / m;
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Square, 0.5 * (m - 1) * s + 1e-9};
  b.raySpacingMm = s;
  // Block spans [-h/2, W - h/2] laterally; aperture centred on it, 1 mm above the top face.
  const double c = 0.5 * w - 0.5 * h;
  const auto rays = castRays(b, poseAt({c, c, -0.5 * h - 1.0}, {0, 0, 1}), fluence * w * w);
  EXPECT_EQ(rays.size(), std::size_t(m) * std::size_t(m));
  DepositionSettings ds;
  ds.stepMm = stepFactor * h;
  ds.cutoffFraction = 0.0;
  st.deposit(rays, ds);
  return double(st.ablatedCount()) * h * h * h / (w * w);
}
}  // namespace

TEST(Continuum, HalfSpaceDepthConvergesToFOverEthMinusOneOverMu) {
  // d = F/e_th − 1/μ = 8 mm. Voxel counts quantise the depth to h, so each resolution averages
  // eight fluences spread over one quantisation period (F + k·e_th·h/8): the mean error then
  // measures the model's convergence, not where the front happens to fall inside a voxel.
  // Rays lie between voxel centres and are refined faster than the voxels: at a fixed ratio
  // of ray spacing to voxel size, trilinear splats of incommensurate rays alias the fluence
  // over voxel columns, a bias that does not vanish with h alone.
  const double fluence = 10.0, mu = 0.5, eth = 1.0;
  double prev = INFINITY;
  for (const auto& [h, rayFactor] :
       {std::pair{1.0, 0.7}, std::pair{0.5, 0.35}, std::pair{0.25, 0.175}}) {
    double err = 0.0;
    for (int k = 0; k < 8; ++k) {
      const double f = fluence + k * eth * h / 8.0;
      err += (halfSpaceDepth(h, rayFactor, 0.5, f, mu, eth) - (f / eth - 1.0 / mu)) / 8.0;
    }
    err = std::abs(err);
    RecordProperty("depth_error_h" + std::to_string(h), std::to_string(err));
    EXPECT_LT(err, prev) << "h " << h;
    prev = err;
  }
  EXPECT_LT(prev, 0.01);
}

TEST(Continuum, BelowThresholdFluenceAblatesNothing) {
  // Rays through voxel centres: the discrete threshold fluence e_th·h/α exceeds e_th/μ = 2.
  EXPECT_EQ(halfSpaceDepth(0.5, 1.0, 1.0, 1.99, 0.5, 1.0), 0.0);
  // Rays between voxel centres spread unevenly over voxel columns; still nothing well below.
  EXPECT_EQ(halfSpaceDepth(0.5, 0.7, 0.5, 1.5, 0.5, 1.0), 0.0);
}

namespace {
double gaussianBeamVolumeMm3(double incidenceDeg) {
  const double h = 0.5, sigma = 2.0, f0 = 10.0, mu = 0.5, eth = 1.0;
  const glm::ivec3 n(48, 48, 24);
  AblationState st = homogeneousState(n, h, mu, eth * 1000.0);
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Disk, 4.5 * sigma};
  b.profile = Profile::Gaussian;
  b.sigmaMm = sigma;
  b.raySpacingMm = 0.25;
  const double q = 2.0 * std::numbers::pi * sigma * sigma * f0;
  const double th = incidenceDeg * std::numbers::pi / 180.0;
  const glm::dvec3 dir(std::sin(th), 0.0, std::cos(th));
  // Aim at the centre of the top face; the tip sits 5 mm back along the beam.
  const glm::dvec3 entry(0.5 * (n.x - 1) * h - 0.25 * 8.0 * std::tan(th), 0.5 * (n.y - 1) * h,
                         -0.5 * h);
  const auto rays = castRays(b, poseAt(entry - 5.0 * dir, dir), q);
  DepositionSettings ds;
  ds.stepMm = 0.5 * h;
  ds.cutoffFraction = 0.0;
  st.deposit(rays, ds);
  return double(st.ablatedCount()) * h * h * h;
}
}  // namespace

TEST(Continuum, GaussianBeamVolumeMatchesClosedFormAtAnyIncidence) {
  const double sigma = 2.0, f0 = 10.0, mu = 0.5, eth = 1.0;
  const double q = 2.0 * std::numbers::pi * sigma * sigma * f0;
  const double exact =
      q / eth - (2.0 * std::numbers::pi * sigma * sigma / mu) * (1.0 + std::log(f0 * mu / eth));
  for (double deg : {0.0, 30.0}) {
    const double v = gaussianBeamVolumeMm3(deg);
    RecordProperty("volume_ratio_" + std::to_string(int(deg)), std::to_string(v / exact));
    EXPECT_NEAR(v / exact, 1.0, 0.05)
        << "incidence " << deg << "° volume " << v << " exact " << exact;
  }
}

// ---------------------------------------------------------------------------------------------
// Ledger, symmetry, hard cases, determinism

namespace {
std::vector<std::pair<std::string, BeamSpec>> beamsForLedger() {
  std::vector<std::pair<std::string, BeamSpec>> v;
  BeamSpec p;
  p.shape = ParallelBeam{ApertureShape::Disk, 3.0};
  p.raySpacingMm = 1.3;
  v.emplace_back("parallel", p);
  BeamSpec c;
  c.shape = ConeBeam{1.5, 20.0};
  c.raySpacingMm = 1.0;
  c.profile = Profile::Gaussian;
  c.sigmaMm = 1.0;
  v.emplace_back("cone", c);
  BeamSpec f;
  f.shape = FocusedBeam{6.0, 10.0};
  f.raySpacingMm = 1.5;
  v.emplace_back("focused", f);
  BeamSpec n;
  n.shape = NeedleBeam{4.0};
  n.rays = 24;
  v.emplace_back("needle", n);
  return v;
}
}  // namespace

TEST(Ledger, ClosesForEveryBeamAndKernelOver1000Steps) {
  for (const auto& [name, beam] : beamsForLedger()) {
    for (SplatKernelType k : {SplatKernelType::Trilinear, SplatKernelType::Gaussian}) {
      AblationState st = homogeneousState({20, 20, 20}, 1.0, 0.05, 30.0);
      DepositionSettings ds;
      ds.kernel.type = k;
      const bool needle = std::holds_alternative<NeedleBeam>(beam.shape);
      const ToolState pose =
          needle ? poseAt({9.5, 9.5, 12.0}, {0, 0, 1}) : poseAt({9.5, 9.5, -3.0}, {0.1, 0.05, 1});
      const auto rays = castRays(beam, pose, 0.5);
      for (int i = 0; i < 1000; ++i) {
        const Ledger l = st.deposit(rays, ds);
        ASSERT_NEAR(l.imbalanceJ(), 0.0, 1e-9 * l.emittedJ) << name << " step " << i;
      }
      const Ledger& t = st.total();
      EXPECT_NEAR(t.emittedJ, 500.0, 1e-9);
      EXPECT_NEAR(t.imbalanceJ(), 0.0, 1e-9 * t.emittedJ) << name;
      // The state holds exactly what the ledger says was absorbed.
      EXPECT_NEAR(st.totalEnergyJ(), t.absorbedJ, 1e-9 * t.emittedJ) << name;
      EXPECT_GT(t.absorbedJ, 0.0) << name;
    }
  }
}

namespace {
// Index permutation mapping a beam along +z onto each signed axis in an N³ cube.
glm::ivec3 mapIndex(glm::ivec3 p, int axis, bool negative, int n) {
  glm::ivec3 q = p;
  if (negative) q.z = n - 1 - q.z;
  if (axis == 0) return {q.z, q.x, q.y};
  if (axis == 1) return {q.y, q.z, q.x};
  return q;
}

AblationState shootAlong(int axis, bool negative, const BeamSpec& b, double energy) {
  const int n = 16;
  AblationState st = homogeneousState({n, n, n}, 1.0, 0.3, 20.0);
  glm::dvec3 dir(0.0);
  dir[axis] = negative ? -1.0 : 1.0;
  const glm::dvec3 c(7.5);
  const auto rays = castRays(b, poseAt(c - (8.0 + 2.0) * dir, dir), energy);
  DepositionSettings ds;
  st.deposit(rays, ds);
  return st;
}
}  // namespace

TEST(Symmetry, BeamsAlongEachAxisAgreeUpToIndexPermutation) {
  BeamSpec aligned;  // rays through voxel centres: no two rays share a voxel, results exact
  aligned.shape = ParallelBeam{ApertureShape::Square, 2.0};
  aligned.raySpacingMm = 1.0;
  BeamSpec mixed;  // overlapping splats: equal to float rounding
  mixed.shape = ParallelBeam{ApertureShape::Disk, 3.0};
  mixed.raySpacingMm = 0.7;
  for (const auto& [b, tol] : {std::pair{aligned, 0.0}, std::pair{mixed, 2e-5}}) {
    const AblationState ref = shootAlong(2, false, b, 200.0);
    for (int axis = 0; axis < 3; ++axis) {
      for (bool neg : {false, true}) {
        const AblationState st = shootAlong(axis, neg, b, 200.0);
        EXPECT_EQ(st.ablatedCount(), ref.ablatedCount()) << axis << neg;
        double worst = 0.0;
        for (int k = 0; k < 16; ++k)
          for (int j = 0; j < 16; ++j)
            for (int i = 0; i < 16; ++i) {
              const glm::ivec3 q = mapIndex({i, j, k}, axis, neg, 16);
              const double a = ref.energyJ(ref.grid().linear(i, j, k));
              const double e = st.energyJ(st.grid().linear(q.x, q.y, q.z));
              worst = std::max(worst, std::abs(a - e) / 0.02);  // relative to the threshold
            }
        EXPECT_LE(worst, tol) << "axis " << axis << " negative " << neg;
      }
    }
  }
}

TEST(HardCases, VanishingAttenuationNeitherCreatesEnergyNorHangs) {
  AblationState st = homogeneousState({32, 32, 32}, 1.0, 1e-9, 10.0);
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Disk, 5.0};
  const auto rays = castRays(b, poseAt({15.5, 15.5, -2.0}, {0.3, 0.1, 1.0}), 10.0);
  const Ledger l = st.deposit(rays, {});
  EXPECT_NEAR(l.imbalanceJ(), 0.0, 1e-15 * l.emittedJ);
  EXPECT_GT(l.absorbedJ, 0.0);
  EXPECT_LT(l.absorbedJ, 1e-6 * l.emittedJ);  // ~ μ·path
  EXPECT_LE(st.totalEnergyJ(), l.emittedJ);
}

TEST(HardCases, ZeroThresholdAbsorbsNothing) {
  AblationState st = homogeneousState({16, 16, 16}, 1.0, 0.5, 0.0);
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Disk, 4.0};
  const Ledger l = st.deposit(castRays(b, poseAt({7.5, 7.5, -1.0}, {0, 0, 1}), 5.0), {});
  EXPECT_EQ(l.absorbedJ, 0.0);
  EXPECT_EQ(l.escapedJ, l.emittedJ);
  EXPECT_EQ(st.totalEnergyJ(), 0.0);
  EXPECT_EQ(st.ablatedCount(), 0u);  // zero-threshold tissue (air) never counts as ablated
}

TEST(HardCases, GrazingAndMissingRaysKeepTheLedgerClosed) {
  AblationState st = homogeneousState({8, 8, 8}, 1.0, 0.2, 50.0);
  std::vector<Ray> rays;
  auto add = [&](glm::dvec3 o, glm::dvec3 d) { rays.push_back({o, glm::normalize(d), 1.0}); };
  add({3.5, 3.0, -5.0}, {0, 0, 1});    // along a voxel face plane (between two voxel rows)
  add({-0.5, 3.0, -5.0}, {0, 0, 1});   // along the grid's boundary face
  add({-0.5, -0.5, -5.0}, {0, 0, 1});  // along a boundary edge
  add({20.0, 3.0, 3.0}, {0, 0, 1});    // misses the grid entirely
  add({-5.0, -5.0, -5.0}, {1, 1, 1});  // through opposite corners
  add({3.0, 3.0, 3.0}, {1, 0, 0});     // starts inside
  add({-1.0, 3.0, 3.0}, {0, 1, 0});    // parallel to the grid, outside it
  const Ledger l = st.deposit(rays, {});
  EXPECT_NEAR(l.imbalanceJ(), 0.0, 1e-14);
  EXPECT_TRUE(st.allFinite());
  EXPECT_GT(l.absorbedJ, 0.0);
  EXPECT_GE(l.escapedJ, 2.0);  // the two rays that miss escape whole
}

TEST(HardCases, HugeAndTinyEnergiesStayFiniteAndClosed) {
  for (double e : {1e30, 1e-30}) {
    AblationState st = homogeneousState({12, 12, 12}, 1.0, 0.3, 1e3);
    BeamSpec b;
    b.shape = ParallelBeam{ApertureShape::Disk, 3.0};
    const Ledger l = st.deposit(castRays(b, poseAt({5.5, 5.5, -1.0}, {0, 0.2, 1}), e), {});
    EXPECT_TRUE(std::isfinite(l.absorbedJ) && std::isfinite(l.escapedJ) &&
                std::isfinite(l.cutoffJ));
    EXPECT_NEAR(l.imbalanceJ(), 0.0, 1e-12 * e) << e;
    EXPECT_TRUE(st.allFinite());
  }
}

TEST(Determinism, StateIsBitIdenticalForOneTwoAndFourThreads) {
  // Enough rays that the threaded scheduler really runs (small beams go sequential).
  auto beams = beamsForLedger();
  std::get<ParallelBeam>(beams[0].second.shape).radiusMm = 9.0;
  beams[0].second.raySpacingMm = 0.45;
  std::get<ConeBeam>(beams[1].second.shape).radiusMm = 5.0;
  beams[1].second.raySpacingMm = 0.3;
  beams[2].second.raySpacingMm = 0.3;
  beams[3].second.rays = 1200;
  for (const auto& [name, beam] : beams) {
    for (SplatKernelType k : {SplatKernelType::Trilinear, SplatKernelType::Gaussian}) {
      std::uint64_t ref = 0;
      Ledger refLedger;
      for (int threads : {1, 2, 4}) {
        AblationState st = homogeneousState({24, 24, 24}, 1.0, 0.15, 5.0);
        DepositionSettings ds;
        ds.threads = threads;
        ds.scheduling.minTasksPerWave = 0.0;  // the threaded schedule even where one thread would be faster
        ds.kernel.type = k;
        const bool needle = std::holds_alternative<NeedleBeam>(beam.shape);
        const ToolState pose = needle ? poseAt({11.5, 11.5, 14.0}, {0, 0, 1})
                                      : poseAt({11.5, 11.5, -3.0}, {0.1, 0.05, 1});
        const auto rays = castRays(beam, pose, 3.0);
        ASSERT_GE(rays.size(), 512u) << name;
        for (int s = 0; s < 20; ++s) st.deposit(rays, ds);
        if (threads == 1) {
          ref = st.stateHash();
          refLedger = st.total();
        } else {
          // In this small grid the converging beams' graphs are pure chains and run on one
          // thread (SegmentScheduleGivesTheSequentialBitsForConvergingBeams runs them
          // threaded); the parallel beam's does not.
          if (std::holds_alternative<ParallelBeam>(beam.shape)) {
            EXPECT_GT(st.scheduler().threadedSteps(), 0U) << name << " threads " << threads;
          }
          EXPECT_EQ(st.stateHash(), ref) << name << " threads " << threads;
          EXPECT_EQ(st.total().absorbedJ, refLedger.absorbedJ) << name;
          EXPECT_EQ(st.total().escapedJ, refLedger.escapedJ) << name;
        }
      }
    }
  }
}

TEST(Determinism, SegmentScheduleGivesTheSequentialBitsForConvergingBeams) {
  // Rays longer than many segments, starting together (needle tip, cone apex, focus), on a
  // tissue that saturates: the segment tasks must reproduce the ray-by-ray order exactly for
  // any segment length, thread count and owners (ray blocks, or parts along every ray split
  // by the last step's live steps, or, for a first graph, by all steps in the grid).
  auto beams = beamsForLedger();
  std::get<ConeBeam>(beams[1].second.shape).radiusMm = 6.0;
  beams[1].second.raySpacingMm = 0.35;
  std::get<FocusedBeam>(beams[2].second.shape).radiusMm = 8.0;
  beams[2].second.raySpacingMm = 0.4;
  beams[3].second.rays = 1500;
  std::get<ParallelBeam>(beams[0].second.shape).radiusMm = 5.0;
  beams[0].second.raySpacingMm = 0.3;
  for (const auto& [name, beam] : beams) {
    for (SplatKernelType k : {SplatKernelType::Trilinear, SplatKernelType::Gaussian}) {
      std::uint64_t ref = 0;
      Ledger refLedger;
      bool first = true;
      struct Run {
        int threads, segSteps;
        double alongRaysBelow, rebuildMin;
      };
      constexpr double kInf = std::numeric_limits<double>::infinity();
      for (const auto& [threads, segSteps, alongRaysBelow, rebuildMin] :
           std::vector<Run>{{1, 32, 16.0, 64.0},
                            {2, 3, 0.0, 64.0},
                            {2, 8, 0.0, 64.0},
                            {2, 32, 0.0, 64.0},
                            {3, 7, 0.0, 64.0},
                            {2, 8, kInf, 64.0},
                            {3, 7, kInf, 64.0},
                            {4, 5, kInf, 0.0}}) {
        AblationState st = homogeneousState({40, 40, 96}, 1.0, 0.06, 3.0);
        DepositionSettings ds;
        ds.threads = threads;
        ds.scheduling.segmentSteps = segSteps;
        ds.scheduling.minTasksPerWave = 0.0;
        ds.scheduling.alongRaysBelowTasksPerWave = alongRaysBelow;
        ds.scheduling.rebuildMinTasksPerWave = rebuildMin;
        ds.kernel.type = k;
        const bool needle = std::holds_alternative<NeedleBeam>(beam.shape);
        const ToolState pose = needle ? poseAt({19.5, 19.5, 30.0}, {0, 0, 1})
                                      : poseAt({19.5, 19.5, -2.0}, {0.05, 0.1, 1});
        const auto rays = castRays(beam, pose, 2.0);
        ASSERT_GE(rays.size(), 512u) << name;
        for (int s = 0; s < 3; ++s) st.deposit(rays, ds);
        EXPECT_GT(st.ablatedCount(), 0U) << name;
        if (threads > 1) {
          EXPECT_GT(st.scheduler().threadedSteps(), 0U) << name << " threads " << threads << " segments " << segSteps;
          // rebuildMin 0: a graph at the first step too, before any live steps are known.
          EXPECT_EQ(st.scheduler().threadedSteps(), rebuildMin == 0.0 ? 3U : 2U) << name;
        }
        if (first) {
          ref = st.stateHash();
          refLedger = st.total();
          first = false;
        } else {
          EXPECT_EQ(st.stateHash(), ref) << name << " threads " << threads << " segment " << segSteps
                                         << " along rays below " << alongRaysBelow;
          EXPECT_EQ(st.total().absorbedJ, refLedger.absorbedJ) << name;
          EXPECT_EQ(st.total().escapedJ, refLedger.escapedJ) << name;
          EXPECT_EQ(st.total().cutoffJ, refLedger.cutoffJ) << name;
          EXPECT_EQ(st.total().raySteps, refLedger.raySteps) << name;
        }
      }
    }
  }
}

TEST(Determinism, ThreadedScheduleFollowsTheRays) {
  // The threaded deposition keeps its task graph while the rays' geometry stays the same and
  // builds a new one when it changes. A sequence that holds the tool still (twice), changes
  // only the power (graph kept), moves it, turns one ray's energy off (its footprint goes)
  // and comes back must give, after every step, the bits of the same sequence on one thread.
  BeamSpec b;
  b.shape = ConeBeam{4.0, 15.0};
  b.raySpacingMm = 0.3;
  const auto at = poseAt({11.5, 11.5, -2.0}, {0.1, 0.05, 1});
  const auto moved = poseAt({13.0, 10.5, -2.0}, {-0.05, 0.1, 1});
  std::vector<std::vector<Ray>> steps;
  steps.push_back(castRays(b, at, 2.0));
  steps.push_back(castRays(b, at, 2.0));
  steps.push_back(castRays(b, at, 5.0));
  steps.push_back(castRays(b, moved, 2.0));
  std::vector<Ray> dark = castRays(b, moved, 2.0);
  dark[dark.size() / 2].energyJ = 0.0;
  steps.push_back(dark);
  steps.push_back(castRays(b, at, 2.0));
  ASSERT_GE(steps[0].size(), 512U);
  AblationState one = homogeneousState({24, 24, 40}, 1.0, 0.08, 0.5);
  AblationState two = one;
  AblationState four = one;
  DepositionSettings s1, s2, s4;
  s2.threads = 2;
  s2.scheduling.minTasksPerWave = 0.0;
  s2.scheduling.rebuildMinTasksPerWave = 0.0;  // a new graph after every change, however narrow
  s4.threads = 4;
  s4.scheduling.segmentSteps = 5;
  s4.scheduling.minTasksPerWave = 0.0;
  s4.scheduling.rebuildMinTasksPerWave = 0.0;
  const std::uint64_t builds[] = {1, 1, 1, 2, 3, 4};  // kept while still, new after each change
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const Ledger l1 = one.deposit(steps[i], s1);
    const Ledger l2 = two.deposit(steps[i], s2);
    const Ledger l4 = four.deposit(steps[i], s4);
    EXPECT_EQ(two.stateHash(), one.stateHash()) << "step " << i;
    EXPECT_EQ(four.stateHash(), one.stateHash()) << "step " << i;
    EXPECT_EQ(l2.absorbedJ, l1.absorbedJ) << "step " << i;
    EXPECT_EQ(l4.escapedJ, l1.escapedJ) << "step " << i;
    EXPECT_EQ(two.scheduler().graphBuilds(), builds[i]) << "step " << i;
    EXPECT_EQ(two.scheduler().threadedSteps(), i + 1) << "step " << i;
  }
  EXPECT_EQ(one.scheduler().graphBuilds(), 0U);  // one thread needs no graph
  EXPECT_EQ(one.scheduler().tasksPerWave(), 0.0);
  // The last graph, a cone's: more than one task per wave (the rays fan out), fewer than it
  // has rays (they share the bricks near the apex).
  EXPECT_GT(two.scheduler().tasksPerWave(), 1.0);
  EXPECT_LT(two.scheduler().tasksPerWave(), double(steps.back().size()));
  EXPECT_GT(one.ablatedCount(), 0U);    // the caps were reached: the order mattered
}

TEST(Determinism, MovingToolWithANarrowGraphRunsOnOneThreadUntilItStops) {
  // rebuildMinTasksPerWave: while the rays keep changing and the last graph was narrower
  // than it (or there is none yet), steps run on one thread without a new graph; two steps
  // with the same rays (the tool held still) build one, which later steps at that pose
  // reuse. The bits follow one thread throughout either way.
  BeamSpec b;
  b.shape = ConeBeam{4.0, 15.0};
  b.raySpacingMm = 0.3;
  const std::vector<ToolState> poses = {
      poseAt({11.5, 11.5, -2.0}, {0.1, 0.05, 1}),  poseAt({12.0, 11.0, -2.0}, {0.05, 0.05, 1}),
      poseAt({12.5, 10.5, -2.0}, {0.0, 0.1, 1}),   poseAt({12.5, 10.5, -2.0}, {0.0, 0.1, 1}),
      poseAt({12.5, 10.5, -2.0}, {0.0, 0.1, 1}),   poseAt({13.0, 10.0, -2.0}, {-0.05, 0.1, 1}),
      poseAt({12.5, 10.5, -2.0}, {0.0, 0.1, 1})};
  struct Case {
    double rebuildMin;
    std::vector<std::uint64_t> builds;  // after each step
  };
  const std::vector<Case> cases = {
      {1e9, {0, 0, 0, 1, 1, 1, 1}},  // every graph narrow: built once the tool is held still
      {0.0, {1, 2, 3, 3, 3, 4, 5}},  // every graph wide enough: built at every change
  };
  for (const Case& c : cases) {
    AblationState one = homogeneousState({24, 24, 40}, 1.0, 0.08, 0.5);
    AblationState two = one;
    DepositionSettings s1, s2;
    s2.threads = 2;
    s2.scheduling.minTasksPerWave = 0.0;
    s2.scheduling.rebuildMinTasksPerWave = c.rebuildMin;
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const auto rays = castRays(b, poses[i], 2.0);
      ASSERT_GE(rays.size(), 512U);
      one.deposit(rays, s1);
      two.deposit(rays, s2);
      EXPECT_EQ(two.stateHash(), one.stateHash()) << "rebuild " << c.rebuildMin << " step " << i;
      EXPECT_EQ(two.scheduler().graphBuilds(), c.builds[i]) << "rebuild " << c.rebuildMin << " step " << i;
    }
    EXPECT_GT(one.ablatedCount(), 0U);
  }
}

TEST(Determinism, RaysThatDieEarlyRunOnOneThread) {
  // minLiveStepFraction: where the last step with the same rays marched less than that
  // fraction of the steps their graph covers, the step runs on one thread. A cone into
  // tissue that absorbs 1/mm is cut off (1e-6 of its energy left) after ≈ 14 of the grid's
  // 64 mm; the same cone into tissue that absorbs 0.01/mm crosses it.
  BeamSpec b;
  b.shape = ConeBeam{4.0, 15.0};
  b.raySpacingMm = 0.3;
  const auto rays = castRays(b, poseAt({11.5, 11.5, -2.0}, {0.1, 0.05, 1}), 2.0);
  ASSERT_GE(rays.size(), 512U);
  struct Case {
    double muPerMm;
    double minLive;
    std::uint64_t threaded;  // of 4 steps
  };
  for (const Case& c : std::vector<Case>{{1.0, 0.5, 1}, {1.0, 0.0, 4}, {0.01, 0.5, 4}}) {
    AblationState one = homogeneousState({24, 24, 64}, 1.0, c.muPerMm, 1e6);
    AblationState two = one;
    DepositionSettings s1, s2;
    s2.threads = 2;
    s2.scheduling.minTasksPerWave = 0.0;
    s2.scheduling.rebuildMinTasksPerWave = 0.0;  // a graph at the first step
    s2.scheduling.minLiveStepFraction = c.minLive;
    for (int i = 0; i < 4; ++i) {
      const Ledger l1 = one.deposit(rays, s1);
      two.deposit(rays, s2);
      EXPECT_EQ(two.stateHash(), one.stateHash()) << "mu " << c.muPerMm << " step " << i;
      if (c.muPerMm > 0.5) {  // the rays did die inside: cut off, next to nothing escaped
        EXPECT_GT(l1.cutoffJ, 0.0);
        EXPECT_LT(l1.escapedJ, 1e-3 * l1.emittedJ);
      }
    }
    // The first step has no last step to go by; after it the rule decides.
    EXPECT_EQ(two.scheduler().threadedSteps(), c.threaded) << "mu " << c.muPerMm << " minLive " << c.minLive;
    EXPECT_EQ(one.scheduler().threadedSteps(), 0U);
  }
}

TEST(Determinism, VectorAndScalarKernelsGiveTheSameBits) {
  // Several tissues in a random pattern (cells of one tissue and mixed cells, bricks of one
  // tissue and mixed bricks), thresholds low enough that voxels saturate, one tissue that
  // never absorbs: every branch of the eight-voxel update is taken.
  Grid g;
  g.size = {40, 36, 32};
  g.spacingMm = {1.0, 0.8, 1.2};
  TissueTable t;
  t.tissues.push_back(Tissue{"air", 0.0, 0.0, false});
  t.tissues.push_back(Tissue{"soft", 0.08, 2.0, false});
  t.tissues.push_back(Tissue{"tumour", 0.2, 0.5, false});
  t.tissues.push_back(Tissue{"bone", 0.6, 40.0, false});
  ClassVolume cls(g, std::uint8_t{1});
  std::uint32_t rng = 12345;
  for (int z = 0; z < g.size.z; ++z) {
    for (int y = 0; y < g.size.y; ++y) {
      for (int x = 0; x < g.size.x; ++x) {
        rng = rng * 1664525U + 1013904223U;
        if (z >= 16) {  // the far half: random tissue per voxel; the near half stays soft
          cls.at(x, y, z) = std::uint8_t((rng >> 24) % 4);
        }
      }
    }
  }
  for (const auto& [name, beam] : beamsForLedger()) {
    const bool needle = std::holds_alternative<NeedleBeam>(beam.shape);
    const ToolState pose =
        needle ? poseAt({19.3, 14.1, 19.0}, {0, 0, 1}) : poseAt({19.3, 14.1, -3.0}, {0.1, 0.05, 1});
    const auto rays = castRays(beam, pose, 2.0);
    std::uint64_t hash[2] = {0, 0};
    Ledger total[2];
    for (int simd = 0; simd < 2; ++simd) {
      AblationState st(cls, t);
      DepositionSettings ds;
      ds.simd = simd == 1;
      for (int s = 0; s < 30; ++s) {
        st.deposit(rays, ds);
      }
      EXPECT_GT(st.ablatedCount(), 0U) << name;
      hash[simd] = st.stateHash();
      total[simd] = st.total();
    }
    EXPECT_EQ(hash[0], hash[1]) << name;
    EXPECT_EQ(total[0].absorbedJ, total[1].absorbedJ) << name;
    EXPECT_EQ(total[0].escapedJ, total[1].escapedJ) << name;
    EXPECT_EQ(total[0].cutoffJ, total[1].cutoffJ) << name;
  }
}

TEST(Determinism, RepeatedRunsGiveTheSameHash) {
  auto run = [] {
    AblationState st = homogeneousState({16, 16, 16}, 1.0, 0.2, 8.0);
    BeamSpec b;
    b.shape = ConeBeam{0.0, 30.0};
    b.rays = 64;
    for (int s = 0; s < 10; ++s)
      st.deposit(castRays(b, poseAt({7.5, 7.5, -1}, {0, 0, 1}), 2.0), {});
    return st.stateHash();
  };
  EXPECT_EQ(run(), run());
}

TEST(Validation, BadParametersAreRejectedNotClamped) {
  EXPECT_THROW(homogeneousState({4, 4, 4}, 0.0, 0.1, 1.0), InputError);
  EXPECT_THROW(homogeneousState({4, 4, 4}, -1.0, 0.1, 1.0), InputError);
  try {
    (void)homogeneousState({4, 4, 4}, 1.0, -0.1, 1.0);
    ADD_FAILURE() << "negative μ accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.where().find("attenuationPerMm"), std::string::npos);
  }
  try {
    (void)homogeneousState({4, 4, 4}, 1.0, 0.1, -1.0);
    ADD_FAILURE() << "negative threshold accepted";
  } catch (const InputError& e) {
    EXPECT_NE(e.where().find("thresholdJPerMl"), std::string::npos);
  }
  AblationState st = homogeneousState({4, 4, 4}, 1.0, 0.1, 1.0);
  Ray r{{0, 0, -1}, {0, 0, 1}, NAN};
  EXPECT_THROW(st.deposit(std::span(&r, 1), {}), InputError);
  r.energyJ = -1.0;
  EXPECT_THROW(st.deposit(std::span(&r, 1), {}), InputError);
  r.energyJ = 1.0;
  r.direction = {0, 0, 2};
  EXPECT_THROW(st.deposit(std::span(&r, 1), {}), InputError);
  r.direction = {0, 0, 1};
  DepositionSettings ds;
  ds.threads = 0;
  EXPECT_THROW(st.deposit(std::span(&r, 1), ds), InputError);
  ds = {};
  ds.stepMm = -1.0;
  EXPECT_THROW(st.deposit(std::span(&r, 1), ds), InputError);
  ds = {};
  // Each bad value alone, rejected naming its field. Infinity is allowed for
  // rebuildMinTasksPerWave (never rebuild for a moving tool) and alongRaysBelowTasksPerWave.
  struct Bad {
    const char* field;
    double SchedulerPolicy::*member;
    std::vector<double> values;
  };
  const std::vector<Bad> bads = {
      {"minTasksPerWave", &SchedulerPolicy::minTasksPerWave, {-1.0, std::nan("")}},
      {"minLiveStepFraction", &SchedulerPolicy::minLiveStepFraction, {-0.1, 1.5, std::nan("")}},
      {"rebuildMinTasksPerWave", &SchedulerPolicy::rebuildMinTasksPerWave, {-1.0, std::nan("")}},
      {"alongRaysBelowTasksPerWave", &SchedulerPolicy::alongRaysBelowTasksPerWave,
       {-1.0, std::nan("")}},
  };
  for (const Bad& b : bads) {
    for (double v : b.values) {
      ds = {};
      ds.scheduling.*b.member = v;
      try {
        st.deposit(std::span(&r, 1), ds);
        ADD_FAILURE() << b.field << " " << v << " accepted";
      } catch (const InputError& e) {
        EXPECT_NE(e.where().find(b.field), std::string::npos) << e.what();
      }
    }
  }
  ds = {};
  ds.scheduling.segmentSteps = 0;
  try {
    st.deposit(std::span(&r, 1), ds);
    ADD_FAILURE() << "segmentSteps 0 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("segmentSteps"), std::string::npos) << e.what();
  }
  EXPECT_EQ(st.total().emittedJ, 0.0);  // rejected steps leave no trace
}

TEST(ChangeTracking, OnlyBricksTheBeamTouchedAreMarked) {
  AblationState st = homogeneousState({64, 64, 64}, 1.0, 0.3, 100.0);
  BeamSpec b;
  b.shape = ParallelBeam{ApertureShape::Disk, 2.0};
  st.deposit(castRays(b, poseAt({4.0, 4.0, -1.0}, {0, 0, 1}), 5.0), {});
  EXPECT_EQ(st.version(), 1u);
  std::size_t changed = 0;
  for (std::uint32_t v : st.brickVersion()) changed += v == 1 ? 1 : 0;
  EXPECT_GT(changed, 0u);
  EXPECT_LT(changed, 40u);  // a 4 mm wide beam in one corner column of 8×8×8 bricks
  EXPECT_LE(st.stateBytes(), 8 * st.grid().voxelCount());
}
