// Focus and context: the cut-away (render.hpp's Cutaway) removes the anatomy where rays are
// inside it, draws the tumour solid and the ablated zone as a pale shell there, and leaves
// every ray that misses it as in a frame without one.
#include <cmath>
#include <cstring>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ablate/cutaway.hpp"
#include "ablate/error.hpp"
#include "ablate/render.hpp"
#include "scenes.hpp"

namespace ablate {
namespace {

using render::Camera;
using render::Cutaway;
using render::CutawayKind;
using render::Image;
using render::RenderSettings;
using render::VolumeRenderer;
using namespace testscenes;

constexpr int kPx = 81;
constexpr double kViewMm = 60.0;  // the orthographic side view's height: 60/81 mm a pixel

// Looking along +y at the layered sphere (n = 49, centre index 24), x to the right, z up.
Camera sideView() {
  return Camera::orthographic({0.0, -200.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, kViewMm);
}

RenderSettings settings(bool shading) {
  RenderSettings s;
  s.widthPx = kPx;
  s.heightPx = kPx;
  s.stepVoxels = 0.5;
  s.shading = shading;
  return s;
}

// The world x (or z) of a pixel column (row: negated) of the side view.
double pixelMm(int i) { return ((double(i) + 0.5) / double(kPx) * 2.0 - 1.0) * 0.5 * kViewMm; }

// A box of ±halfMm around the sphere's centre (1 mm voxels: index = world + 24), the core
// (class 4, r < 5 mm) as the tumour, in a colour no layer has.
render::Overlays focus(CutawayKind kind, double halfMm = 9.0) {
  render::Overlays o;
  o.tumourClass = 4;
  o.cutaway.kind = kind;
  o.cutaway.boxLo = glm::dvec3(24.0 - halfMm);
  o.cutaway.boxHi = glm::dvec3(24.0 + halfMm);
  o.cutaway.pointMm = glm::dvec3(0.0);
  o.cutaway.normal = {0.0, -1.0, 0.0};  // towards the eye
  o.cutaway.tumourColor = {0.1F, 0.8F, 0.8F};
  return o;
}

// Ablates a ball around the centre with an RF needle whose tip sits in the core.
void burnAroundCore(AblationState& st) {
  BeamSpec beam;
  beam.shape = NeedleBeam{6.0};
  beam.rays = 512;
  ToolState tool = toolAbove(3.0);
  DepositionSettings ds;
  for (int i = 0; i < 6; ++i) {
    st.deposit(castRays(beam, tool, 4.0e4), ds);
  }
}

// Bit identity is the point: a float comparison would let -0 equal 0.
bool sameBits(const glm::vec4& a, const glm::vec4& b) {
  return std::memcmp(&a, &b, sizeof a) == 0;  // NOLINT(bugprone-suspicious-memory-comparison)
}

TEST(RenderCutaway, RaysMissingTheBoxGiveTheFrameWithoutOne) {
  Scene sc = layeredSphere();
  burnAroundCore(*sc.state);
  ASSERT_GT(sc.state->ablatedCount(), 100U);
  VolumeRenderer plain(sc.ct, *sc.state, layerTf());
  VolumeRenderer cut(sc.ct, *sc.state, layerTf());
  const Image a = plain.render(sideView(), settings(true));
  const Image b = cut.render(sideView(), settings(true), focus(CutawayKind::Box));
  std::size_t outsideOnTissue = 0, insideDiffering = 0;
  for (int y = 0; y < kPx; ++y) {
    for (int x = 0; x < kPx; ++x) {
      const double u = pixelMm(x), v = -pixelMm(y);
      const bool outside = std::abs(u) > 9.0 + 1.0 || std::abs(v) > 9.0 + 1.0;
      const bool inside = std::abs(u) < 9.0 - 1.0 && std::abs(v) < 9.0 - 1.0;
      if (outside) {
        ASSERT_TRUE(sameBits(a.at(x, y), b.at(x, y))) << "pixel " << x << "," << y;
        outsideOnTissue += a.at(x, y).a > 0.5F ? 1 : 0;
      } else if (inside) {
        insideDiffering += sameBits(a.at(x, y), b.at(x, y)) ? 0 : 1;
      }
    }
  }
  EXPECT_GT(outsideOnTissue, std::size_t(kPx * kPx / 6));  // the anatomy around the cut
  EXPECT_GT(insideDiffering, std::size_t(10 * 10));        // the cut changed what lies inside
}

TEST(RenderCutaway, TumourIsSolidAndTheZoneAPaleShellInsideTheCut) {
  Scene sc = layeredSphere();
  VolumeRenderer r(sc.ct, *sc.state, layerTf());
  const render::Overlays o = focus(CutawayKind::Box);
  const int c = kPx / 2;
  // Before any ablation the centre shows the tumour in its own colour (unshaded: exactly it,
  // times the opacity the solid gathers).
  const glm::vec4 before = r.render(sideView(), settings(false), o).at(c, c);
  ASSERT_GE(before.a, 0.98F);  // solid: the ray stops on it
  EXPECT_NEAR(before.r / before.a, o.cutaway.tumourColor.r, 1e-3F);
  EXPECT_NEAR(before.g / before.a, o.cutaway.tumourColor.g, 1e-3F);
  // Without a tumour class nothing inside the cut is drawn: the ray sees the anatomy behind.
  render::Overlays noTumour = o;
  noTumour.tumourClass = -1;
  const glm::vec4 behind = r.render(sideView(), settings(false), noTumour).at(c, c);
  ASSERT_GT(behind.a, 0.5F);
  EXPECT_GT(glm::length(glm::vec3(behind) / behind.a - o.cutaway.tumourColor), 0.25F);

  burnAroundCore(*sc.state);
  const Image& after = r.render(sideView(), settings(false), o);
  // The zone's shell lies over the tumour: the centre turns paler (red rises towards the pale
  // zone colour) but the tumour still shows through.
  const glm::vec4 centre = after.at(c, c);
  EXPECT_GT(centre.r, before.r + 0.1F);
  EXPECT_GT(centre.g, 0.3F);
  // Beside the tumour, still in the zone, the pixel is the pale zone: near-equal channels.
  int paleSeen = 0;
  for (int x = c + 8; x < c + 14; ++x) {
    const glm::vec4 p = after.at(x, c);
    const glm::vec3 z = o.cutaway.zoneColor;
    if (p.a > 0.2F && std::abs(p.r / p.a - z.r) < 0.05F && std::abs(p.b / p.a - z.b) < 0.05F) {
      ++paleSeen;
    }
  }
  EXPECT_GE(paleSeen, 1);
}

TEST(RenderCutaway, PlaneCutShowsTheTumourAndTheSectionBehindIt) {
  Scene sc = layeredSphere();
  VolumeRenderer r(sc.ct, *sc.state, layerTf());
  const int c = kPx / 2;
  const Image plain = r.render(sideView(), settings(false));
  const Image& cut = r.render(sideView(), settings(false), focus(CutawayKind::Plane));
  const glm::vec4 centre = cut.at(c, c);
  EXPECT_NEAR(centre.g / centre.a, 0.8F, 1e-3F);  // the tumour's colour
  // At x = 12 mm the plane y = 0 cuts the green layer (r in [10, 15)); without the cut the
  // ray stops on the red outer layer.
  const int x12 = int(std::lround((12.0 / (0.5 * kViewMm) + 1.0) * 0.5 * kPx - 0.5));
  EXPECT_GT(plain.at(x12, c).r, 0.5F);
  EXPECT_GT(cut.at(x12, c).g, cut.at(x12, c).r);
}

TEST(RenderCutaway, ThreadsAndIncrementalFramesKeepTheBits) {
  Scene sc = layeredSphere();
  const render::Overlays o = focus(CutawayKind::Box);
  VolumeRenderer inc(sc.ct, *sc.state, layerTf());
  RenderSettings s = settings(true);
  (void)inc.renderIncremental(sideView(), s, o);
  burnAroundCore(*sc.state);
  const Image a = inc.renderIncremental(sideView(), s, o);
  EXPECT_TRUE(inc.lastStats().incremental);
  VolumeRenderer full(sc.ct, *sc.state, layerTf());
  s.threads = 3;
  s.tilePx = 8;
  const Image& b = full.render(sideView(), s, o);
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec4)), 0);
  // Empty-space skipping changes no pixel inside the cut either.
  s.emptySpaceSkipping = false;
  VolumeRenderer noSkip(sc.ct, *sc.state, layerTf());
  const Image& c = noSkip.render(sideView(), s, o);
  EXPECT_EQ(std::memcmp(c.pixels.data(), b.pixels.data(), c.pixels.size() * sizeof(glm::vec4)), 0);
}

// Inside the cut the march skips the cut space (the air in front and the anatomy the cut
// removed) outside the focus box, classifies the samples in it from the focus codes eight at
// a time, and only draws pixels near the box's projection as cut: all of that must give
// the bits of a march that takes every sample. Seen in perspective from an oblique eye, with
// the tumour class, the outline and jitter on, for a box around the zone, a box off to its side
// and a plane.
TEST(RenderCutaway, SkippingInsideTheCutKeepsTheBits) {
  Scene sc = layeredSphere();
  burnAroundCore(*sc.state);
  const Camera cam = Camera::lookAt({70.0, -90.0, 50.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 40.0);
  RenderSettings s = settings(true);
  render::Overlays shifted = focus(CutawayKind::Box, 7.0);
  shifted.cutaway.boxLo += glm::dvec3(5.0, -3.0, 2.0);
  shifted.cutaway.boxHi += glm::dvec3(5.0, -3.0, 2.0);
  for (render::Overlays o : {focus(CutawayKind::Box), shifted, focus(CutawayKind::Plane)}) {
    o.ablationOutline = true;
    s.emptySpaceSkipping = true;
    VolumeRenderer skip(sc.ct, *sc.state, layerTf());
    const Image a = skip.render(cam, s, o);
    const std::uint64_t skipped = skip.lastStats().samples;
    s.emptySpaceSkipping = false;
    VolumeRenderer every(sc.ct, *sc.state, layerTf());
    const Image& b = every.render(cam, s, o);
    ASSERT_EQ(a.pixels.size(), b.pixels.size());
    EXPECT_EQ(std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec4)),
              0)
        << "cut-away kind " << int(o.cutaway.kind);
    EXPECT_EQ(skip.surfaceDepthMm(), every.surfaceDepthMm());
    EXPECT_LT(skipped, every.lastStats().samples);  // the skipping took place
  }
}

// Renders with and without empty-space skipping and counts the pixels whose bits differ.
int pixelsSkippingChanges(const Scene& sc, const Camera& cam, RenderSettings s,
                          const render::Overlays& o) {
  s.emptySpaceSkipping = true;
  VolumeRenderer skip(sc.ct, *sc.state, layerTf());
  const Image a = skip.render(cam, s, o);
  s.emptySpaceSkipping = false;
  VolumeRenderer every(sc.ct, *sc.state, layerTf());
  const Image& b = every.render(cam, s, o);
  EXPECT_EQ(a.pixels.size(), b.pixels.size());
  if (a.pixels.size() != b.pixels.size()) {
    return -1;
  }
  int differ = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    differ += sameBits(a.pixels[i], b.pixels[i]) ? 0 : 1;
  }
  return differ;
}

// The focus march classifies a ray's samples in the focus box eight at a time in fixed point
// and draws from per-voxel codes: it must draw exactly the samples the every-sample march
// draws, with the same colours, at steps that do not divide a voxel, in both compilations of
// the march, and where the focus voxels reach the grid's faces (the code box ends there): the
// grid's corner class (outside the sphere) taken as the tumour fills every face.
TEST(RenderCutaway, FocusRunDrawsWhatEverySampleDrawsAtAnyStepAndAtTheGridFaces) {
  Scene sc = layeredSphere();
  burnAroundCore(*sc.state);
  const Camera cam = Camera::lookAt({70.0, -90.0, 50.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 40.0);
  const int cornerClass = sc.state->tissueClass()[0];
  ASSERT_NE(cornerClass, 4);
  for (const int tumour : {4, cornerClass}) {
    for (const double step : {1.0, 0.37}) {
      for (const bool simd : {true, false}) {
        for (const CutawayKind kind : {CutawayKind::Box, CutawayKind::Plane}) {
          RenderSettings s = settings(true);
          s.stepVoxels = step;
          s.simd = simd;
          render::Overlays o = focus(kind, 30.0);  // the box holds the whole grid
          o.tumourClass = tumour;
          o.ablationOutline = true;
          EXPECT_EQ(pixelsSkippingChanges(sc, cam, s, o), 0)
              << "tumour class " << tumour << ", step " << step << ", simd " << simd
              << ", cut-away kind " << int(kind);
        }
      }
    }
  }
}

// Rays along the y axis through pixel centres on the half-way points between voxels (x and z
// at i + 0.5 in index space): every sample's nearest voxel is decided by rounding there, so
// the focus run hands every lane to the exact classification (its sentinel), and that must
// still draw what the every-sample march draws.
TEST(RenderCutaway, FocusRunClassifiesSamplesBetweenTwoVoxelsExactly) {
  Scene sc = layeredSphere();
  burnAroundCore(*sc.state);
  const int n = 49;  // the sphere's grid: index = world mm + 24
  const Camera cam =
      Camera::orthographic({0.5, -200.0, 0.5}, {0.5, 0.0, 0.5}, {0.0, 0.0, 1.0}, double(n));
  RenderSettings s = settings(true);
  s.widthPx = n;
  s.heightPx = n;
  s.jitter = false;
  s.stepVoxels = 1.0;
  render::Overlays o = focus(CutawayKind::Box, 30.0);
  o.ablationOutline = true;
  EXPECT_EQ(pixelsSkippingChanges(sc, cam, s, o), 0);
}

// The finest step (0.05 voxel) through a focus box as large as the grid: a ray's run holds
// more samples than one fixed-point segment (1024), so the run restarts from the exact
// position, and must still draw what the every-sample march draws.
TEST(RenderCutaway, FocusRunLongerThanASegmentRestartsExactly) {
  Scene sc = layeredSphere();
  burnAroundCore(*sc.state);
  const Camera cam = Camera::lookAt({70.0, -90.0, 50.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 40.0);
  RenderSettings s = settings(true);
  s.widthPx = 16;
  s.heightPx = 16;
  s.stepVoxels = 0.05;  // up to ≈ 1,700 samples across the grid
  render::Overlays o = focus(CutawayKind::Box, 30.0);
  o.tumourClass = sc.state->tissueClass()[0];  // the grid's corner class: the whole grid
  // Nearly clear, so rays run to the grid's far side.
  o.cutaway.tumourAlpha = 1e-4F;
  o.cutaway.zoneAlpha = 1e-4F;
  o.cutaway.zoneShellAlpha = 1e-4F;
  o.ablationOutline = true;
  EXPECT_EQ(pixelsSkippingChanges(sc, cam, s, o), 0);
}

// A cut ray takes its first sample behind the cut before it sets up the brick walk, which
// would skip that sample were its brick empty. Here the box ends in the grid's corner, beyond
// the sphere: behind the cut, the rays with x and z at 40 or more start in the empty brick
// (5, 5, 5) (voxels 39..48 with its halo), where the sample must draw nothing; the others
// start in bricks that hold the sphere's edge.
TEST(RenderCutaway, FirstSampleBehindTheCutInAnEmptyBrickDrawsNothing) {
  Scene sc = layeredSphere();
  burnAroundCore(*sc.state);
  render::Overlays o = focus(CutawayKind::Box);
  o.cutaway.boxLo = {36.0, 10.0, 36.0};
  o.cutaway.boxHi = {46.0, 41.0, 46.0};
  o.ablationOutline = true;
  // World = index − 24: the box's x and z span 12..22 mm.
  const Camera along =
      Camera::orthographic({17.0, -200.0, 17.0}, {17.0, 0.0, 17.0}, {0.0, 0.0, 1.0}, 16.0);
  const Camera oblique =
      Camera::lookAt({40.0, -90.0, 35.0}, {17.0, 5.0, 17.0}, {0.0, 0.0, 1.0}, 20.0);
  for (const Camera& cam : {along, oblique}) {
    for (const bool simd : {true, false}) {
      RenderSettings s = settings(true);
      s.simd = simd;
      EXPECT_EQ(pixelsSkippingChanges(sc, cam, s, o), 0) << "simd " << simd;
    }
  }
}

TEST(RenderCutaway, CutEndFollowsTheBoxAndThePlane) {
  Cutaway box;
  box.kind = CutawayKind::Box;
  box.boxLo = glm::dvec3(10.0);
  box.boxHi = glm::dvec3(20.0);
  const glm::dvec3 o(15.0, 0.0, 15.0), d(0.0, 1.0, 0.0);
  EXPECT_DOUBLE_EQ(render::cutEndMm(box, o, d, o, d), 20.0);  // leaves the box at y = 20
  EXPECT_LT(render::cutEndMm(box, o + glm::dvec3(30.0, 0.0, 0.0), d, o, d), 0.0);  // misses
  Cutaway plane;
  plane.kind = CutawayKind::Plane;
  plane.pointMm = {0.0, 5.0, 0.0};
  plane.normal = {0.0, -1.0, 0.0};
  EXPECT_DOUBLE_EQ(render::cutEndMm(plane, o, d, o, d), 5.0);  // crosses y = 5
  EXPECT_LT(render::cutEndMm(plane, o, d, o + glm::dvec3(0.0, 6.0, 0.0), d), 0.0);  // behind
  EXPECT_TRUE(std::isinf(render::cutEndMm(plane, o, d, o, -d)));  // never leaves the cut
}

TEST(RenderCutaway, BadCutawayNamesTheField) {
  Cutaway c;
  c.kind = CutawayKind::Box;
  c.boxLo = glm::dvec3(5.0);
  c.boxHi = glm::dvec3(5.0, 9.0, 9.0);
  try {
    c.validate("cutaway");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "cutaway.box");
  }
  c.kind = CutawayKind::Plane;
  c.normal = {0.0, 0.0, 2.0};
  EXPECT_THROW(c.validate(), InputError);
  c.normal = {0.0, 0.0, 1.0};
  c.tumourAlpha = 1.5F;
  EXPECT_THROW(c.validate(), InputError);
}

}  // namespace
}  // namespace ablate
