// The margin map: each surface voxel's margin against a brute-force φ_A, and the map's
// colours at sample surface points against the brute-force class.
#include <gtest/gtest.h>

#include "ablate/margin_map.hpp"
#include "scoring_support.hpp"

namespace ablate {
namespace {

using namespace ablate::testing;

struct Case {
  Grid g = centredGrid({33, 33, 33}, {1.0, 1.0, 1.0});
  Mask tumour = sphereMask(g, {0.0, 0.0, 0.0}, 6.0);
  // A zone shifted towards +x: the −x side of the tumour survives, the +x side has a wide
  // margin and a band between them is covered with less than 5 mm.
  Mask zone = sphereMask(g, {5.0, 0.0, 0.0}, 9.0);
};

TEST(MarginMap, SurfaceMarginsMatchBruteForce) {
  const Case c;
  const Score s = scoreAblation(c.tumour, c.zone);
  std::size_t n = 0;
  for (int k = 0; k < c.g.size.z; ++k)
    for (int j = 0; j < c.g.size.y; ++j)
      for (int i = 0; i < c.g.size.x; ++i)
        n += surface(c.tumour, i, j, k) ? 1 : 0;
  ASSERT_EQ(s.surfaceMargins.size(), n);
  bool neg = false, mid = false, high = false;
  for (const SurfaceMargin& sm : s.surfaceMargins) {
    ASSERT_TRUE(surface(c.tumour, sm.voxel.x, sm.voxel.y, sm.voxel.z));
    const double m = -phi(c.zone, sm.voxel);
    EXPECT_NEAR(sm.marginMm, m, 1e-4) << sm.voxel.x << "," << sm.voxel.y << "," << sm.voxel.z;
    EXPECT_NEAR(glm::length(sm.normal), 1.0, 1e-12);
    neg |= m < 0.0;
    mid |= m >= 0.0 && m < 5.0;
    high |= m >= 5.0;
  }
  EXPECT_TRUE(neg && mid && high);  // the case exercises all three classes
}

TEST(MarginMap, ColoursAtSurfacePointsFollowTheBruteForceMargin) {
  const Case c;
  const Score s = scoreAblation(c.tumour, c.zone);
  render::MarginMapSettings ms;
  ms.viewDir = {0.0, 0.0, 1.0};  // look along +z: the first view sees the −z hemisphere
  ms.up = {0.0, -1.0, 0.0};
  const render::MarginMap map = render::renderMarginMap(c.g, s.surfaceMargins, ms);
  int checked = 0;
  for (const SurfaceMargin& sm : s.surfaceMargins) {
    for (int view = 0; view < 2; ++view) {
      const glm::dvec3 fwd = map.views[view].forward;
      // Voxels that face the view squarely (so no other surface voxel lies in front), away
      // from a class edge (neighbouring discs of another class may overlap there).
      if (-glm::dot(sm.normal, fwd) < 0.95) {
        continue;
      }
      const double m = -phi(c.zone, sm.voxel);
      if (std::abs(m) < 1.0 || std::abs(m - 5.0) < 1.0) {
        continue;
      }
      const glm::dvec2 px = map.pixelOf(view, c.g.indexToWorld(glm::dvec3(sm.voxel)));
      const glm::vec4 got = map.image.at(int(std::lround(px.x)), int(std::lround(px.y)));
      const glm::vec3 want = render::marginColor(m, ms);
      // Shading scales the colour: compare its direction (hue), not its brightness.
      const glm::vec3 g3 = glm::normalize(glm::vec3(got));
      EXPECT_GT(glm::dot(g3, glm::normalize(want)), 0.999F) << "margin " << m;
      ++checked;
    }
  }
  EXPECT_GT(checked, 4);
}

TEST(MarginMap, WithoutAZoneEverythingIsResidual) {
  const Case c;
  const Score s = scoreAblation(c.tumour, Mask(c.g, 0));
  ASSERT_FALSE(s.surfaceMargins.empty());
  render::MarginMapSettings ms;
  for (const SurfaceMargin& sm : s.surfaceMargins) {
    EXPECT_EQ(render::marginColor(sm.marginMm, ms), ms.belowZeroColor);
  }
  const render::MarginMap map = render::renderMarginMap(c.g, s.surfaceMargins, ms);
  bool sawResidual = false;
  for (const render::SliceLabel& l : map.labels) {
    sawResidual |= l.text == "100.0 % of the surface";
  }
  EXPECT_TRUE(sawResidual);
}

}  // namespace
}  // namespace ablate
