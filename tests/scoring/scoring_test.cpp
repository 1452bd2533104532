// The clinical score on analytic spheres (physics-anchors.md, "Scoring"): margins within one
// voxel of the continuous answer, volumes against the sphere volumes, edge cases.
#include <cmath>
#include <map>
#include <string>

#include <gtest/gtest.h>

#include "ablate/error.hpp"
#include "ablate/scoring.hpp"
#include "scoring_support.hpp"

namespace ablate {
namespace {

using testing::centredGrid;
using testing::sphereMask;
using testing::sphereMl;

// 0.5 mm voxels, ±18 mm: room for the 15 mm sphere with padding.
Grid fineGrid() {
  return centredGrid(glm::ivec3(72), glm::dvec3(0.5));
}

double maxSpacing(const Grid& g) {
  return std::max({g.spacingMm.x, g.spacingMm.y, g.spacingMm.z});
}

// Voxelised sphere volumes: counting 0.5 mm voxel centres in a sphere of radius >= 5 mm is
// within 1% of the volume (lattice-point error); 2% leaves room for anisotropic grids.
void expectVolume(double ml, double expectedMl, double rel, const char* what) {
  EXPECT_NEAR(ml, expectedMl, rel * expectedMl) << what;
}

void expectFinite(const Score& s) {
  for (double v : {s.ablatedMl, s.tumourMl, s.tumourAblatedMl, s.coverage, s.residualTumourMl,
                   s.healthyAblatedMl, s.marginHistogram.belowZero, s.marginHistogram.belowMargin,
                   s.marginHistogram.atLeastMargin}) {
    EXPECT_TRUE(std::isfinite(v));
  }
  if (s.minMarginMm) {
    EXPECT_TRUE(std::isfinite(*s.minMarginMm));
  }
  if (s.dice) {
    EXPECT_TRUE(std::isfinite(*s.dice));
  }
  for (const auto& [name, st] : s.structures) {
    EXPECT_TRUE(std::isfinite(st.ablatedMl)) << name;
    if (st.minDistanceMm) {
      EXPECT_TRUE(std::isfinite(*st.minDistanceMm)) << name;
    }
  }
}

void expectLedger(const Score& s) {
  EXPECT_DOUBLE_EQ(s.tumourAblatedMl + s.healthyAblatedMl, s.ablatedMl);
  EXPECT_DOUBLE_EQ(s.tumourAblatedMl + s.residualTumourMl, s.tumourMl);
  const MarginHistogram& h = s.marginHistogram;
  EXPECT_NEAR(h.belowZero + h.belowMargin + h.atLeastMargin, 1.0, 1e-12);
}

struct SphereCase {
  double tumourMm;
  double zoneMm;
  glm::dvec3 zoneCentreMm;
  double expectedMarginMm;
};

Score scoreSpheres(const Grid& g, const SphereCase& c, double marginMm = 5.0) {
  const Mask tumour = sphereMask(g, glm::dvec3(0.0), c.tumourMm);
  const Mask zone = sphereMask(g, c.zoneCentreMm, c.zoneMm);
  ScoreOptions o;
  o.marginMm = marginMm;
  return scoreAblation(tumour, zone, {}, o);
}

void checkSphereCase(const Grid& g, const SphereCase& c, double volumeRel) {
  SCOPED_TRACE("tumour " + std::to_string(c.tumourMm) + " mm, zone " + std::to_string(c.zoneMm) +
               " mm");
  const Score s = scoreSpheres(g, c);
  ASSERT_TRUE(s.minMarginMm.has_value());
  EXPECT_NEAR(*s.minMarginMm, c.expectedMarginMm, maxSpacing(g));
  expectVolume(s.tumourMl, sphereMl(c.tumourMm), volumeRel, "tumourMl");
  expectVolume(s.ablatedMl, sphereMl(c.zoneMm), volumeRel, "ablatedMl");
  expectLedger(s);
  expectFinite(s);
}

TEST(ScoreSpheres, ConcentricMarginsMatchRadiusDifference) {
  const Grid g = fineGrid();
  checkSphereCase(g, {5, 10, {0, 0, 0}, 5.0}, 0.02);
  checkSphereCase(g, {5, 15, {0, 0, 0}, 10.0}, 0.02);
  checkSphereCase(g, {10, 5, {0, 0, 0}, -5.0}, 0.02);
}

TEST(ScoreSpheres, ZoneTouchingTumourEdgeFromInsideGivesZeroMargin) {
  // A 10 mm zone shifted by 5 mm contains the 5 mm tumour and touches its edge at x = -5 mm.
  const Grid g = fineGrid();
  checkSphereCase(g, {5, 10, {5, 0, 0}, 0.0}, 0.02);
  const Score s = scoreSpheres(g, {5, 10, {5, 0, 0}, 0.0});
  EXPECT_EQ(s.coverage, 1.0);
  EXPECT_GT(s.marginHistogram.belowMargin, 0.0);    // near the touching point
  EXPECT_GT(s.marginHistogram.atLeastMargin, 0.0);  // the far side has 10 mm
}

TEST(ScoreSpheres, FiveMmZoneTouchingTumourFromOutside) {
  // A 5 mm zone centred 10 mm away touches the 5 mm tumour at one point: margin 0 there, and
  // the far side of the tumour survives 10 mm from the zone, which is the minimum.
  const Grid g = fineGrid();
  const Score s = scoreSpheres(g, {5, 5, {10, 0, 0}, 0.0});
  ASSERT_TRUE(s.minMarginMm.has_value());
  EXPECT_NEAR(*s.minMarginMm, -10.0, maxSpacing(g));
  EXPECT_GT(s.marginHistogram.belowZero, 0.9);
  EXPECT_LT(s.coverage, 0.01);
  expectLedger(s);
  // Nearest approach: φ of the tumour's surface against the zone reaches 0 ± one voxel.
  const Mask tumour = sphereMask(g, glm::dvec3(0.0), 5.0);
  const Mask zone = sphereMask(g, {10, 0, 0}, 5.0);
  const Score asStructure = scoreAblation(Mask(g, 0), zone, {{"tumour", tumour}});
  ASSERT_TRUE(asStructure.structures.at("tumour").minDistanceMm.has_value());
  EXPECT_NEAR(*asStructure.structures.at("tumour").minDistanceMm, 0.0, maxSpacing(g));
}

TEST(ScoreSpheres, CoverageAndVolumesMatchAnalyticSpheres) {
  const Grid g = fineGrid();
  {
    const Score s = scoreSpheres(g, {5, 10, {0, 0, 0}, 5.0});
    EXPECT_EQ(s.coverage, 1.0);
    EXPECT_EQ(s.residualTumourMl, 0.0);
    expectVolume(s.healthyAblatedMl, sphereMl(10) - sphereMl(5), 0.02, "healthyAblatedMl");
  }
  {
    const Score s = scoreSpheres(g, {10, 5, {0, 0, 0}, -5.0});
    EXPECT_NEAR(s.coverage, 0.125, 0.125 * 0.03);  // (5/10)^3
    EXPECT_EQ(s.healthyAblatedMl, 0.0);
    expectVolume(s.residualTumourMl, sphereMl(10) - sphereMl(5), 0.02, "residualTumourMl");
    EXPECT_EQ(s.marginHistogram.belowZero, 1.0);
  }
  {
    // Two 10 mm spheres 10 mm apart: lens volume π(4R + d)(2R − d)² / 12.
    const Score s = scoreSpheres(g, {10, 10, {10, 0, 0}, 0.0});
    const double lensMl = std::numbers::pi * (4 * 10.0 + 10.0) * 100.0 / 12.0 * 1e-3;
    expectVolume(s.tumourAblatedMl, lensMl, 0.03, "tumourAblatedMl");
    EXPECT_NEAR(s.coverage, lensMl / sphereMl(10), 0.03 * lensMl / sphereMl(10));
    expectLedger(s);
  }
}

TEST(ScoreSpheres, HistogramUsesConfiguredMargin) {
  const Grid g = fineGrid();
  const SphereCase c{5, 10, {0, 0, 0}, 5.0};
  const Score three = scoreSpheres(g, c, 3.0);  // every margin is 5 ± 0.5 mm
  EXPECT_EQ(three.marginHistogram.atLeastMargin, 1.0);
  EXPECT_EQ(three.marginHistogram.upperEdgeMm, 3.0);
  const Score eight = scoreSpheres(g, c, 8.0);
  EXPECT_EQ(eight.marginHistogram.belowMargin, 1.0);
  const Score fifteen = scoreSpheres(g, {5, 15, {0, 0, 0}, 10.0});
  EXPECT_EQ(fifteen.marginHistogram.atLeastMargin, 1.0);
}

// A sphere centred on the grid, sampled in slices of thickness hz at the grid's slice
// positions: Σ hz·π(r² − z²). Thick slices make this differ from 4/3πr³ (by 10% for r = 5 mm,
// hz = 2.5 mm); in-plane voxel counting then adds only the lattice error of the circles.
double slicedSphereMl(const Grid& g, double radiusMm) {
  double mm3 = 0.0;
  for (int k = 0; k < g.size.z; ++k) {
    const double z = (k - (g.size.z - 1) * 0.5) * g.spacingMm.z;
    mm3 += g.spacingMm.z * std::numbers::pi * std::max(0.0, radiusMm * radiusMm - z * z);
  }
  return mm3 * 1e-3;
}

TEST(ScoreSpheres, AnisotropicAndRotatedGridsGiveTheSamePhysicalAnswers) {
  const glm::dmat3 rotation(glm::rotate(glm::dmat4(1.0), 0.6, glm::normalize(glm::dvec3(1, 2, 3))));
  const glm::dmat3 flip(glm::dvec3(0, 1, 0), glm::dvec3(1, 0, 0), glm::dvec3(0, 0, -1));
  const glm::dvec3 spacing(0.8, 0.8, 2.5);
  const Grid plain = centredGrid({52, 52, 17}, spacing);
  const Score reference = scoreSpheres(plain, {5, 10, {0, 0, 0}, 5.0});
  for (const glm::dmat3& dir : {glm::dmat3(1.0), rotation, flip * rotation}) {
    const Grid g = centredGrid({52, 52, 17}, spacing, dir);
    SCOPED_TRACE(::testing::Message()
                 << "direction column 0 " << dir[0].x << "," << dir[0].y << "," << dir[0].z);
    for (const SphereCase& c :
         {SphereCase{5, 10, {0, 0, 0}, 5.0}, SphereCase{5, 15, {0, 0, 0}, 10.0},
          SphereCase{10, 5, {0, 0, 0}, -5.0}}) {
      checkSphereCase(g, c, 0.12);  // against 4/3πr³, with 2.5 mm slices
      const Score s = scoreSpheres(g, c);
      // In-plane lattice error of the small circles near a 5 mm sphere's poles: up to 4%.
      expectVolume(s.tumourMl, slicedSphereMl(g, c.tumourMm), 0.04, "tumourMl, sliced");
      expectVolume(s.ablatedMl, slicedSphereMl(g, c.zoneMm), 0.04, "ablatedMl, sliced");
    }
    // Concentric spheres about the rotation centre sample the same lattice in every frame.
    const Score same = scoreSpheres(g, {5, 10, {0, 0, 0}, 5.0});
    EXPECT_NEAR(same.tumourMl, reference.tumourMl, 1e-9);
    EXPECT_NEAR(*same.minMarginMm, *reference.minMarginMm, 1e-4);
    // The zone shift goes along world x, which the rotation mixes over all index axes.
    checkSphereCase(g, {5, 10, {5, 0, 0}, 0.0}, 0.12);
  }
}

TEST(ScoreStructures, GapOverlapAndFarStructures) {
  const Grid g = centredGrid(glm::ivec3(96), glm::dvec3(0.5));  // ±23.75 mm
  const Mask tumour = sphereMask(g, {0, 0, 0}, 5.0);
  const Mask zone = sphereMask(g, {0, 0, 0}, 10.0);
  const std::map<std::string, Mask> critical{
      {"beside", sphereMask(g, {20, 0, 0}, 3.0)},  // gap 20 − 3 − 10 = 7 mm
      {"inside", sphereMask(g, {10, 0, 0}, 3.0)},  // reaches 3 mm into the zone
      {"far", sphereMask(g, {-18, -14, 0}, 3.0)},  // outside the zone's box
      {"empty", Mask(g, 0)},
  };
  const Score s = scoreAblation(tumour, zone, critical);
  ASSERT_EQ(s.structures.size(), 4U);
  const double h = 0.5;
  ASSERT_TRUE(s.structures.at("beside").minDistanceMm);
  EXPECT_NEAR(*s.structures.at("beside").minDistanceMm, 7.0, h);
  EXPECT_EQ(s.structures.at("beside").ablatedMl, 0.0);
  ASSERT_TRUE(s.structures.at("inside").minDistanceMm);
  EXPECT_NEAR(*s.structures.at("inside").minDistanceMm, -3.0, h);
  // Lens of spheres R = 10, r = 3 at d = 10: π(R + r − d)²(d² + 2dr − 3r² + 2dR + 6rR − 3R²)/(12d).
  const double lensMl = std::numbers::pi * 9.0 * (100 + 60 - 27 + 200 + 180 - 300) / 120.0 * 1e-3;
  EXPECT_NEAR(s.structures.at("inside").ablatedMl, lensMl, 0.05 * lensMl);
  ASSERT_TRUE(s.structures.at("far").minDistanceMm);
  EXPECT_NEAR(*s.structures.at("far").minDistanceMm, std::sqrt(18.0 * 18 + 14 * 14) - 13.0, h);
  EXPECT_FALSE(s.structures.at("empty").minDistanceMm.has_value());
  EXPECT_EQ(s.structures.at("empty").ablatedMl, 0.0);
  expectFinite(s);
}

TEST(ScoreEdgeCases, EmptyTumourEmptyZoneAndBoth) {
  const Grid g = centredGrid(glm::ivec3(30), glm::dvec3(1.0));
  const Mask empty(g, 0);
  const Mask ball = sphereMask(g, {0, 0, 0}, 6.0);
  const std::map<std::string, Mask> critical{{"vessel", sphereMask(g, {10, 0, 0}, 2.0)}};

  const Score noTumour = scoreAblation(empty, ball, critical);
  EXPECT_EQ(noTumour.tumourMl, 0.0);
  EXPECT_EQ(noTumour.coverage, 0.0);
  EXPECT_FALSE(noTumour.minMarginMm.has_value());
  EXPECT_EQ(noTumour.marginHistogram.belowZero + noTumour.marginHistogram.belowMargin +
                noTumour.marginHistogram.atLeastMargin,
            0.0);
  EXPECT_EQ(noTumour.healthyAblatedMl, noTumour.ablatedMl);
  ASSERT_TRUE(noTumour.structures.at("vessel").minDistanceMm.has_value());
  expectFinite(noTumour);

  const Score noZone = scoreAblation(ball, empty, critical);
  EXPECT_EQ(noZone.ablatedMl, 0.0);
  EXPECT_EQ(noZone.coverage, 0.0);
  EXPECT_EQ(noZone.residualTumourMl, noZone.tumourMl);
  EXPECT_FALSE(noZone.minMarginMm.has_value());
  EXPECT_EQ(noZone.marginHistogram.belowZero, 1.0);
  EXPECT_FALSE(noZone.structures.at("vessel").minDistanceMm.has_value());
  expectFinite(noZone);
  expectLedger(noZone);

  ScoreOptions withPlan;
  withPlan.planned = &empty;
  const Score nothing = scoreAblation(empty, empty, critical, withPlan);
  EXPECT_EQ(nothing.ablatedMl, 0.0);
  EXPECT_EQ(nothing.coverage, 0.0);
  EXPECT_FALSE(nothing.minMarginMm.has_value());
  ASSERT_TRUE(nothing.dice.has_value());
  EXPECT_EQ(*nothing.dice, 1.0);
  expectFinite(nothing);
}

TEST(ScoreEdgeCases, TumourAndZoneAtTheGridEdgeHaveASurfaceThere) {
  // The tumour fills the grid: its surface is the grid's outer layer, which the zone (also
  // the whole grid) covers with margin 0.
  const Grid g = centredGrid(glm::ivec3(8, 9, 10), glm::dvec3(1.0, 1.5, 2.0));
  const Mask full(g, 1);
  const Score s = scoreAblation(full, full);
  ASSERT_TRUE(s.minMarginMm.has_value());
  EXPECT_EQ(*s.minMarginMm, 0.0);
  EXPECT_EQ(s.coverage, 1.0);
  EXPECT_EQ(s.marginHistogram.belowMargin, 1.0);
}

TEST(ScoreDice, PlannedAgainstAchieved) {
  const Grid g = fineGrid();
  const Mask tumour = sphereMask(g, {0, 0, 0}, 5.0);
  const Mask planned = sphereMask(g, {0, 0, 0}, 10.0);
  ScoreOptions o;
  o.planned = &planned;
  EXPECT_EQ(*scoreAblation(tumour, planned, {}, o).dice, 1.0);
  const Mask shifted = sphereMask(g, {10, 0, 0}, 10.0);  // lens over the sphere volume
  const double lensMl = std::numbers::pi * (4 * 10.0 + 10.0) * 100.0 / 12.0 * 1e-3;
  EXPECT_NEAR(*scoreAblation(tumour, shifted, {}, o).dice, lensMl / sphereMl(10), 0.02);
  EXPECT_FALSE(scoreAblation(tumour, shifted).dice.has_value());
}

TEST(ScoreDeterminism, ThreadCountDoesNotChangeTheScore) {
  const Grid g = fineGrid();
  const Mask tumour = sphereMask(g, {1, 2, 0}, 6.0);
  const Mask zone = sphereMask(g, {3, 0, 1}, 9.0);
  const std::map<std::string, Mask> critical{{"s", sphereMask(g, {-12, 4, 3}, 3.0)}};
  ScoreOptions one;
  one.threads = 1;
  ScoreOptions two;
  two.threads = 2;
  ScoreOptions many;
  many.threads = 7;
  const Score a = scoreAblation(tumour, zone, critical, one);
  for (const ScoreOptions& o : {two, many}) {
    const Score b = scoreAblation(tumour, zone, critical, o);
    EXPECT_EQ(a.minMarginMm, b.minMarginMm);
    EXPECT_EQ(a.marginHistogram.belowMargin, b.marginHistogram.belowMargin);
    EXPECT_EQ(a.marginHistogram.atLeastMargin, b.marginHistogram.atLeastMargin);
    EXPECT_EQ(a.structures.at("s").minDistanceMm, b.structures.at("s").minDistanceMm);
  }
  const Mask shellOne = marginShell(tumour, 5.0, 1);
  const Mask shellTwo = marginShell(tumour, 5.0, 2);
  EXPECT_TRUE(
      std::equal(shellOne.values().begin(), shellOne.values().end(), shellTwo.values().begin()));
}

TEST(MarginShell, IsTheTumourDilatedByTheMarginMinusTheTumour) {
  const Grid g = fineGrid();
  const Mask tumour = sphereMask(g, {0, 0, 0}, 5.0);
  const Mask shell = marginShell(tumour, 5.0);
  std::size_t n = 0;
  for (std::size_t v = 0; v < shell.size(); ++v) {
    EXPECT_FALSE(shell[v] != 0 && tumour[v] != 0) << "shell overlaps the tumour at " << v;
    n += shell[v] != 0 ? 1 : 0;
  }
  const double ml = double(n) * g.voxelVolumeMl();
  expectVolume(ml, sphereMl(10) - sphereMl(5), 0.03, "shell volume");
  // Every shell voxel lies between the spheres, to one voxel.
  for (int k = 0; k < g.size.z; ++k) {
    for (int j = 0; j < g.size.y; ++j) {
      for (int i = 0; i < g.size.x; ++i) {
        if (shell.at(i, j, k) != 0) {
          const double r = glm::length(g.indexToWorld(glm::dvec3(i, j, k)));
          EXPECT_GT(r, 5.0);
          EXPECT_LE(r, 10.0 + 0.5);
        }
      }
    }
  }
  // The shell plus the tumour, scored as a zone, has the margin it was built with.
  const Score s = scoreAblation(tumour, testing::unite(tumour, shell));
  EXPECT_NEAR(*s.minMarginMm, 5.0, 0.5);
}

TEST(ScoreInput, BadInputsNameTheField) {
  const Grid g = centredGrid(glm::ivec3(10), glm::dvec3(1.0));
  const Grid other = centredGrid(glm::ivec3(10), glm::dvec3(1.1));
  const Mask m(g, 0);
  const Mask wrong(other, 0);
  auto whereOf = [](auto&& f) {
    try {
      f();
    } catch (const InputError& e) {
      return e.where();
    }
    return std::string("no error");
  };
  EXPECT_EQ(whereOf([&] { (void)scoreAblation(m, wrong); }), "score.ablated");
  EXPECT_EQ(whereOf([&] {
              (void)scoreAblation(m, m, {{"aorta", wrong}});
            }),
            "score.critical.aorta");
  ScoreOptions o;
  o.planned = &wrong;
  EXPECT_EQ(whereOf([&] { (void)scoreAblation(m, m, {}, o); }), "score.planned");
  for (double bad : {0.0, -1.0, std::nan(""), double(INFINITY)}) {
    ScoreOptions b;
    b.marginMm = bad;
    EXPECT_EQ(whereOf([&] { (void)scoreAblation(m, m, {}, b); }), "score.marginMm") << bad;
  }
  EXPECT_EQ(whereOf([&] { (void)marginShell(m, -2.0); }), "marginShell.marginMm");
  Grid sheared = g;
  sheared.direction[1] = glm::dvec3(0.5, 1.0, 0.0);  // det 1, not orthonormal
  const Mask s(sheared, 0);
  EXPECT_EQ(whereOf([&] { (void)scoreAblation(s, s); }), "score.tumour.direction");
}

}  // namespace
}  // namespace ablate
