// The score against a brute-force evaluation of the definitions in scoring.hpp, on small
// irregular masks: this checks the ITK distance map, the surface definition and that the
// bounding-box restriction changes no value.
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "ablate/deposition.hpp"
#include "ablate/scoring.hpp"
#include "scoring_support.hpp"

namespace ablate {
namespace {

using testing::centredGrid;
using testing::phi;

constexpr double kTolMm = 1e-4;  // float distance map against double brute force

// A union of a few random spheres, seeded.
Mask blobs(const Grid& g, std::mt19937& rng, int count, glm::dvec3 centreMm, double spreadMm,
           double maxRadiusMm) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Mask m(g, 0);
  for (int b = 0; b < count; ++b) {
    const glm::dvec3 c = centreMm + spreadMm * glm::dvec3(u(rng), u(rng), u(rng));
    const double r = maxRadiusMm * (0.4 + 0.6 * std::abs(u(rng)));
    m = testing::unite(m, testing::sphereMask(g, c, r));
  }
  return m;
}

struct Reference {
  std::optional<double> minMarginMm;
  double belowZero = 0, belowMargin = 0, atLeastMargin = 0;
};

Reference referenceMargins(const Mask& tumour, const Mask& zone, double marginMm) {
  const Grid& g = tumour.grid();
  bool anyZone = false;
  for (std::size_t v = 0; v < zone.size(); ++v) {
    anyZone = anyZone || zone[v] != 0;
  }
  Reference r;
  std::size_t n = 0, below = 0, mid = 0, top = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < g.size.z; ++k) {
    for (int j = 0; j < g.size.y; ++j) {
      for (int i = 0; i < g.size.x; ++i) {
        if (!testing::surface(tumour, i, j, k)) {
          continue;
        }
        ++n;
        if (!anyZone) {
          ++below;
          continue;
        }
        const double m = -phi(zone, {i, j, k});
        best = std::min(best, m);
        if (m < 0) {
          ++below;
        } else if (m >= marginMm - kTolMm) {
          ++top;
        } else {
          ++mid;
        }
      }
    }
  }
  if (n > 0) {
    r.belowZero = double(below) / double(n);
    r.belowMargin = double(mid) / double(n);
    r.atLeastMargin = double(top) / double(n);
    if (anyZone) {
      r.minMarginMm = best;
    }
  }
  return r;
}

std::optional<double> referenceStructure(const Mask& s, const Mask& zone) {
  const Grid& g = s.grid();
  bool anyZone = false;
  for (std::size_t v = 0; v < zone.size(); ++v) {
    anyZone = anyZone || zone[v] != 0;
  }
  if (!anyZone) {
    return std::nullopt;
  }
  std::optional<double> best;
  for (int k = 0; k < g.size.z; ++k) {
    for (int j = 0; j < g.size.y; ++j) {
      for (int i = 0; i < g.size.x; ++i) {
        if (s.at(i, j, k) != 0) {
          const double d = phi(zone, {i, j, k});
          best = best ? std::min(*best, d) : d;
        }
      }
    }
  }
  return best;
}

void expectMatchesReference(const Mask& tumour, const Mask& zone,
                            const std::map<std::string, Mask>& critical, double marginMm) {
  ScoreOptions o;
  o.marginMm = marginMm;
  const Score s = scoreAblation(tumour, zone, critical, o);
  const Reference r = referenceMargins(tumour, zone, marginMm);
  ASSERT_EQ(s.minMarginMm.has_value(), r.minMarginMm.has_value());
  if (r.minMarginMm) {
    EXPECT_NEAR(*s.minMarginMm, *r.minMarginMm, kTolMm);
  }
  EXPECT_DOUBLE_EQ(s.marginHistogram.belowZero, r.belowZero);
  EXPECT_DOUBLE_EQ(s.marginHistogram.belowMargin, r.belowMargin);
  EXPECT_DOUBLE_EQ(s.marginHistogram.atLeastMargin, r.atLeastMargin);
  for (const auto& [name, mask] : critical) {
    const std::optional<double> ref = referenceStructure(mask, zone);
    const std::optional<double> got = s.structures.at(name).minDistanceMm;
    ASSERT_EQ(got.has_value(), ref.has_value()) << name;
    if (ref) {
      EXPECT_NEAR(*got, *ref, kTolMm) << name;
    }
  }
}

TEST(ScoreExact, RandomBlobsMatchBruteForce) {
  const Grid g =
      centredGrid({26, 22, 14}, {0.9, 1.1, 1.7},
                  glm::dmat3(glm::dvec3(0, 0, 1), glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0)));
  for (unsigned seed = 1; seed <= 6; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    // World axis x is index axis 1 here; the blobs are spread over the whole grid so that
    // some touch its edge and some structures lie outside the zone's box.
    const Mask tumour = blobs(g, rng, 3, {0, 0, 0}, 4.0, 4.0);
    const Mask zone = blobs(g, rng, 3, {1, 1, 0}, 5.0, 5.0);
    const std::map<std::string, Mask> critical{
        {"near", blobs(g, rng, 2, {0, 0, 8}, 3.0, 3.0)},
        {"edge", blobs(g, rng, 2, {-10, 11, 0}, 3.0, 4.0)},
        {"far", blobs(g, rng, 1, {10, -10, -10}, 1.0, 2.0)},
    };
    expectMatchesReference(tumour, zone, critical, 2.5);
  }
}

TEST(ScoreExact, StructureWhoseNearestPartLiesOutsideTheZonesBox) {
  // Zone and tumour in one corner. The structure has a voxel inside their box but far from the
  // zone, and a closer part outside the box: the score must find the closer part.
  const Grid g = centredGrid({40, 12, 12}, {1.0, 1.0, 1.0});
  Mask zone(g, 0), tumour(g, 0), structure(g, 0);
  for (int k = 0; k <= 2; ++k) {
    for (int j = 0; j <= 2; ++j) {
      for (int i = 0; i <= 3; ++i) {
        zone.at(i, j, k) = 1;
      }
      for (int i = 2; i <= 5; ++i) {
        tumour.at(i, j, k) = 1;
      }
    }
  }
  structure.at(6, 3, 3) = 1;    // inside the box (which reaches 6, 3, 3): √(9 + 1 + 1) away
  structure.at(6, 11, 11) = 1;  // outside it
  structure.at(9, 0, 0) = 1;    // outside, 6 mm away: the minimum... unless
  structure.at(5, 0, 11) = 1;   // ...this one, at √(4 + 81) mm, is nearer (it is not)
  const std::map<std::string, Mask> critical{{"s", structure}};
  const Score s = scoreAblation(tumour, zone, critical);
  ASSERT_TRUE(s.structures.at("s").minDistanceMm);
  EXPECT_NEAR(*s.structures.at("s").minDistanceMm, std::sqrt(11.0), kTolMm);
  structure.at(6, 3, 3) = 0;
  const Score far = scoreAblation(tumour, zone, {{"s", structure}});
  EXPECT_NEAR(*far.structures.at("s").minDistanceMm, 6.0, kTolMm);
  expectMatchesReference(tumour, zone, {{"s", structure}}, 5.0);
}

TEST(ScoreExact, SurfaceIsFaceConnected) {
  // A zone with a one-voxel hole: the hole's face neighbours are on the zone's surface, its
  // corner neighbours are not (their nearest surface voxel is √2 away).
  const Grid g = centredGrid({9, 9, 9}, {1.0, 1.0, 1.0});
  Mask zone(g, 1);
  zone.at(4, 4, 4) = 0;
  Mask tumour(g, 0);
  tumour.at(4, 4, 3) = 1;
  EXPECT_EQ(*scoreAblation(tumour, zone).minMarginMm, 0.0);
  tumour.at(4, 4, 3) = 0;
  tumour.at(3, 3, 3) = 1;
  EXPECT_NEAR(*scoreAblation(tumour, zone).minMarginMm, std::sqrt(2.0), kTolMm);
  tumour.at(3, 3, 3) = 0;
  tumour.at(1, 4, 4) = 1;  // one step from the grid's outer layer, which is surface too
  EXPECT_NEAR(*scoreAblation(tumour, zone).minMarginMm, 1.0, kTolMm);
}

TEST(ScoreExact, MarginShellMatchesBruteForce) {
  const Grid g = centredGrid({20, 18, 12}, {0.8, 1.0, 1.6});
  std::mt19937 rng(11);
  const Mask tumour = blobs(g, rng, 3, {2, 0, 0}, 5.0, 3.5);  // touches the grid edge
  for (double marginMm : {1.0, 2.4, 5.0}) {
    const Mask shell = marginShell(tumour, marginMm);
    for (int k = 0; k < g.size.z; ++k) {
      for (int j = 0; j < g.size.y; ++j) {
        for (int i = 0; i < g.size.x; ++i) {
          const bool expected =
              tumour.at(i, j, k) == 0 && phi(tumour, {i, j, k}) <= marginMm + kTolMm;
          ASSERT_EQ(shell.at(i, j, k) != 0, expected)
              << i << "," << j << "," << k << " margin " << marginMm;
        }
      }
    }
  }
}

TEST(ScoreHelpers, LabelMask) {
  const Grid g = centredGrid({4, 3, 2}, {1.0, 1.0, 1.0});
  Volume<std::uint8_t> labels(g, 0);
  labels[3] = 5;
  labels[7] = 5;
  labels[8] = 6;
  const Mask m = labelMask(labels, 5);
  std::size_t n = 0;
  for (std::size_t v = 0; v < m.size(); ++v) {
    n += m[v];
  }
  EXPECT_EQ(n, 2U);
  EXPECT_EQ(m[3], 1);
  EXPECT_EQ(m[8], 0);
}

}  // namespace
}  // namespace ablate

namespace ablate {
namespace {

TEST(ScoreHelpers, AblatedMaskFollowsTheSimulationState) {
  // Soft tissue with a heat-sink column: one ray down the middle ablates soft voxels only.
  const Grid g = testing::centredGrid({9, 9, 20}, {1.0, 1.0, 1.0});
  ClassVolume classes(g, 1);
  for (int k = 0; k < g.size.z; ++k) {
    classes.at(4, 5, k) = 2;
  }
  TissueTable table;
  table.tissues = {
      Tissue{.name = "air"},
      Tissue{.name = "soft", .attenuationPerMm = 0.3, .thresholdJPerMl = 50.0},
      Tissue{.name = "vessel", .attenuationPerMm = 0.3, .thresholdJPerMl = 50.0, .heatSink = true}};
  AblationState state(classes, table);
  const std::vector<Ray> rays{{g.indexToWorld({4.0, 4.5, -0.5}), {0.0, 0.0, 1.0}, 2.0}};
  (void)state.deposit(rays, DepositionSettings{});
  const Mask m = ablatedMask(state);
  std::size_t n = 0;
  for (std::size_t v = 0; v < m.size(); ++v) {
    EXPECT_EQ(m[v] != 0, state.ablated(v)) << v;
    EXPECT_FALSE(m[v] != 0 && classes[v] == 2) << "a heat sink counted as ablated at " << v;
    n += m[v];
  }
  EXPECT_GT(n, 0U);
  EXPECT_EQ(n, state.ablatedCount());
  // And the score of that zone against itself as the tumour: full coverage, zero margin.
  const Score s = scoreAblation(m, m);
  EXPECT_EQ(s.coverage, 1.0);
  EXPECT_EQ(*s.minMarginMm, 0.0);
}

}  // namespace
}  // namespace ablate
