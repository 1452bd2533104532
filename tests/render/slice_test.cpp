// Slice views: window/level grey values and contours at analytic positions.
#include <cmath>

#include <gtest/gtest.h>

#include "ablate/error.hpp"
#include "ablate/slice.hpp"
#include "scenes.hpp"

namespace ablate {
namespace {

using namespace render;
using namespace testscenes;

TEST(SliceMargin, MatchesBruteForceDistance) {
  Scene sc = layeredSphere(25);
  const ClassVolume& cls = sc.state->tissueClass();
  const Grid& g = cls.grid();
  const std::vector<std::uint8_t> m = marginMask(cls, 4, 5.0);
  std::vector<glm::dvec3> tumour;
  for (std::size_t v = 0; v < cls.size(); ++v) {
    if (cls[v] == 4) {
      tumour.push_back(g.indexToWorld(glm::dvec3(g.indexOf(v))));
    }
  }
  ASSERT_FALSE(tumour.empty());
  std::size_t inside = 0;
  for (std::size_t v = 0; v < cls.size(); ++v) {
    const glm::dvec3 p = g.indexToWorld(glm::dvec3(g.indexOf(v)));
    double best = 1e300;
    for (const auto& t : tumour) {
      best = std::min(best, glm::length(p - t));
    }
    const bool expected = best <= 5.0 + 1e-9;
    ASSERT_EQ(m[v] != 0, expected) << "voxel " << v << " at distance " << best;
    inside += expected ? 1 : 0;
  }
  EXPECT_GT(inside, tumour.size());
}

TEST(SliceView, WindowLevelAndContoursThroughTheCentre) {
  Scene sc = layeredSphere();  // 49³, voxel 24 at the origin; core (class 4) r < 5 mm
  const std::vector<std::uint8_t> margin = marginMask(sc.state->tissueClass(), 4, 5.0);
  SliceSettings s;
  s.axis = SliceAxis::Axial;
  s.throughMm = {0.0, 0.0, 0.0};
  s.windowHu = 2000.0;
  s.levelHu = 500.0;
  s.tumourClass = 4;
  const Image img = renderSlice(sc.ct, *sc.state, s, &margin);
  ASSERT_EQ(img.width, 49);
  ASSERT_EQ(img.height, 49);
  EXPECT_NEAR(img.at(24, 24).r, 0.75F, 1e-6F);      // 1000 HU: (1000 − (−500)) / 2000
  EXPECT_NEAR(img.at(24 + 12, 24).r, 0.4F, 1e-6F);  // 300 HU layer
  EXPECT_NEAR(img.at(0, 0).r, 0.0F, 1e-6F);         // air below the window
  // Tumour voxels reach x = 4 mm; the 5 mm margin reaches 9 mm.
  EXPECT_EQ(glm::vec3(img.at(24 + 4, 24)), s.tumourColor);
  EXPECT_EQ(glm::vec3(img.at(24 - 4, 24)), s.tumourColor);
  EXPECT_NE(glm::vec3(img.at(24 + 3, 24)), s.tumourColor);
  EXPECT_EQ(glm::vec3(img.at(24 + 9, 24)), s.marginColor);
  EXPECT_EQ(glm::vec3(img.at(24, 24 - 9)), s.marginColor);
  EXPECT_NE(glm::vec3(img.at(24 + 10, 24)), s.marginColor);

  // After burning a column through the centre, the ablation zone is outlined too.
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 3.0};
  DepositionSettings ds;
  ToolState side;
  side.tipMm = {-30.0, 0.0, 0.0};
  side.orientation = orientationFromDirection({1.0, 0.0, 0.0});
  for (int i = 0; i < 20; ++i) {
    sc.state->deposit(castRays(beam, side, 200.0), ds);
  }
  ASSERT_GT(sc.state->ablatedCount(), 0U);
  s.tumourClass = -1;
  const Image burnt = renderSlice(sc.ct, *sc.state, s, nullptr);
  int outline = 0;
  for (const auto& p : burnt.pixels) {
    outline += glm::vec3(p) == s.ablationColor ? 1 : 0;
  }
  EXPECT_GT(outline, 10);
  EXPECT_EQ(glm::vec3(burnt.at(24 - 19, 24)), s.ablationColor);  // the entry, on the beam axis
}

TEST(SliceView, AxesAndIndexing) {
  Scene sc = hardCubeInSoftCube(20, 8.0, 3.0);
  SliceSettings s;
  s.throughMm = {0.0, 0.0, 100.0};  // beyond the grid: clamped to the last slice
  EXPECT_EQ(sliceIndex(sc.ct.grid(), s), 19);
  s.axis = SliceAxis::Coronal;
  s.throughMm = {0.0, 0.0, 0.0};
  const Image c = renderSlice(sc.ct, *sc.state, s);
  EXPECT_EQ(c.width, 20);
  EXPECT_EQ(c.height, 20);
  s.axis = SliceAxis::Sagittal;
  s.windowHu = -1.0;
  EXPECT_THROW((void)renderSlice(sc.ct, *sc.state, s), InputError);
}

}  // namespace
}  // namespace ablate
