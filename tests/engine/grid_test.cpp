#include "ablate/grid.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "ablate/error.hpp"

using namespace ablate;

namespace {
Grid obliqueGrid() {
  Grid g;
  g.size = {30, 20, 10};
  g.spacingMm = {0.8, 0.9, 2.5};
  g.originMm = {-120.0, 35.5, 7.25};
  const glm::dmat4 r = glm::rotate(glm::dmat4(1.0), 0.4, glm::normalize(glm::dvec3(1, 2, 3)));
  g.direction = glm::dmat3(r);
  return g;
}
}  // namespace

TEST(Grid, IndexWorldRoundTripWithRotatedDirection) {
  const Grid g = obliqueGrid();
  g.validate();
  for (const glm::dvec3 idx :
       {glm::dvec3(0), glm::dvec3(29, 19, 9), glm::dvec3(3.25, -0.5, 7.75)}) {
    const glm::dvec3 w = g.indexToWorld(idx);
    const glm::dvec3 back = g.worldToIndex(w);
    EXPECT_NEAR(glm::length(back - idx), 0.0, 1e-12);
  }
  // One index step along i moves spacing.x mm along the first direction column.
  const glm::dvec3 step = g.indexToWorld({1, 0, 0}) - g.indexToWorld({0, 0, 0});
  EXPECT_NEAR(glm::length(step), 0.8, 1e-12);
  EXPECT_NEAR(glm::length(glm::normalize(step) - g.direction[0]), 0.0, 1e-12);
  EXPECT_EQ(g.indexToWorld({0, 0, 0}), g.originMm);
}

TEST(Grid, LinearIndexAndVolume) {
  const Grid g = obliqueGrid();
  EXPECT_EQ(g.voxelCount(), 6000u);
  EXPECT_EQ(g.linear(2, 3, 4), 2u + 30u * (3u + 20u * 4u));
  EXPECT_EQ(g.indexOf(g.linear(2, 3, 4)), glm::ivec3(2, 3, 4));
  EXPECT_NEAR(g.voxelVolumeMl(), 0.8 * 0.9 * 2.5 * 1e-3, 1e-15);
  EXPECT_DOUBLE_EQ(g.minSpacingMm(), 0.8);
}

TEST(Grid, WorldBoundsCoverVoxelFaces) {
  Grid g;
  g.size = {4, 5, 6};
  g.spacingMm = {2.0, 1.0, 0.5};
  g.originMm = {10.0, 0.0, -1.0};
  const auto [lo, hi] = g.worldBounds();
  EXPECT_EQ(lo, glm::dvec3(9.0, -0.5, -1.25));
  EXPECT_EQ(hi, glm::dvec3(17.0, 4.5, 1.75));
}

TEST(Grid, RejectsBadGeometryNamingTheField) {
  Grid g;
  g.size = {4, 4, 4};
  g.spacingMm = {1.0, 0.0, 1.0};
  try {
    g.validate();
    FAIL() << "zero spacing accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "grid.spacingMm");
  }
  g.spacingMm = {1.0, -2.0, 1.0};
  EXPECT_THROW(g.validate(), InputError);
  g.spacingMm = {1.0, NAN, 1.0};
  EXPECT_THROW(g.validate(), InputError);
  g.spacingMm = glm::dvec3(1.0);
  g.size = {4, 0, 4};
  EXPECT_THROW(g.validate(), InputError);
  g.size = {4, 4, 4};
  g.direction = glm::dmat3(2.0);
  EXPECT_THROW(g.validate(), InputError);
}
