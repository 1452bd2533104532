// Numerical stability on hard cases (issue 7, part 3): long sessions do not drift, many tiny
// pulses equal one, voxels at their threshold never flicker, extreme attenuations and thresholds
// stay exact, and no NaN or Inf ever appears in a state.
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/glm.hpp>

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"
#include "engine_test_util.hpp"

using namespace ablate;
using ablate::testing::homogeneousState;
using ablate::testing::poseAt;

namespace {

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

// A small beam (9 rays, 1.5 mm radius) entering a 12³ block of 1 mm voxels at a slant.
struct SmallBeam {
  AblationState state;
  std::vector<Ray> rays;
  explicit SmallBeam(EnergyPrecision p, double energyPerStepJ)
      : state(homogeneousState({12, 12, 12}, 1.0, 0.05, 1000.0, p)) {  // 1 J per voxel
    BeamSpec b;
    b.shape = ParallelBeam{ApertureShape::Disk, 1.5};
    b.raySpacingMm = 1.0;
    rays = castRays(b, poseAt({5.3, 5.6, -1.0}, {0.1, 0.05, 1.0}), energyPerStepJ);
  }
};

// 10⁵ steps; the ledger closes step by step and in total, and the state holds what it says.
Ledger runLongSession(EnergyPrecision p, double* stateEnergyJ, std::size_t* ablated) {
  SmallBeam s(p, 1e-3);
  for (int i = 0; i < 100000; ++i) {
    const Ledger l = s.state.deposit(s.rays, {});
    if (std::abs(l.imbalanceJ()) > 1e-12 * l.emittedJ) {
      ADD_FAILURE() << "step " << i << " imbalance " << l.imbalanceJ();
      break;
    }
  }
  *stateEnergyJ = s.state.totalEnergyJ();
  *ablated = s.state.ablatedCount();
  return s.state.total();
}

// One ray along +x through the centres of a chain of 10 mm voxels (1 mL each): the
// deposition_test.cpp chain, here driven by many pulses.
AblationState chain(int voxels, double alpha, double thresholdJ, EnergyPrecision p) {
  return homogeneousState({voxels, 1, 1}, 10.0, -std::log1p(-alpha) / 10.0, thresholdJ, p);
}
Ledger shootChain(AblationState& st, double energyJ, int pulses) {
  const Ray r{{-30.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, energyJ / pulses};
  DepositionSettings s;
  s.cutoffFraction = 0.0;
  Ledger total;
  for (int i = 0; i < pulses; ++i) {
    total += st.deposit(std::span(&r, 1), s);
  }
  return total;
}

}  // namespace

TEST(LongSession, LedgerDriftOver1e5StepsIsBelow1e9InDouble) {
  double stateJ = 0.0;
  std::size_t ablated = 0;
  const Ledger t = runLongSession(EnergyPrecision::Double, &stateJ, &ablated);
  EXPECT_NEAR(t.emittedJ, 100.0, 1e-9 * 100.0);
  EXPECT_LE(std::abs(t.imbalanceJ()) / t.emittedJ, 1e-9);
  EXPECT_LE(std::abs(stateJ - t.absorbedJ) / t.emittedJ, 1e-9);
  EXPECT_GT(ablated, 0u);  // the session saturates voxels, so the cap logic is exercised too
  RecordProperty("double_relative_imbalance", sci(std::abs(t.imbalanceJ()) / t.emittedJ));
}

TEST(LongSession, FloatLedgerClosesAndStaysWithinItsStatedBoundOfDouble) {
  // Stated bound for float: the ledger closes as in double (each absorbed amount is the exact
  // change of a float voxel), and the absorbed total stays within 1e-4 of the emitted energy of
  // the double run's, after 10⁵ increments of about 1e-4 J onto voxels of up to 1 J.
  double stateF = 0.0, stateD = 0.0;
  std::size_t ablatedF = 0, ablatedD = 0;
  const Ledger f = runLongSession(EnergyPrecision::Float, &stateF, &ablatedF);
  const Ledger d = runLongSession(EnergyPrecision::Double, &stateD, &ablatedD);
  EXPECT_LE(std::abs(f.imbalanceJ()) / f.emittedJ, 1e-9);
  EXPECT_LE(std::abs(stateF - f.absorbedJ) / f.emittedJ, 1e-9);
  const double drift = std::abs(f.absorbedJ - d.absorbedJ) / d.emittedJ;
  RecordProperty("float_vs_double_absorbed", sci(drift));
  EXPECT_LE(drift, 1e-4);
  EXPECT_NEAR(double(ablatedF), double(ablatedD), 0.02 * double(ablatedD) + 1.0);
}

TEST(TinyPulses, AMillionPulsesEqualOnePulseInDouble) {
  const double q = 5.3;
  AblationState one = chain(16, 0.5, 1.0, EnergyPrecision::Double);
  AblationState many = chain(16, 0.5, 1.0, EnergyPrecision::Double);
  shootChain(one, q, 1);
  const Ledger l = shootChain(many, q, 1000000);
  EXPECT_EQ(one.ablatedCount(), 4u);  // ⌊Q/T − 1/α⌋ + 1
  EXPECT_EQ(many.ablatedCount(), one.ablatedCount());
  for (std::size_t i = 0; i < 16; ++i) {
    EXPECT_NEAR(many.energyJ(i), one.energyJ(i), 1e-9) << "voxel " << i;
  }
  EXPECT_LE(std::abs(l.imbalanceJ()) / l.emittedJ, 1e-9);
  EXPECT_NEAR(l.escapedJ, one.total().escapedJ, 1e-9 * q);
}

TEST(TinyPulses, FloatKeepsTheLedgerClosedWhenIncrementsFallBelowFloatResolution) {
  // Known limitation of float accumulation: an increment below half an ulp of a voxel's energy
  // does not change the voxel; the energy stays with the ray (and escapes or moves on), so
  // nothing is created or lost, but the absorption is redistributed. Quantified here: a voxel
  // at 0.5 J receives increments of 1e-8 J (ulp(0.5) = 6e-8 J).
  AblationState st = chain(4, 0.5, 1.0, EnergyPrecision::Float);
  shootChain(st, 1.0, 1);  // voxel 0 at 0.5 J, voxel 1 at 0.25 J, ...
  const double before0 = st.energyJ(0);
  const Ledger l = shootChain(st, 2e-8 * 100000, 100000);  // each pulse gives voxel 0 1e-8 J
  EXPECT_EQ(st.energyJ(0), before0);  // every increment lost to rounding in voxel 0 ...
  EXPECT_LE(std::abs(l.imbalanceJ()), 1e-9 * l.emittedJ);  // ... and kept by the ray
  EXPECT_LE(std::abs(st.totalEnergyJ() - st.total().absorbedJ), 1e-9 * st.total().emittedJ);

  // A million pulses of the whole dose, as in double: the ledger closes, and float's
  // redistribution is measured against the double result.
  const double q = 5.3;
  AblationState f = chain(16, 0.5, 1.0, EnergyPrecision::Float);
  AblationState d = chain(16, 0.5, 1.0, EnergyPrecision::Double);
  const Ledger lf = shootChain(f, q, 1000000);
  shootChain(d, q, 1);
  EXPECT_LE(std::abs(lf.imbalanceJ()) / lf.emittedJ, 1e-9);
  EXPECT_LE(std::abs(f.totalEnergyJ() - lf.absorbedJ) / lf.emittedJ, 1e-9);
  double worst = 0.0;
  for (std::size_t i = 0; i < 16; ++i) {
    worst = std::max(worst, std::abs(f.energyJ(i) - d.energyJ(i)));
  }
  RecordProperty("float_million_pulses_worst_voxel_error_J", sci(worst));
  RecordProperty("float_million_pulses_escaped_minus_double_J",
                 sci(lf.escapedJ - d.total().escapedJ));
  EXPECT_EQ(f.ablatedCount(), d.ablatedCount());
  EXPECT_LE(worst, 0.01);  // measured 1.1e-3 J on thresholds of 1 J: bounded, not exact
}

TEST(Threshold, AVoxelHalvingItsGapToTheThresholdNeverFlickers) {
  // Chain, α = 1/2, T = 1 J: each pulse carries the front voxel's gap 1 − E (saturated voxels
  // pass everything on), so the front voxel takes half its remaining gap, hovering ever closer
  // below its threshold until rounding (or the 1e-12 reach tolerance) puts it on it; the pulses
  // then move on to voxel 1, and so on.
  for (EnergyPrecision p : {EnergyPrecision::Float, EnergyPrecision::Double}) {
    AblationState st = chain(4, 0.5, 1.0, p);
    std::vector<double> prev(4, 0.0);
    std::vector<bool> was(4, false);
    int flips = 0, hoveringSteps = 0;
    for (int step = 0; step < 400; ++step) {
      std::size_t front = 0;
      while (front < 3 && st.ablated(front)) {
        ++front;
      }
      shootChain(st, 1.0 - st.energyJ(front), 1);
      for (std::size_t v = 0; v < 4; ++v) {
        const double now = st.energyJ(v);
        if (now < prev[v] || now > st.thresholdJ(v) || (was[v] && !st.ablated(v))) {
          ++flips;
        }
        if (!st.ablated(v) && now > (1.0 - 1e-6) * st.thresholdJ(v)) {
          ++hoveringSteps;
        }
        prev[v] = now;
        was[v] = st.ablated(v);
      }
    }
    EXPECT_EQ(flips, 0);
    EXPECT_GE(hoveringSteps, 4 * 4);  // each voxel hovered within 1e-6 of its threshold
    EXPECT_EQ(st.ablatedCount(), 4u);
  }
}

TEST(Threshold, OverlappingSplatsAtTheThresholdNeverFlicker) {
  for (EnergyPrecision p : {EnergyPrecision::Float, EnergyPrecision::Double}) {
    for (SplatKernelType k : {SplatKernelType::Trilinear, SplatKernelType::Gaussian}) {
      AblationState st = homogeneousState({10, 10, 10}, 1.0, 0.3, 1000.0, p);  // 1 J per voxel
      BeamSpec b;
      b.shape = ParallelBeam{ApertureShape::Disk, 2.0};
      b.raySpacingMm = 0.7;
      const auto pose = poseAt({4.5, 4.5, -1.0}, {0.05, 0.0, 1.0});
      DepositionSettings ds;
      ds.kernel.type = k;
      // Pulses shrinking geometrically: front voxels creep up to their threshold and hover
      // around it for thousands of steps.
      std::vector<double> prev(st.grid().voxelCount(), 0.0);
      std::vector<bool> was(st.grid().voxelCount(), false);
      double e = 1.0;
      int flips = 0, newlyAblated = 0;
      for (int step = 0; step < 3000; ++step, e *= 0.998) {
        st.deposit(castRays(b, pose, e), ds);
        for (std::size_t v = 0; v < prev.size(); ++v) {
          const double now = st.energyJ(v);
          if (now < prev[v] || now > st.thresholdJ(v) || (was[v] && !st.ablated(v))) {
            ++flips;
          }
          if (!was[v] && st.ablated(v)) {
            ++newlyAblated;
          }
          prev[v] = now;
          was[v] = st.ablated(v);
        }
      }
      EXPECT_EQ(flips, 0);
      EXPECT_GT(newlyAblated, 0);
    }
  }
}

TEST(Attenuation, FromNanoToTenPerMmMatchesTheClosedForm) {
  // One ray through the centres of a chain of 1 mm voxels, thresholds out of reach: voxel i
  // holds Q α (1 − α)^i, α = 1 − exp(−μ), and Q exp(−32 μ) escapes.
  // Each step leaves E − ΔE with the ray; for α near 1 that difference loses 1/(1 − α) of its
  // relative precision (and, in float, ΔE is the float-rounded voxel increment), so the bound
  // is ε·(i + 1)·(1 + 1/(1 − α)): 1e-12-relative for small μ, 1e-10 (double) at μ = 10.
  for (EnergyPrecision p : {EnergyPrecision::Float, EnergyPrecision::Double}) {
    const double eps = p == EnergyPrecision::Double ? 4.5e-16 : 1.2e-7;
    for (double mu : {1e-9, 1e-6, 1e-3, 0.1, 1.0, 10.0}) {
      AblationState st = homogeneousState({32, 1, 1}, 1.0, mu, 1e12, p);
      const Ray r{{-2.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, 1.0};
      DepositionSettings ds;
      ds.cutoffFraction = 0.0;
      const Ledger l = st.deposit(std::span(&r, 1), ds);
      const double alpha = -std::expm1(-mu);
      const double amplify = 1.0 + 1.0 / (1.0 - alpha);
      for (std::size_t i = 0; i < 32; ++i) {
        const double expected = alpha * std::pow(1.0 - alpha, double(i));
        if (p == EnergyPrecision::Float && expected < 1e-30) {
          continue;  // below float's normal range
        }
        const double tol = 2.0 * eps * double(i + 1) * amplify * expected;
        EXPECT_NEAR(st.energyJ(i), expected, tol + 1e-300) << "mu " << mu << " voxel " << i;
      }
      // Float cannot store increments below its range: what the ray keeps of them escapes.
      const double escapedTol = 2.0 * eps * 33.0 * amplify * std::exp(-32.0 * mu) +
                                (p == EnergyPrecision::Float ? 1e-30 : 1e-300);
      EXPECT_NEAR(l.escapedJ, std::exp(-32.0 * mu), escapedTol) << mu;
      EXPECT_LE(std::abs(l.imbalanceJ()), 1e-15) << mu;
      EXPECT_TRUE(st.allFinite());
    }
  }
}

TEST(Threshold, FromPicoToTeraJoulesPerMlFollowsTheClosedForm) {
  for (EnergyPrecision p : {EnergyPrecision::Float, EnergyPrecision::Double}) {
    for (int e = -12; e <= 12; e += 3) {
      const double t = std::pow(10.0, double(e));
      AblationState st = chain(16, 0.5, t, p);  // 1 mL voxels: t J per voxel
      const double tj = st.thresholdJ(0);       // as stored (float)
      const Ledger l = shootChain(st, 5.3 * tj, 1);
      EXPECT_EQ(st.ablatedCount(), 4u) << "threshold " << t;  // ⌊Q/T − 1/α⌋ + 1
      for (std::size_t i = 0; i < 4; ++i) {
        EXPECT_EQ(st.energyJ(i), tj) << t;
      }
      const double rel = p == EnergyPrecision::Double ? 1e-12 : 1e-6;
      EXPECT_NEAR(st.energyJ(4), 0.5 * (5.3 - 4.0) * tj, rel * tj) << t;
      EXPECT_LE(std::abs(l.imbalanceJ()), 1e-12 * l.emittedJ) << t;
      EXPECT_TRUE(st.allFinite());
    }
  }
}

TEST(Finite, NoNaNOrInfAfterAnyStepOfAHardScene) {
  // Runs in any build: allFinite() after each step (the Debug preset also checks inside
  // deposit, via ABLATE_CHECK_STATE_EVERY_STEP).
  Grid g;
  g.size = {20, 20, 20};
  g.spacingMm = glm::dvec3(0.8);
  TissueTable table;
  table.tissues.push_back({"air", 0.0, 0.0, false});
  table.tissues.push_back({"opaque", 10.0, 1e-12, false});
  table.tissues.push_back({"clear", 1e-9, 1e12, false});
  table.tissues.push_back({"vessel", 0.4, 50.0, true});
  table.tissues.push_back({"soft", 0.1, 1e3, false});
  std::mt19937 rng(7);  // seeded: the scene is the same every run
  std::uniform_int_distribution<int> pick(0, 4);
  ClassVolume cls(g, std::uint8_t{0});
  for (auto& c : cls.values()) {
    c = std::uint8_t(pick(rng));
  }
  std::vector<std::pair<BeamSpec, ToolState>> beams;
  BeamSpec par;
  par.shape = ParallelBeam{ApertureShape::Square, 3.0};
  par.raySpacingMm = 0.9;
  beams.emplace_back(par, poseAt({7.6, 7.6, -2.0}, {0.2, -0.1, 1.0}));
  BeamSpec needle;
  needle.shape = NeedleBeam{5.0};
  needle.rays = 64;
  beams.emplace_back(needle, poseAt({7.6, 7.6, 9.0}, {0, 1, 1}));
  BeamSpec focus;
  focus.shape = FocusedBeam{6.0, 9.0};
  focus.raySpacingMm = 1.1;
  beams.emplace_back(focus, poseAt({7.6, -3.0, 7.6}, {0, 1, 0}));
  const double energies[] = {1e-30, 1e-3, 1.0, 1e6, 1e30};
  for (EnergyPrecision p : {EnergyPrecision::Float, EnergyPrecision::Double}) {
    for (SplatKernelType k : {SplatKernelType::Trilinear, SplatKernelType::Gaussian}) {
      AblationState st(cls, table, p);
      DepositionSettings ds;
      ds.kernel.type = k;
      for (int step = 0; step < 150; ++step) {
        const auto& [b, pose] = beams[std::size_t(step) % beams.size()];
        const Ledger l = st.deposit(castRays(b, pose, energies[std::size_t(step) % 5]), ds);
        ASSERT_TRUE(st.allFinite()) << "step " << step;
        ASSERT_TRUE(std::isfinite(l.absorbedJ) && std::isfinite(l.escapedJ) &&
                    std::isfinite(l.cutoffJ));
        ASSERT_LE(std::abs(l.imbalanceJ()), 1e-12 * l.emittedJ) << "step " << step;
      }
      EXPECT_GT(st.ablatedCount(), 0u);
    }
  }
}
