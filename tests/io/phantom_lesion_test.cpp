// Phantoms against their analytic construction; planted lesions against the ellipsoid volume.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "ablate/error.hpp"
#include "ablate/lesion.hpp"
#include "ablate/phantoms.hpp"

using namespace ablate;

namespace {
std::size_t countLabel(const LabelVolume& l, int v) {
  return std::size_t(std::count(l.values().begin(), l.values().end(), std::uint8_t(v)));
}
double ellipsoidAreaMm2(const glm::dvec3& r) {  // Knud Thomsen, within about 1%
  const double p = 1.6075;
  const double ap = std::pow(r.x, p), bp = std::pow(r.y, p), cp = std::pow(r.z, p);
  return 4.0 * std::numbers::pi * std::pow((ap * bp + ap * cp + bp * cp) / 3.0, 1.0 / p);
}
}  // namespace

TEST(Phantoms, LayeredSphereHasDistinctLayersRisingInward) {
  const auto ph = phantoms::layeredSphere(64, 4);
  const Grid& g = ph.hu.grid();
  EXPECT_EQ(g.size, glm::ivec3(64));
  EXPECT_EQ(ph.labelNames.size(), 4U);
  const double outer = 0.45 * 64;
  const double shell = outer / 4;
  for (int l = 0; l < 4; ++l) {
    // Voxels in the middle of each shell carry that layer's HU and label.
    const double rMid = outer - (double(l) + 0.5) * shell;
    const glm::dvec3 idx = g.worldToIndex({rMid, 0.0, 0.0});
    const int i = int(std::lround(idx.x)), j = int(std::lround(idx.y)), k = int(std::lround(idx.z));
    EXPECT_NEAR(ph.hu.at(i, j, k), 100.0 + 300.0 * l, 5.0) << "layer " << l;
    EXPECT_EQ(ph.labels.at(i, j, k), l + 1);
    // Shell volumes follow 4/3·π(r_out³ − r_in³) within a voxel layer of each surface.
    const double ro = outer - l * shell, ri = ro - shell;
    const double want = 4.0 / 3.0 * std::numbers::pi * (ro * ro * ro - ri * ri * ri);
    const double tol = 4.0 * std::numbers::pi * (ro * ro + ri * ri) * 0.5;
    EXPECT_NEAR(double(countLabel(ph.labels, l + 1)), want, tol) << "layer " << l;
  }
  EXPECT_EQ(ph.hu.at(0, 0, 0), -1000);
  // Smooth boundary: HU changes by less than the full layer step between neighbours somewhere.
  const glm::dvec3 e = g.worldToIndex({outer, 0.0, 0.0});
  const int ie = int(std::lround(e.x));
  const int jc = int(std::lround(e.y)), kc = int(std::lround(e.z));
  EXPECT_GT(ph.hu.at(ie, jc, kc), -1000);
  EXPECT_LT(ph.hu.at(ie, jc, kc), 100);
  // Deterministic.
  const auto again = phantoms::layeredSphere(64, 4);
  EXPECT_TRUE(std::equal(ph.hu.values().begin(), ph.hu.values().end(), again.hu.values().begin()));
}

TEST(Phantoms, HardCubeInSoftCubeHasExactCubeVolumes) {
  const auto ph = phantoms::hardCubeInSoftCube(64);
  EXPECT_EQ(countLabel(ph.labels, 2), 16U * 16U * 16U);
  EXPECT_EQ(countLabel(ph.labels, 1), 32U * 32U * 32U - 16U * 16U * 16U);
  EXPECT_EQ(ph.hu.at(32, 32, 32), 1000);
  EXPECT_EQ(ph.hu.at(32, 32, 21), 40);  // inside soft, outside hard
  EXPECT_EQ(ph.labelNames.at(1), "soft");
  EXPECT_EQ(ph.labelNames.at(2), "hard");
}

TEST(Phantoms, LiverPhantomHasTumourAndAVesselPassingNearIt) {
  phantoms::LiverPhantomSpec s;
  const auto ph = phantoms::liverPhantom(s);
  const Grid& g = ph.hu.grid();
  EXPECT_EQ(ph.labelNames,
            (std::map<int, std::string>{{1, "body"}, {2, "liver"}, {3, "tumour"}, {4, "vessel"}}));
  for (int l = 1; l <= 4; ++l) {
    EXPECT_GT(countLabel(ph.labels, l), 100U) << l;
  }
  const double voxMm3 = g.voxelVolumeMm3();
  const double r = s.tumourRadiusMm;
  EXPECT_NEAR(double(countLabel(ph.labels, 3)) * voxMm3, 4.0 / 3.0 * std::numbers::pi * r * r * r,
              4.0 * std::numbers::pi * r * r * g.spacingMm.x);
  // Smallest distance between tumour and vessel voxel centres: the requested gap, ±1 voxel.
  std::vector<glm::dvec3> tumour, vessel;
  for (std::size_t i = 0; i < ph.labels.size(); ++i) {
    if (ph.labels[i] == 3) {
      tumour.push_back(g.indexToWorld(glm::dvec3(g.indexOf(i))));
    }
    if (ph.labels[i] == 4) {
      vessel.push_back(g.indexToWorld(glm::dvec3(g.indexOf(i))));
    }
  }
  double best = 1e300;
  for (const auto& a : tumour) {
    for (const auto& b : vessel) {
      best = std::min(best, glm::length(a - b));
    }
  }
  EXPECT_NEAR(best, s.vesselGapMm, 1.5 * g.spacingMm.x);
  // HU by tissue: tumour hypodense to liver, vessel enhanced.
  auto meanHu = [&](int l) {
    double sum = 0;
    std::size_t n = 0;
    for (std::size_t i = 0; i < ph.labels.size(); ++i) {
      if (ph.labels[i] == l) {
        sum += ph.hu[i], ++n;
      }
    }
    return sum / double(n);
  };
  EXPECT_LT(meanHu(3), meanHu(2) - 20.0);
  EXPECT_GT(meanHu(4), 120.0);  // 180 HU core, partial volume at the wall
}

TEST(Phantoms, SlabIsHomogeneousBelowItsAirLayer) {
  const auto ph = phantoms::slab(32, 55.0, 4);
  for (int k = 0; k < 32; ++k) {
    for (int j = 0; j < 32; ++j) {
      for (int i = 0; i < 32; ++i) {
        ASSERT_EQ(ph.hu.at(i, j, k), k < 4 ? -1000 : 55);
        ASSERT_EQ(ph.labels.at(i, j, k), k < 4 ? 0 : 1);
      }
    }
  }
  EXPECT_THROW(phantoms::slab(32, 55.0, 40), InputError);
  EXPECT_THROW(phantoms::layeredSphere(2), InputError);
}

namespace {
struct Planted {
  HuVolume before, after;
  LabelVolume labels;
  std::size_t count;
};
Planted plant(const LesionSpec& s, double spacingMm = 1.0) {
  const auto ph = phantoms::slab(64, 50.0, 0, spacingMm);
  Planted p{ph.hu, ph.hu, LabelVolume(ph.hu.grid(), 0), 0};
  p.count = plantLesion(p.after, p.labels, s);
  return p;
}
}  // namespace

TEST(Lesion, EllipsoidHasRequestedVolumeAndContrastAndLeavesOutsideUnchanged) {
  LesionSpec s;
  s.centerMm = {2.3, -1.7, 0.4};
  s.radiiMm = {12.0, 8.0, 6.0};
  s.label = 7;
  const auto p = plant(s);
  const double want = 4.0 / 3.0 * std::numbers::pi * 12.0 * 8.0 * 6.0;
  EXPECT_EQ(p.count, countLabel(p.labels, 7));
  EXPECT_NEAR(double(p.count), want, ellipsoidAreaMm2(s.radiiMm) * 1.0);  // one 1 mm layer
  const Grid& g = p.after.grid();
  std::size_t changedOutside = 0, inner = 0;
  for (std::size_t i = 0; i < p.after.size(); ++i) {
    const glm::dvec3 q = (g.indexToWorld(glm::dvec3(g.indexOf(i))) - s.centerMm) / s.radiiMm;
    const double rho = glm::length(q);
    // Radial distance outside is at least (rho - 1)·(smallest radius).
    if ((rho - 1.0) * 6.0 > 0.5 * s.edgeMm + 1e-9) {
      changedOutside += p.after[i] != p.before[i];
    }
    if ((1.0 - rho) * 6.0 > 0.5 * s.edgeMm + 1e-9) {
      ++inner;
      ASSERT_EQ(p.after[i], 50 - 40);  // surroundings 50 HU, contrast -40, no texture
    }
  }
  EXPECT_EQ(changedOutside, 0U);
  EXPECT_GT(inner, 1000U);
}

TEST(Lesion, LobulatedLesionKeepsVolumeAndIsDeterministicForASeed) {
  LesionSpec s;
  s.radiiMm = {10.0, 9.0, 8.0};
  s.lobulation = 0.4;
  s.seed = 42;
  const auto a = plant(s);
  const auto b = plant(s);
  EXPECT_TRUE(
      std::equal(a.after.values().begin(), a.after.values().end(), b.after.values().begin()));
  EXPECT_TRUE(
      std::equal(a.labels.values().begin(), a.labels.values().end(), b.labels.values().begin()));
  const double want = 4.0 / 3.0 * std::numbers::pi * 10.0 * 9.0 * 8.0;
  EXPECT_NEAR(double(a.count), want, ellipsoidAreaMm2(s.radiiMm));
  s.seed = 43;
  const auto c = plant(s);
  EXPECT_FALSE(
      std::equal(a.labels.values().begin(), a.labels.values().end(), c.labels.values().begin()));
  EXPECT_NEAR(double(c.count), want, ellipsoidAreaMm2(s.radiiMm));
  // Lobulation really changes the shape: it is not the plain ellipsoid.
  s.lobulation = 0.0;
  const auto e = plant(s);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < e.labels.size(); ++i) {
    differ += e.labels[i] != a.labels[i];
  }
  EXPECT_GT(differ, 100U);
}

TEST(Lesion, VolumeHoldsOnACoarseAnisotropicGridToo) {
  LesionSpec s;
  s.radiiMm = {20.0, 15.0, 18.0};
  const auto p = plant(s, 2.0);
  const double want = 4.0 / 3.0 * std::numbers::pi * 20.0 * 15.0 * 18.0;
  EXPECT_NEAR(double(p.count) * 8.0, want, ellipsoidAreaMm2(s.radiiMm) * 2.0);
}

TEST(Lesion, BadSpecsAreInputErrors) {
  auto ph = phantoms::slab(16);
  LesionSpec s;
  s.radiiMm = {0.0, 1.0, 1.0};
  EXPECT_THROW(plantLesion(ph.hu, ph.labels, s), InputError);
  s = {};
  s.label = 0;
  EXPECT_THROW(plantLesion(ph.hu, ph.labels, s), InputError);
  s = {};
  s.centerMm = {500.0, 0.0, 0.0};
  EXPECT_THROW(plantLesion(ph.hu, ph.labels, s), InputError);
  s = {};
  LabelVolume other(phantoms::slab(8).hu.grid(), 0);
  EXPECT_THROW(plantLesion(ph.hu, other, s), InputError);
}
