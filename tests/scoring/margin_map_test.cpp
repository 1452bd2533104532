// The margin map: each surface voxel's margin against a brute-force φ_A, and the map's
// colours at sample surface points against the brute-force class.
#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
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

// The surface is drawn smooth, not as the voxels' steps or one disc a voxel: inside the
// silhouette, neighbouring pixels of one class differ little in brightness, and the outline of
// a sphere is round.
TEST(MarginMap, ASphereIsDrawnSmoothAndRound) {
  const Case c;
  const Score s = scoreAblation(c.tumour, Mask(c.g, 0));  // one class: everything residual
  render::MarginMapSettings ms;
  const render::MarginMap map = render::renderMarginMap(c.g, s.surfaceMargins, ms);
  const render::Image& im = map.image;
  const glm::vec3 bg = ms.backgroundColor;
  const auto inside = [&](int x, int y) {
    const glm::vec4 p = im.at(x, y);
    return glm::length(glm::vec3(p) - bg) > 1e-3F;
  };
  const auto lum = [&](int x, int y) { return glm::length(glm::vec3(im.at(x, y))); };
  const glm::dvec2 centre = map.pixelOf(0, c.g.indexToWorld(glm::dvec3(16.0)));
  const double radiusPx = 6.5 * map.scalePxPerMm;  // the sphere's boundary lies near 6.5 mm
  float worst = 0.0F;
  int pixels = 0;
  for (int y = 1; y < ms.heightPx - 1; ++y) {
    for (int x = 1; x < ms.widthPx / 2 - 1; ++x) {
      // Inside 0.8 of the radius: nearer the rim, the facing falls steeply from pixel to pixel.
      if (glm::length(glm::dvec2(x, y) - centre) > 0.8 * radiusPx || !inside(x, y) ||
          !inside(x + 1, y) || !inside(x, y + 1)) {
        continue;
      }
      ++pixels;
      worst = std::max({worst, std::abs(lum(x + 1, y) - lum(x, y)),
                        std::abs(lum(x, y + 1) - lum(x, y))});
    }
  }
  EXPECT_GT(pixels, 10000);
  // (one disc a voxel: 0.25; this surface: 0.03)
  EXPECT_LT(worst, 0.06F) << "a step in brightness between neighbouring pixels";
  // Round: the silhouette's radius from the view's centre, along 16 directions.
  double rMin = 1e9, rMax = 0.0;
  for (int d = 0; d < 16; ++d) {
    const double a = 2.0 * 3.14159265358979 * d / 16.0;
    double r = 0.0;
    while (inside(int(std::lround(centre.x + (r + 0.5) * std::cos(a))),
                  int(std::lround(centre.y + (r + 0.5) * std::sin(a))))) {
      r += 0.5;
    }
    rMin = std::min(rMin, r);
    rMax = std::max(rMax, r);
  }
  EXPECT_GT(rMin, 50.0);
  EXPECT_LE((rMax - rMin) / map.scalePxPerMm, 0.5);  // discs: 0.67 mm; this surface: 0.38 mm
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
