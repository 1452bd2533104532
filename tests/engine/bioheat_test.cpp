// The bioheat tier against closed forms (steady and transient point sources, a 1-D slab,
// damage at constant temperature), its energy ledger, its stability on hard cases, its
// generator and its thread-count independence.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>

#include "ablate/bioheat.hpp"
#include "ablate/error.hpp"

namespace ablate {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kBloodRhoC = 1050.0 * 3617.0;

ClassVolume cube(glm::ivec3 n, double hMm, std::uint8_t cls = 0) {
  Grid g;
  g.size = n;
  g.spacingMm = glm::dvec3(hMm);
  return ClassVolume(g, cls);
}

ThermalTissue liverWith(double perfusionPerS) {
  ThermalTissue t = thermalPreset("liver");
  t.perfusionPerS = perfusionPerS;
  return t;
}

// Fine box growth (so the box's Dirichlet edge does not bias a closed form) and a
// generator that never rolls off unless a test asks for it.
BioheatSettings accurate(bool perfusion = true) {
  BioheatSettings s;
  s.perfusion = perfusion;
  s.policy.growThresholdK = 1e-7;
  s.policy.rollOffTemperatureC = 900.0;
  s.policy.resumeTemperatureC = 800.0;
  return s;
}

RfElectrode pointAt(glm::ivec3 voxel, double hMm, double powerW) {
  RfElectrode e;
  e.tipMm = glm::dvec3(voxel) * hMm;
  e.requestedPowerW = powerW;
  return e;
}

double radiusMm(glm::ivec3 v, glm::ivec3 c, double hMm) {
  const glm::dvec3 d = glm::dvec3(v - c) * hMm;
  return std::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
}

// Largest relative error of T − T_b against `exact(rMm)` over voxels with r in [r0, r1].
template <class F>
double maxRelativeError(const BioheatSolver& s, glm::ivec3 c, double hMm, double r0, double r1,
                        F exact) {
  const glm::ivec3 n = s.grid().size;
  double worst = 0.0;
  for (int z = 0; z < n.z; ++z) {
    for (int y = 0; y < n.y; ++y) {
      for (int x = 0; x < n.x; ++x) {
        const double r = radiusMm({x, y, z}, c, hMm);
        if (r < r0 - 1e-9 || r > r1 + 1e-9) {
          continue;
        }
        const double want = exact(r);
        worst = std::max(worst, std::abs(s.temperatureC(x, y, z) - 37.0 - want) / want);
      }
    }
  }
  return worst;
}

// Largest relative error of the shell averages of T − T_b against those of `exact(rMm)`,
// over shells [r − h/2, r + h/2) with r = r0, r0 + h, ... up to r1. The 7-point stencil's
// Green's function is anisotropic (about +1/(4n²) along an axis n voxels out, −1/(6n²)
// along a diagonal, Duffin 1953); the anisotropy averages out over a shell.
template <class F>
double maxShellError(const BioheatSolver& s, glm::ivec3 c, double hMm, double r0, double r1,
                     F exact) {
  const glm::ivec3 n = s.grid().size;
  const int shells = int(std::lround((r1 - r0) / hMm)) + 1;
  std::vector<double> num(std::size_t(shells), 0.0);
  std::vector<double> want(std::size_t(shells), 0.0);
  for (int z = 0; z < n.z; ++z) {
    for (int y = 0; y < n.y; ++y) {
      for (int x = 0; x < n.x; ++x) {
        const double r = radiusMm({x, y, z}, c, hMm);
        const int b = int(std::floor((r - r0) / hMm + 0.5));
        if (b < 0 || b >= shells) {
          continue;
        }
        num[std::size_t(b)] += s.temperatureC(x, y, z) - 37.0;
        want[std::size_t(b)] += exact(r);
      }
    }
  }
  double worst = 0.0;
  for (int b = 0; b < shells; ++b) {
    worst = std::max(worst,
                     std::abs(num[std::size_t(b)] - want[std::size_t(b)]) / want[std::size_t(b)]);
  }
  return worst;
}

// The steady point source in perfused tissue: T − T_b = P·e^(−r/L)/(4πkr), with the
// liver's total blood flow (IT'IS: 0.0155 1/s, L = 3.0 mm) in a cube reaching 15 mm (5 L)
// from the source. Returns the shell and the pointwise errors over r in [r0, r1].
std::pair<double, double> steadyPointError(double hMm, double r0Mm, double r1Mm) {
  const double w = 0.0155;
  const ThermalTissue t = liverWith(w);
  const double k = t.conductivityWPerMK;
  const double lM = std::sqrt(k / (w * kBloodRhoC));
  const int half = int(std::lround(15.0 / hMm));
  const glm::ivec3 c(half);
  BioheatSolver s(cube(glm::ivec3(2 * half + 1), hMm), {t}, accurate());
  const double p = 0.02;
  s.setRfElectrode(pointAt(c, hMm, p));
  for (int i = 0; i < 25; ++i) {
    s.step(20.0);
  }
  auto exact = [&](double rMm) {
    const double r = rMm * 1e-3;
    return p * std::exp(-r / lM) / (4.0 * kPi * k * r);
  };
  return {maxShellError(s, c, hMm, r0Mm, r1Mm, exact),
          maxRelativeError(s, c, hMm, r0Mm, r1Mm, exact)};
}

TEST(Bioheat, SteadyPointSourceInPerfusedTissueFollowsTheClosedForm) {
  double last = 1e9;
  for (const double h : {2.0, 1.0, 0.5}) {
    const auto [shell, point] = steadyPointError(h, 6.0, 8.0);
    std::printf(
        "steady point source, h = %.2f mm, r in [6, 8] mm: shell error %.4f, pointwise %.4f\n", h,
        shell, point);
    EXPECT_LT(point, last) << "h = " << h;
    last = point;
  }
  const auto [shell, point] = steadyPointError(0.5, 1.5, 6.0);
  std::printf(
      "steady point source, h = 0.50 mm, r in [3 voxels, 6 mm]: shell error %.4f, pointwise %.4f\n",
      shell, point);
  EXPECT_LT(shell, 0.02);
  EXPECT_LT(point, 0.07);  // pointwise: the stencil's anisotropy, +2.8% at 3 voxels on an axis
}

// Without perfusion, from t = 0: T − T_b = P/(4πkr)·erfc(r/(2√(αt))).
double transientPointError(double hMm) {
  const ThermalTissue t = liverWith(0.0);
  const double k = t.conductivityWPerMK;
  const double alpha = k / (t.densityKgPerM3 * t.heatCapacityJPerKgK);
  const int half = int(std::lround(9.0 / hMm));
  const glm::ivec3 c(half);
  BioheatSolver s(cube(glm::ivec3(2 * half + 1), hMm), {t}, accurate(false));
  const double p = 0.02;
  const double time = 20.0;
  s.setRfElectrode(pointAt(c, hMm, p));
  for (int i = 0; i < 10; ++i) {
    s.step(time / 10.0);
  }
  return maxRelativeError(s, c, hMm, 2.0, 4.0, [&](double rMm) {
    const double r = rMm * 1e-3;
    return p / (4.0 * kPi * k * r) * std::erfc(r / (2.0 * std::sqrt(alpha * time)));
  });
}

// Prints error(h) at h = 1, 0.5, 0.25 mm and expects it to fall, ending below `finest`.
template <class F>
void expectFallingErrors(const char* what, F error, double finest) {
  double last = 1e9;
  for (const double h : {1.0, 0.5, 0.25}) {
    const double e = error(h);
    std::printf("%s, h = %.2f mm: max error %.3e\n", what, h, e);
    EXPECT_LT(e, last) << what << ", h = " << h;
    last = e;
  }
  EXPECT_LT(last, finest) << what;
}

TEST(Bioheat, TransientPointSourceFollowsTheClosedForm) {
  expectFallingErrors("transient point source, relative, r in [2, 4] mm", transientPointError,
                      0.02);
}

// A perfused slab between two body-temperature planes 20 mm apart, heated uniformly by a
// power field: T − T_b = (q/β)(1 − cosh((x − a/2)/L)/cosh(a/(2L))), β = wρ_b c_b.
// The slab is the middle row of an (n, 3, 3) grid whose other voxels are insulating air.
double slabError(double hMm) {
  const double w = 0.034;
  const ThermalTissue t = liverWith(w);
  const double beta = w * kBloodRhoC;
  const double lM = std::sqrt(t.conductivityWPerMK / beta);
  const double aM = 20e-3;
  const int n = int(std::lround(20.0 / hMm)) - 1;
  ClassVolume cls = cube({n, 3, 3}, hMm, 1);
  for (int x = 0; x < n; ++x) {
    cls.at(x, 1, 1) = 0;
  }
  const double q = 10.0 * beta;  // W/m^3: a 10 K rise far from the planes
  const double voxelM3 = std::pow(hMm * 1e-3, 3);
  std::vector<float> field(cls.size(), 0.0F);
  for (int x = 0; x < n; ++x) {
    field[cls.grid().linear(x, 1, 1)] = float(q * voxelM3);
  }
  BioheatSolver s(std::move(cls), {t, thermalPreset("air")}, accurate());
  s.setPowerField(field);
  for (int i = 0; i < 40; ++i) {
    s.step(10.0);
  }
  double worst = 0.0;
  const double qv = double(field[s.grid().linear(0, 1, 1)]) / voxelM3;  // the float-rounded q
  for (int x = 0; x < n; ++x) {
    const double xm = (x + 1) * hMm * 1e-3;
    const double want =
        qv / beta * (1.0 - std::cosh((xm - aM / 2) / lM) / std::cosh(aM / (2 * lM)));
    worst = std::max(worst, std::abs(s.temperatureC(x, 1, 1) - 37.0 - want) / (qv / beta));
  }
  return worst;
}

TEST(Bioheat, PerfusedSlabFollowsTheClosedForm) {
  expectFallingErrors("1-D perfused slab, relative to the far-field rise", slabError, 1e-3);
}

// At a constant temperature Ω = A·e^(−Ea/RT)·t and CEM43 = R^(43−T)·t, to float rounding.
TEST(Bioheat, DamageAtConstantTemperatureIsExactToRounding) {
  for (const double tc : {40.0, 45.0, 60.0}) {
    BioheatSettings st = accurate();
    st.bodyTemperatureC = tc;
    const ThermalTissue t = thermalPreset("liver");
    BioheatSolver s(cube({5, 5, 5}, 1.0), {t}, st);
    s.setRfElectrode(pointAt({2, 2, 2}, 1.0, 0.0));
    const int steps = 200;
    const double dt = 0.05;
    for (int i = 0; i < steps; ++i) {
      s.step(dt);
    }
    const double time = steps * dt;
    const double omega =
        tc >= 43.0
            ? t.arrheniusAPerS *
                  std::exp(-t.arrheniusEaJPerMol / (kGasConstantJPerMolK * (tc + kKelvinOffset))) *
                  time
            : 0.0;
    const double cem = std::pow(tc >= 43.0 ? 0.5 : 0.25, 43.0 - tc) * time / 60.0;
    const double tol = steps * 6e-8;  // one float rounding per step
    const Volume<float> o = s.arrheniusOmega();
    const Volume<float> c = s.cem43Minutes();
    std::printf("T = %.0f degC: Omega %.6g (exact %.6g), CEM43 %.6g min (exact %.6g)\n", tc,
                double(o.at(1, 2, 3)), omega, double(c.at(1, 2, 3)), cem);
    EXPECT_EQ(s.maxTemperatureC(), tc);
    EXPECT_EQ(s.minTemperatureC(), tc);
    for (std::size_t v = 0; v < o.size(); ++v) {
      EXPECT_NEAR(double(o[v]), omega, tol * omega) << "T " << tc;
      EXPECT_NEAR(double(c[v]), cem, tol * cem) << "T " << tc;
    }
  }
}

// A cooled electrode beside a vessel, in perfused tissue, with the box growing: every
// joule delivered is stored or lost through one of the four sinks.
TEST(Bioheat, LedgerClosesToRounding) {
  ClassVolume cls = cube({40, 40, 40}, 1.0);
  for (int z = 0; z < 40; ++z) {
    for (int y = 18; y < 22; ++y) {
      for (int x = 26; x < 30; ++x) {
        cls.at(x, y, z) = 1;
      }
    }
  }
  BioheatSettings st;
  BioheatSolver s(std::move(cls), {thermalPreset("liver"), thermalPreset("blood")}, st);
  RfElectrode e = pointAt({20, 20, 16}, 1.0, 30.0);
  e.cooled = true;
  e.activeLengthMm = 8.0;
  s.setRfElectrode(e);
  std::vector<float> hifu(s.grid().voxelCount(), 0.0F);
  hifu[s.grid().linear(12, 20, 20)] = 2.0F;
  s.setPowerField(hifu);
  const glm::ivec3 box0 = s.boxSize();
  for (int i = 0; i < 60; ++i) {
    s.step(1.0);
  }
  const ThermalLedger l = s.ledger();
  std::printf(
      "ledger: delivered %.6f J = stored %.6f + perfusion %.6f + boundary %.6f + vessel %.6f + "
      "electrode %.6f; imbalance %.3e J; box %dx%dx%d after %llu growths\n",
      l.deliveredJ, l.storedJ, l.perfusionLossJ, l.boundaryLossJ, l.vesselJ, l.electrodeJ,
      l.imbalanceJ(), s.boxSize().x, s.boxSize().y, s.boxSize().z,
      static_cast<unsigned long long>(s.boxGrowths()));
  EXPECT_GT(l.deliveredJ, 0.0);
  EXPECT_GT(l.perfusionLossJ, 0.0);
  EXPECT_GT(l.vesselJ, 0.0);
  EXPECT_GT(l.electrodeJ, 0.0);
  EXPECT_GT(s.boxGrowths(), 0U);
  EXPECT_GT(s.boxSize().x, box0.x);
  EXPECT_LE(std::abs(l.imbalanceJ()), 1e-9 * l.deliveredJ);
  // The vessel and the cooled tip stay at their temperatures.
  EXPECT_EQ(s.temperatureC(27, 19, 5), 37.0);
  EXPECT_EQ(s.temperatureC(20, 20, 20), 20.0);
}

// The discrete maximum principle for a run with sources switched off after `onSteps`: no
// NaN, nothing below the coldest of T_b and the initial temperature, nothing above T_b plus
// the delivered energy over the smallest heat capacity; once the sources are off the
// hottest voxel never warms.
void expectBounded(BioheatSolver& s, double dtS, int onSteps, int offSteps,
                   double minCapacityJPerK) {
  for (int i = 0; i < onSteps; ++i) {
    s.step(dtS);
    const ThermalLedger l = s.ledger();
    ASSERT_TRUE(std::isfinite(s.maxTemperatureC()));
    ASSERT_GE(s.minTemperatureC(), 37.0);
    ASSERT_LE(s.maxTemperatureC(), 37.0 + l.deliveredJ / minCapacityJPerK);
  }
  s.setRfElectrode(std::nullopt);
  s.setPowerField({});
  double last = s.maxTemperatureC();
  for (int i = 0; i < offSteps; ++i) {
    s.step(dtS);
    ASSERT_GE(s.minTemperatureC(), 37.0);
    ASSERT_LE(s.maxTemperatureC(), last + 1e-12);
    last = s.maxTemperatureC();
  }
  const Volume<float> t = s.temperatureVolumeC();
  for (std::size_t v = 0; v < t.size(); ++v) {
    ASSERT_TRUE(std::isfinite(t[v]));
  }
}

double liverCapacity(double hMm) {
  return 1079.0 * 3540.0 * std::pow(hMm * 1e-3, 3);
}

TEST(BioheatStability, ConductivityJumping1000xBetweenNeighbours) {
  ClassVolume cls = cube({15, 15, 15}, 1.0);
  for (int z = 0; z < 15; ++z) {
    for (int y = 0; y < 15; ++y) {
      for (int x = 0; x < 15; ++x) {
        cls.at(x, y, z) = std::uint8_t(x > 7 ? 1 : (y > 7 ? 2 : 0));
      }
    }
  }
  ThermalTissue high = thermalPreset("liver");
  high.conductivityWPerMK *= 1000.0;
  ThermalTissue low = thermalPreset("liver");
  low.conductivityWPerMK /= 1000.0;
  BioheatSolver s(std::move(cls), {thermalPreset("liver"), high, low}, accurate());
  s.setRfElectrode(pointAt({7, 7, 7}, 1.0, 1.0));
  expectBounded(s, 2.0, 3, 3, liverCapacity(1.0));
  EXPECT_GT(s.subSteps(), 1000U);  // the stiff side sets the sub-step
}

TEST(BioheatStability, ZeroPerfusion) {
  BioheatSolver s(cube({21, 21, 21}, 1.0), {liverWith(0.0)}, accurate(false));
  s.setRfElectrode(pointAt({10, 10, 10}, 1.0, 0.5));
  expectBounded(s, 5.0, 6, 6, liverCapacity(1.0));
  EXPECT_EQ(s.ledger().perfusionLossJ, 0.0);
}

TEST(BioheatStability, Perfusion100xLiver) {
  BioheatSolver s(cube({21, 21, 21}, 1.0), {liverWith(100.0 * 6.4e-3)}, accurate());
  s.setRfElectrode(pointAt({10, 10, 10}, 1.0, 0.5));
  expectBounded(s, 5.0, 6, 6, liverCapacity(1.0));
  EXPECT_GT(s.ledger().perfusionLossJ, 0.5 * s.ledger().deliveredJ);
}

TEST(BioheatStability, StepOf100TimesTheExplicitBound) {
  BioheatSolver s(cube({21, 21, 21}, 1.0), {thermalPreset("liver")}, accurate());
  s.setRfElectrode(pointAt({10, 10, 10}, 1.0, 0.5));
  const double bound = s.explicitBoundS();
  const double homogeneous =
      1.0 / (6.0 * 0.52 / (1079.0 * 3540.0 * 1e-6) + 6.4e-3 * kBloodRhoC / (1079.0 * 3540.0));
  EXPECT_NEAR(bound, homogeneous, 1e-6 * homogeneous);  // the stated bound, from float coefficients
  expectBounded(s, 100.0 * bound, 2, 2, liverCapacity(1.0));
  EXPECT_GE(s.subSteps(), 4U * 111U);
}

TEST(BioheatStability, QuarterMillimetreVoxels) {
  BioheatSolver s(cube({31, 31, 31}, 0.25), {thermalPreset("liver")}, accurate());
  s.setRfElectrode(pointAt({15, 15, 15}, 0.25, 0.05));
  expectBounded(s, 1.0, 3, 3, liverCapacity(0.25));
}

TEST(BioheatStability, MicrowattSource) {
  BioheatSolver s(cube({15, 15, 15}, 1.0), {thermalPreset("liver")}, accurate());
  s.setRfElectrode(pointAt({7, 7, 7}, 1.0, 1e-6));
  expectBounded(s, 1.0, 5, 3, liverCapacity(1.0));
}

TEST(BioheatStability, TenKilowattSource) {
  BioheatSolver rf(cube({15, 15, 15}, 1.0), {thermalPreset("liver")}, BioheatSettings{});
  rf.setRfElectrode(pointAt({7, 7, 7}, 1.0, 1e4));
  expectBounded(rf, 0.5, 2, 2, liverCapacity(1.0));
  BioheatSolver field(cube({15, 15, 15}, 1.0), {thermalPreset("liver")}, accurate());
  std::vector<float> w(field.grid().voxelCount(), 0.0F);
  w[field.grid().linear(7, 7, 7)] = 1e4F;
  field.setPowerField(w);
  expectBounded(field, 0.5, 2, 2, liverCapacity(1.0));
}

// A scene with every feature, run on 1 and 2 threads.
std::uint64_t sceneHash(int threads, Volume<float>* temperature) {
  ClassVolume cls = cube({30, 28, 26}, 1.0);
  for (int z = 0; z < 26; ++z) {
    cls.at(20, 14, z) = 1;
  }
  BioheatSettings st;
  st.threads = threads;
  BioheatSolver s(std::move(cls), {thermalPreset("liver"), thermalPreset("blood")}, st);
  RfElectrode e = pointAt({14, 14, 10}, 1.0, 40.0);
  e.cooled = true;
  e.activeLengthMm = 5.0;
  s.setRfElectrode(e);
  for (int i = 0; i < 20; ++i) {
    s.step(1.0);
  }
  *temperature = s.temperatureVolumeC();
  return s.stateHash();
}

TEST(Bioheat, OneAndTwoThreadsAreBitIdentical) {
  Volume<float> t1;
  Volume<float> t2;
  const std::uint64_t h1 = sceneHash(1, &t1);
  const std::uint64_t h2 = sceneHash(2, &t2);
  EXPECT_EQ(h1, h2);
  ASSERT_EQ(t1.size(), t2.size());
  EXPECT_EQ(std::memcmp(t1.data(), t2.data(), t1.size() * sizeof(float)), 0);
}

// An uncooled point electrode at 20 W reaches 100 °C within seconds: power rolls off, the
// tissue cools below the resume temperature and power comes back.
TEST(Bioheat, GeneratorRollsOffAt100CAndResumes) {
  BioheatSolver s(cube({21, 21, 21}, 1.0), {thermalPreset("liver")}, BioheatSettings{});
  s.setRfElectrode(pointAt({10, 10, 10}, 1.0, 20.0));
  double hottest = 0.0;
  double deliveredAtFirstRollOff = -1.0;
  for (int i = 0; i < 200; ++i) {
    s.step(0.1);
    hottest = std::max(hottest, s.maxTemperatureC());
    if (deliveredAtFirstRollOff < 0.0 && s.ledger().rollOffs > 0) {
      deliveredAtFirstRollOff = s.ledger().deliveredJ;
    }
  }
  const ThermalLedger l = s.ledger();
  std::printf("roll-off: %llu roll-offs, delivered %.2f of %.1f J requested, hottest %.2f degC\n",
              static_cast<unsigned long long>(l.rollOffs), l.deliveredJ, l.requestedJ, hottest);
  EXPECT_GT(deliveredAtFirstRollOff, 0.0);
  EXPECT_GT(l.deliveredJ, deliveredAtFirstRollOff);  // power came back
  EXPECT_GE(l.rollOffs, 2U);
  EXPECT_LT(l.deliveredJ, 0.9 * l.requestedJ);
  EXPECT_GE(hottest, 100.0);
  EXPECT_LE(hottest, 100.0 + BioheatPolicy{}.maxSourceRiseK);
}

// The same power through a cooled tip keeps the tip at the coolant temperature and delivers
// more before rolling off.
TEST(Bioheat, CooledElectrodeDeliversMoreThanUncooled) {
  auto run = [](bool cooled) {
    BioheatSolver s(cube({25, 25, 25}, 1.0), {thermalPreset("liver")}, BioheatSettings{});
    RfElectrode e = pointAt({12, 12, 8}, 1.0, 30.0);
    e.activeLengthMm = 6.0;
    e.cooled = cooled;
    s.setRfElectrode(e);
    for (int i = 0; i < 30; ++i) {
      s.step(0.5);
    }
    if (cooled) {
      EXPECT_EQ(s.temperatureC(12, 12, 10), 20.0);
    }
    return s.ledger();
  };
  const ThermalLedger cooled = run(true);
  const ThermalLedger uncooled = run(false);
  EXPECT_GT(cooled.deliveredJ, uncooled.deliveredJ);
  EXPECT_LT(cooled.rollOffs, uncooled.rollOffs);
}

// A vessel held at blood temperature leaves its neighbourhood cooler than the mirror point
// on the far side of the source.
TEST(Bioheat, VesselCoolsItsNeighbourhood) {
  ClassVolume cls = cube({25, 25, 25}, 1.0);
  for (int z = 0; z < 25; ++z) {
    cls.at(17, 12, z) = 1;
  }
  BioheatSolver s(std::move(cls), {thermalPreset("liver"), thermalPreset("blood")}, accurate());
  s.setRfElectrode(pointAt({12, 12, 12}, 1.0, 1.0));
  for (int i = 0; i < 30; ++i) {
    s.step(1.0);
  }
  EXPECT_EQ(s.temperatureC(17, 12, 12), 37.0);
  EXPECT_LT(s.temperatureC(16, 12, 12), s.temperatureC(8, 12, 12));
  EXPECT_GT(s.ledger().vesselJ, 0.0);
}

// The growing box gives what a box over the whole grid gives, to the growth threshold.
TEST(Bioheat, GrowingBoxMatchesTheWholeGrid) {
  auto run = [](int margin) {
    BioheatSettings st;
    st.policy.boxMarginVoxels = margin;
    st.policy.growThresholdK = 1e-4;
    BioheatSolver s(cube({41, 41, 41}, 1.0), {thermalPreset("liver")}, st);
    s.setRfElectrode(pointAt({20, 20, 20}, 1.0, 0.5));
    for (int i = 0; i < 30; ++i) {
      s.step(2.0);
    }
    return std::pair(s.temperatureVolumeC(), s.boxGrowths());
  };
  const auto [grown, growths] = run(3);
  const auto [whole, none] = run(100);
  EXPECT_GT(growths, 0U);
  EXPECT_EQ(none, 0U);
  double worst = 0.0;
  for (std::size_t v = 0; v < grown.size(); ++v) {
    worst = std::max(worst, std::abs(double(grown[v]) - double(whole[v])));
  }
  EXPECT_LT(worst, 1e-3);
}

template <class F>
void expectInputError(const std::string& where, F f) {
  try {
    f();
    ADD_FAILURE() << "no InputError for " << where;
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), where) << e.what();
  }
}

TEST(Bioheat, BadInputNamesTheField) {
  ThermalTissue bad = thermalPreset("liver");
  bad.conductivityWPerMK = -1.0;
  expectInputError("tissues[1].conductivityWPerMK", [&] {
    BioheatSolver s(cube({4, 4, 4}, 1.0), {thermalPreset("liver"), bad}, BioheatSettings{});
  });
  bad = thermalPreset("liver");
  bad.perfusionPerS = std::nan("");
  expectInputError("tissues[0].perfusionPerS", [&] {
    BioheatSolver s(cube({4, 4, 4}, 1.0), {bad}, BioheatSettings{});
  });
  expectInputError("tissueClass", [&] {
    BioheatSolver s(cube({4, 4, 4}, 1.0, 3), {thermalPreset("liver")}, BioheatSettings{});
  });
  BioheatSettings st;
  st.policy.stabilitySafety = 1.5;
  expectInputError("bioheat.policy.stabilitySafety", [&] {
    BioheatSolver s(cube({4, 4, 4}, 1.0), {thermalPreset("liver")}, st);
  });
  expectInputError("thermalPreset", [] { (void)thermalPreset("livr"); });
  BioheatSolver s(cube({4, 4, 4}, 1.0), {thermalPreset("liver")}, BioheatSettings{});
  expectInputError("dtS", [&] { s.step(0.0); });
  expectInputError("rf.tipMm", [&] { s.setRfElectrode(pointAt({9, 9, 9}, 1.0, 1.0)); });
  RfElectrode e = pointAt({1, 1, 1}, 1.0, -2.0);
  expectInputError("rf.requestedPowerW", [&] { s.setRfElectrode(e); });
  const std::vector<float> shortField(10, 1.0F);
  expectInputError("powerField", [&] { s.setPowerField(shortField); });
  std::vector<float> negative(64, 0.0F);
  negative[5] = -1.0F;
  expectInputError("powerField[5]", [&] { s.setPowerField(negative); });
}

}  // namespace
}  // namespace ablate
