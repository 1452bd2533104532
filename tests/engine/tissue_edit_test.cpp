// AblationState::setTissueResponse: absorption and threshold edited between deposition steps
// (the viewer's tissues panel). The energy already stored never changes; later steps follow
// the new values exactly as a state built with them would.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <glm/glm.hpp>

#include "ablate/deposition.hpp"
#include "ablate/error.hpp"
#include "engine_test_util.hpp"

using namespace ablate;
using ablate::testing::homogeneousState;
using ablate::testing::poseAt;

namespace {

// One ray along +x through the centres of a chain of 10 mm voxels (1 mL each): a threshold of
// T J/mL is T J per voxel and one step absorbs α = 1 − exp(−10 μ).
double muForAlpha(double a) {
  return -std::log1p(-a) / 10.0;
}

AblationState chain(int n, double alpha, double thresholdJ) {
  return homogeneousState({n, 1, 1}, 10.0, muForAlpha(alpha), thresholdJ, EnergyPrecision::Double);
}

Ledger shoot(AblationState& st, double q) {
  Ray r;
  r.originMm = {-30.0, 0.0, 0.0};
  r.direction = {1.0, 0.0, 0.0};
  r.energyJ = q;
  DepositionSettings s;
  s.cutoffFraction = 0.0;
  return st.deposit(std::span(&r, 1), s);
}

// The chain's closed form: floor(Q/T − 1/α) + 1 voxels reach T (none when α·Q < T).
int expectedAblated(double q, double t, double a) {
  if (a * q < t) {
    return 0;
  }
  return int(std::floor(q / t - 1.0 / a)) + 1;
}

// A 32³ box of tissue 1 (1 mm voxels) whose slab z >= 24 is tissue 2.
AblationState twoTissues() {
  Grid g;
  g.size = {32, 32, 32};
  g.spacingMm = glm::dvec3(1.0);
  ClassVolume cls(g, std::uint8_t{1});
  for (int z = 24; z < 32; ++z) {
    for (int y = 0; y < 32; ++y) {
      for (int x = 0; x < 32; ++x) {
        cls[g.linear(x, y, z)] = 2;
      }
    }
  }
  TissueTable t;
  t.tissues.push_back(Tissue{"vacuum", 0.0, 0.0, false});
  t.tissues.push_back(Tissue{"liver", 0.1, 20.0, false});
  t.tissues.push_back(Tissue{"tumour", 0.1, 20.0, false});
  return AblationState(std::move(cls), std::move(t));
}

std::vector<Ray> cone() {
  BeamSpec b;
  b.shape = ConeBeam{0.0, 20.0};
  b.rays = 600;
  return castRays(b, poseAt({15.5, 15.5, -1.0}, {0, 0, 1}), 4.0);
}

}  // namespace

TEST(TissueEdit, NewAbsorptionFollowsTheClosedFormFromTheNextStep) {
  // The depth law Q/T − 1/α + 1: a larger μ (α) wastes less energy in the tail below the
  // threshold, so the ablated front reaches further for the same energy.
  for (double a : {0.1, 0.25, 0.5, 0.9}) {
    for (double q : {3.0, 12.7, 40.0}) {
      AblationState st = chain(64, 0.25, 1.0);
      st.setTissueResponse(1, muForAlpha(a), 1.0);
      EXPECT_EQ(st.tissues().tissues[1].attenuationPerMm, muForAlpha(a));
      shoot(st, q);
      EXPECT_EQ(int(st.ablatedCount()), std::min(64, expectedAblated(q, 1.0, a)))
          << "alpha " << a << " Q " << q;
      // Bit for bit what a state built with the new μ does.
      AblationState ref = chain(64, a, 1.0);
      shoot(ref, q);
      EXPECT_EQ(st.stateHash(), ref.stateHash()) << "alpha " << a << " Q " << q;
    }
  }
}

TEST(TissueEdit, LoweredThresholdAblatesStoredEnergyWithoutChangingIt) {
  AblationState st = chain(64, 0.5, 1.0);
  shoot(st, 5.0);
  ASSERT_EQ(int(st.ablatedCount()), expectedAblated(5.0, 1.0, 0.5));
  const std::uint64_t hash = st.stateHash();
  const double energy = st.totalEnergyJ();
  const Ledger ledger = st.total();
  const double low = double(float(0.3));  // thresholds per voxel are stored in float
  std::size_t above = 0;                  // voxels with at least that energy
  for (std::size_t i = 0; i < 64; ++i) {
    above += st.energyJ(i) >= low ? 1 : 0;
  }
  ASSERT_GT(above, st.ablatedCount());

  const std::uint32_t v = st.version();
  st.setTissueResponse(1, muForAlpha(0.5), 0.3);
  EXPECT_EQ(st.stateHash(), hash);  // no energy created or destroyed
  EXPECT_EQ(st.totalEnergyJ(), energy);
  EXPECT_EQ(st.total().absorbedJ, ledger.absorbedJ);
  EXPECT_EQ(st.version(), v + 1);
  EXPECT_EQ(st.ablatedCount(), above);
  for (std::size_t i = 0; i < 64; ++i) {
    EXPECT_EQ(st.ablated(i), st.energyJ(i) >= low) << i;
    if (st.energyJ(i) >= low) {
      EXPECT_EQ(st.fill(i), 1.0) << i;
    }
  }
  // Voxels above the new threshold keep their energy and take up nothing more.
  std::vector<double> before(64);
  for (std::size_t i = 0; i < 64; ++i) {
    before[i] = st.energyJ(i);
  }
  const Ledger step = shoot(st, 5.0);
  EXPECT_NEAR(step.imbalanceJ(), 0.0, 1e-12);
  EXPECT_NEAR(st.total().imbalanceJ(), 0.0, 1e-12);
  EXPECT_NEAR(st.totalEnergyJ(), energy + step.absorbedJ, 1e-12);
  for (std::size_t i = 0; i < 64; ++i) {
    if (before[i] >= low) {
      EXPECT_EQ(st.energyJ(i), before[i]) << i;
    }
  }
}

TEST(TissueEdit, RaisedThresholdLetsSaturatedVoxelsAbsorbAgain) {
  AblationState st = chain(16, 0.5, 1.0);
  shoot(st, 5.0);
  ASSERT_GT(st.ablatedCount(), 0U);
  ASSERT_EQ(st.energyJ(0), 1.0);
  st.setTissueResponse(1, muForAlpha(0.5), 2.0);
  EXPECT_EQ(st.ablatedCount(), 0U);  // 1 J per voxel at most: none reaches 2 J
  EXPECT_DOUBLE_EQ(st.fill(0), 0.5);
  shoot(st, 5.0);
  EXPECT_GT(st.energyJ(0), 1.0);
  EXPECT_LE(st.energyJ(0), 2.0);
  EXPECT_NEAR(st.total().imbalanceJ(), 0.0, 1e-12);
}

TEST(TissueEdit, BadValuesAreRejectedNamingTheFieldAndChangeNothing) {
  AblationState st = twoTissues();
  const auto where = [&](double mu, double thr, std::uint8_t c = 1) {
    try {
      st.setTissueResponse(c, mu, thr);
    } catch (const InputError& e) {
      return e.where();
    }
    return std::string("accepted");
  };
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(where(-0.1, 20.0), "tissues[1].attenuationPerMm");
  EXPECT_EQ(where(NAN, 20.0), "tissues[1].attenuationPerMm");
  EXPECT_EQ(where(inf, 20.0), "tissues[1].attenuationPerMm");
  EXPECT_EQ(where(0.1, -1.0), "tissues[1].thresholdJPerMl");
  EXPECT_EQ(where(0.1, NAN), "tissues[1].thresholdJPerMl");
  EXPECT_EQ(where(0.1, inf), "tissues[1].thresholdJPerMl");
  EXPECT_EQ(where(0.1, 1e300), "tissues[1].thresholdJPerMl");  // beyond float per voxel
  EXPECT_EQ(where(0.1, 20.0, 3), "tissueClass");
  EXPECT_EQ(st.tissues().tissues[1].attenuationPerMm, 0.1);
  EXPECT_EQ(st.tissues().tissues[1].thresholdJPerMl, 20.0);
  EXPECT_EQ(st.version(), 0U);
  EXPECT_EQ(where(0.0, 0.0), "accepted");  // zero is allowed (like air)
}

TEST(TissueEdit, AThresholdEditMarksExactlyTheBricksHoldingTheClass) {
  AblationState st = twoTissues();
  st.setTissueResponse(2, 0.3, 20.0);  // μ only: nothing stored changes
  EXPECT_EQ(st.version(), 0U);
  st.setTissueResponse(2, 0.3, 20.0);  // the same values: a no-op
  EXPECT_EQ(st.version(), 0U);
  st.setTissueResponse(2, 0.3, 10.0);
  ASSERT_EQ(st.version(), 1U);
  const glm::ivec3 nb = st.brickCounts();
  for (int bz = 0; bz < nb.z; ++bz) {
    for (int by = 0; by < nb.y; ++by) {
      for (int bx = 0; bx < nb.x; ++bx) {
        const std::size_t b =
            std::size_t(bx) +
            std::size_t(nb.x) * (std::size_t(by) + std::size_t(nb.y) * std::size_t(bz));
        EXPECT_EQ(st.brickVersion()[b], bz == 3 ? 1U : 0U)
            << bx << " " << by << " " << bz;  // z >= 24
      }
    }
  }
  // The next step's version is above the edit's.
  st.deposit(cone(), {});
  EXPECT_EQ(st.version(), 2U);
}

TEST(TissueEdit, StateHashAfterAnEditIsDeterministicForAnyThreadCount) {
  auto run = [](int threads, bool edit) {
    AblationState st = twoTissues();
    DepositionSettings ds;
    ds.threads = threads;
    ds.scheduling.minTasksPerWave = 0.0;  // the threaded schedule, kept across the edit (geometry only)
    const auto rays = cone();
    for (int s = 0; s < 6; ++s) {
      if (edit && s == 2) {
        st.setTissueResponse(1, 0.25, 8.0);
        st.setTissueResponse(2, 0.05, 30.0);
      }
      st.deposit(rays, ds);
    }
    EXPECT_NEAR(st.total().imbalanceJ(), 0.0, 1e-9 * st.total().emittedJ);
    if (threads > 1) {
      EXPECT_GT(st.scheduler().threadedSteps(), 0U) << threads << " threads";
    }
    return std::pair{st.stateHash(), st.ablatedCount()};
  };
  const auto ref = run(1, true);
  EXPECT_EQ(run(1, true), ref);
  EXPECT_EQ(run(2, true), ref);
  EXPECT_EQ(run(4, true), ref);
  const auto plain = run(1, false);
  EXPECT_NE(plain.first, ref.first);
  EXPECT_GT(ref.second, plain.second);  // lower liver threshold: more ablated
}
