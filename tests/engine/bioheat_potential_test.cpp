// The RF electrode's Joule heat from the potential solved on the grid (RfSource::Potential):
// the published 1/r⁴ profile of a small electrode, shares summing to 1, the solve converged,
// no current through insulating tissue, a cooled electrode held at its coolant temperature
// with the ledger closed, the generator's state carried over an unchanged placement, and
// more energy delivered than the point source at the same power.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "ablate/bioheat.hpp"
#include "ablate/error.hpp"

namespace ablate {
namespace {

ClassVolume cube(int n, double hMm) {
  Grid g;
  g.size = glm::ivec3(n);
  g.spacingMm = glm::dvec3(hMm);
  return ClassVolume(g, std::uint8_t{0});
}

RfElectrode potentialAt(glm::dvec3 tipMm, double lengthMm, double powerW, bool cooled) {
  RfElectrode e;
  e.tipMm = tipMm;
  e.activeLengthMm = lengthMm;
  e.requestedPowerW = powerW;
  e.cooled = cooled;
  e.source = RfSource::Potential;
  e.radiusMm = 0.4;  // one voxel at 1 mm
  return e;
}

double sum(const Volume<float>& v) {
  double s = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    s += double(v[i]);
  }
  return s;
}

// A one-voxel electrode in homogeneous tissue is a small sphere: E ∝ 1/r², Joule heat
// σE² ∝ 1/r⁴ (the published point-source profile), so a shell [r0, r1) takes a share
// ∝ 1/r0 − 1/r1. Shells of voxel centres 5 to 12 voxels out, against the one at [3.5, 4.5).
TEST(BioheatPotential, SmallElectrodeGivesTheInverseFourthPowerProfile) {
  const int n = 49;
  BioheatSettings st;
  st.policy.potentialMarginVoxels = 24;
  st.policy.jouleCutoffOfPeak = 0.0;  // keep the far field
  BioheatSolver s(cube(n, 1.0), {thermalPreset("liver")}, st);
  s.setRfElectrode(potentialAt(glm::dvec3(24.0), 0.0, 10.0, false));
  EXPECT_LE(s.potentialResidual(), st.policy.potentialTolerance);
  EXPECT_GT(s.potentialIterations(), 0);
  const Volume<float> q = s.rfPowerShares();
  EXPECT_NEAR(sum(q), 1.0, 1e-5);
  std::vector<double> shell(16, 0.0);
  for (int z = 0; z < n; ++z) {
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        const double r =
            std::sqrt(double((x - 24) * (x - 24) + (y - 24) * (y - 24) + (z - 24) * (z - 24)));
        const int k = int(std::floor(r + 0.5));
        if (k < int(shell.size())) {
          shell[std::size_t(k)] += double(q.at(x, y, z));
        }
      }
    }
  }
  auto continuum = [](int k) { return 1.0 / (double(k) - 0.5) - 1.0 / (double(k) + 0.5); };
  for (int k = 5; k <= 12; ++k) {
    const double ratio = shell[std::size_t(k)] / shell[4];
    const double expected = continuum(k) / continuum(4);
    std::printf("shell %d voxels: share ratio to shell 4 %.4f, 1/r^4 profile %.4f\n", k, ratio,
                expected);
    EXPECT_NEAR(ratio / expected, 1.0, 0.15);  // lattice shells hold unequal voxel counts
  }
}

// Air around the electrode's side carries no current and takes no heat.
TEST(BioheatPotential, InsulatingTissueTakesNoJouleHeat) {
  ClassVolume cls = cube(30, 1.0);
  for (int z = 0; z < 30; ++z) {
    for (int y = 0; y < 30; ++y) {
      for (int x = 18; x < 30; ++x) {
        cls.at(x, y, z) = 1;
      }
    }
  }
  BioheatSolver s(std::move(cls), {thermalPreset("liver"), thermalPreset("air")},
                  BioheatSettings{});
  s.setRfElectrode(potentialAt({15.0, 15.0, 10.0}, 8.0, 20.0, true));
  const Volume<float> q = s.rfPowerShares();
  EXPECT_NEAR(sum(q), 1.0, 1e-5);
  for (int z = 0; z < 30; ++z) {
    for (int y = 0; y < 30; ++y) {
      for (int x = 18; x < 30; ++x) {
        ASSERT_EQ(q.at(x, y, z), 0.0F);
      }
    }
  }
}

// A cooled 10 mm electrode at 50 W ex vivo: the tip stays at the coolant temperature, the
// ledger closes, the generator holds the tissue at the electrode near 100 °C with roll-offs,
// and the hottest tissue lies off the electrode.
TEST(BioheatPotential, CooledElectrodeHoldsItsTipAndClosesTheLedger) {
  BioheatSettings st;
  st.perfusion = false;
  BioheatSolver s(cube(40, 1.0), {thermalPreset("liver")}, st);
  const RfElectrode e = potentialAt({20.0, 20.0, 15.0}, 10.0, 50.0, true);
  s.setRfElectrode(e);
  for (int i = 0; i < 60; ++i) {
    s.step(2.0);
    s.setRfElectrode(e);  // the same placement: shares and generator state carry over
  }
  const ThermalLedger l = s.ledger();
  std::printf(
      "cooled potential electrode, 120 s at 50 W requested: delivered %.1f J, "
      "%llu roll-offs, max %.2f degC, electrode took %.1f J, imbalance %.3e J\n",
      l.deliveredJ, static_cast<unsigned long long>(l.rollOffs), s.maxTemperatureC(), l.electrodeJ,
      l.imbalanceJ());
  EXPECT_EQ(s.temperatureC(20, 20, 20), e.coolantTemperatureC);
  EXPECT_LE(std::abs(l.imbalanceJ()), 1e-9 * l.deliveredJ);
  EXPECT_GT(l.rollOffs, 0U);
  EXPECT_LT(l.deliveredJ, l.requestedJ);
  EXPECT_GT(l.electrodeJ, 0.0);
  EXPECT_LE(s.maxTemperatureC(), st.policy.rollOffTemperatureC + st.policy.maxSourceRiseK);
  EXPECT_GT(s.maxTemperatureC(), 80.0);
}

// The potential spreads the heat, so at the same requested power the generator delivers
// more before the tissue at the electrode reaches 100 °C than with the cooled point source.
TEST(BioheatPotential, SpreadSourceRollsOffLessThanThePointSource) {
  auto run = [](RfSource source) {
    BioheatSolver s(cube(40, 1.0), {thermalPreset("liver")}, BioheatSettings{});
    RfElectrode e = potentialAt({20.0, 20.0, 12.0}, 15.0, 60.0, true);
    e.source = source;
    s.setRfElectrode(e);
    for (int i = 0; i < 30; ++i) {
      s.step(2.0);
    }
    return s.ledger();
  };
  const ThermalLedger point = run(RfSource::Point);
  const ThermalLedger spread = run(RfSource::Potential);
  std::printf("60 s at 60 W: point source %.1f J, %llu roll-offs; potential %.1f J, %llu\n",
              point.deliveredJ, static_cast<unsigned long long>(point.rollOffs), spread.deliveredJ,
              static_cast<unsigned long long>(spread.rollOffs));
  EXPECT_GT(spread.deliveredJ, 1.2 * point.deliveredJ);
}

TEST(BioheatPotential, BadInputNamesTheField) {
  BioheatSolver s(cube(10, 1.0), {thermalPreset("liver")}, BioheatSettings{});
  RfElectrode e = potentialAt({5.0, 5.0, 5.0}, 2.0, 1.0, false);
  e.radiusMm = 0.0;
  try {
    s.setRfElectrode(e);
    FAIL() << "no error";
  } catch (const InputError& err) {
    EXPECT_EQ(err.where(), "rf.radiusMm");
  }
  BioheatSettings st;
  st.policy.potentialMaxIterations = 0;
  try {
    st.validate();
    FAIL() << "no error";
  } catch (const InputError& err) {
    EXPECT_EQ(err.where(), "bioheat.policy.potentialMaxIterations");
  }
}

}  // namespace
}  // namespace ablate
