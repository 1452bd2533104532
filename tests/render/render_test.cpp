// Renderer tests: the paper's figures as assertions, cameras against analytic silhouettes,
// incremental and multi-threaded frames against full single-threaded ones.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include <gtest/gtest.h>

#include "ablate/error.hpp"
#include "ablate/render.hpp"
#include "scenes.hpp"

namespace ablate {
namespace {

using render::Camera;
using render::Image;
using render::RenderSettings;
using render::TransferFunction;
using render::VolumeRenderer;
using namespace testscenes;

RenderSettings smallSettings(int px, bool shading = true) {
  RenderSettings s;
  s.widthPx = px;
  s.heightPx = px;
  s.shading = shading;
  s.stepVoxels = 0.5;
  return s;
}

void burn(AblationState& st, const BeamSpec& beam, const ToolState& tool, double energyJ,
          int steps = 1) {
  DepositionSettings ds;
  for (int i = 0; i < steps; ++i) {
    st.deposit(castRays(beam, tool, energyJ), ds);
  }
}

// Whether `inc` (an incremental frame) equals, bit for bit, a full frame of the same state
// rendered by a fresh renderer.
::testing::AssertionResult matchesFullRender(const Image& inc, const HuVolume& ct,
                                             const AblationState& st, const TransferFunction& tf,
                                             const Camera& cam, const RenderSettings& s,
                                             const render::Overlays& o = {}) {
  VolumeRenderer full(ct, st, tf);
  const Image& b = full.render(cam, s, o);
  if (inc.pixels.size() != b.pixels.size()) {
    return ::testing::AssertionFailure()
           << inc.pixels.size() << " pixels against a full frame's " << b.pixels.size();
  }
  if (std::memcmp(inc.pixels.data(), b.pixels.data(), b.pixels.size() * sizeof(glm::vec4)) != 0) {
    return ::testing::AssertionFailure() << "differs from a full frame";
  }
  return ::testing::AssertionSuccess();
}

// Index of the layer colour nearest to the pixel's colour (chromaticity), -1 if transparent.
int layerOf(const glm::vec4& px) {
  if (px.a < 0.5F) {
    return -1;
  }
  const glm::vec3 c = glm::vec3(px) / px.a;
  const glm::vec3 ref[4] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  int best = -1;
  float bestD = 0.15F;  // a blend of two layers counts as neither
  for (int l = 0; l < 4; ++l) {
    const float d = glm::length(c - ref[l]);
    if (d < bestD) {
      bestD = d;
      best = l;
    }
  }
  return best;
}

// Fig. 6/9a: the pixel at the hole's centre takes the colour of each inner layer in turn.
TEST(RenderFigures, LayeredSphereShowsEachLayerInTurn) {
  Scene sc = layeredSphere();
  VolumeRenderer r(sc.ct, *sc.state, layerTf());
  const RenderSettings s = smallSettings(65, false);
  const Camera cam = topView(50.0);
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 4.0};
  const ToolState tool = toolAbove(30.0);
  const std::size_t nRays = castRays(beam, tool, 1.0).size();
  std::vector<int> seen;
  for (int step = 0; step < 80; ++step) {
    const Image& img = r.render(cam, s);
    const int l = layerOf(img.at(32, 32));
    if (l >= 0 && (seen.empty() || seen.back() != l)) {
      seen.push_back(l);
    }
    if (l == -1 && img.at(32, 32).a < 0.01F) {
      break;  // burnt through
    }
    burn(*sc.state, beam, tool, 1.5 * double(nRays));
  }
  ASSERT_FALSE(seen.empty());
  // Outer layer first, then each inner one in order down to the core; as the hole goes on
  // through the far half the same layers return in reverse until the beam is through.
  EXPECT_EQ(seen, (std::vector<int>{0, 1, 2, 3, 2, 1, 0}))
      << "layers seen in order: " << ::testing::PrintToString(seen);
}

// Fig. 9b: a hard inner cube of near-zero absorption stays while the soft outer cube goes.
TEST(RenderFigures, HardInnerCubeStaysSoftOuterCubeIsRemoved) {
  Scene sc = hardCubeInSoftCube();
  TransferFunction tf = layerTf();
  tf.colorOverHu = {{40.0, {1, 0, 0}}, {1000.0, {1, 1, 1}}};
  VolumeRenderer r(sc.ct, *sc.state, tf);
  const RenderSettings s = smallSettings(64, false);
  const Camera cam = topView(48.0);  // 0.75 mm per pixel
  const Image before = r.render(cam, s);
  // (32, 32) looks at the inner cube's face, (32 + 16, 32) at 12 mm: outer cube only.
  ASSERT_GT(before.at(48, 32).a, 0.99F);
  EXPECT_NEAR(before.at(48, 32).r, 1.0F, 1e-3F);
  EXPECT_NEAR(before.at(48, 32).g, 0.0F, 1e-3F);

  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Square, 24.0};
  beam.raySpacingMm = 0.5;
  const ToolState tool = toolAbove(30.0);
  const std::size_t nRays = castRays(beam, tool, 1.0).size();
  burn(*sc.state, beam, tool, 4.0 * double(nRays), 12);

  std::size_t soft = 0, softAblated = 0, hardAblated = 0;
  for (std::size_t v = 0; v < sc.state->tissueClass().size(); ++v) {
    const auto c = sc.state->tissueClass()[v];
    if (c == 1) {
      ++soft;
      softAblated += sc.state->ablated(v) ? 1 : 0;
    }
    if (c == 2) {
      hardAblated += sc.state->ablated(v) ? 1 : 0;
    }
  }
  EXPECT_GT(double(softAblated), 0.97 * double(soft));
  EXPECT_EQ(hardAblated, 0U);
  const Image& after = r.render(cam, s);
  EXPECT_LT(after.at(48, 32).a, 0.05F) << "soft outer cube should be gone";
  ASSERT_GT(after.at(32, 32).a, 0.99F) << "hard inner cube should stay";
  // The hard cube's white, blended at its face with the HU of the removed soft voxels
  // (post-classified colour at the iso-density); the soft cube's colour has no green.
  EXPECT_GT(after.at(32, 32).g, 0.4F);
}

// Mean squared difference of neighbouring surface normals within `radiusPx` of the centre.
double normalRoughness(const VolumeRenderer& r, int w, int h, double radiusPx) {
  const auto& n = r.surfaceNormals();
  double sum = 0.0;
  int count = 0;
  for (int y = 0; y + 1 < h; ++y) {
    for (int x = 0; x + 1 < w; ++x) {
      if (std::hypot(x - 0.5 * (w - 1), y - 0.5 * (h - 1)) > radiusPx) {
        continue;
      }
      const glm::vec3 a = n[std::size_t(y) * std::size_t(w) + std::size_t(x)];
      const glm::vec3 b = n[std::size_t(y) * std::size_t(w) + std::size_t(x) + 1];
      const glm::vec3 c = n[std::size_t(y + 1) * std::size_t(w) + std::size_t(x)];
      if (glm::length(a) < 0.5F || glm::length(b) < 0.5F || glm::length(c) < 0.5F) {
        continue;
      }
      sum += double(glm::dot(a - b, a - b) + glm::dot(a - c, a - c));
      ++count;
    }
  }
  return count > 0 ? sum / count : 1e9;
}

// Fig. 5: the smooth energy volume gives smoother surface normals than binary voxel peeling.
TEST(RenderFigures, EnergyVolumeIsSmootherThanBinaryPeeling) {
  Scene sc = softBlock();
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 10.0};
  beam.profile = Profile::Gaussian;
  beam.sigmaMm = 5.0;
  beam.raySpacingMm = 0.5;
  const ToolState tool = toolAbove(40.0);
  const std::size_t nRays = castRays(beam, tool, 1.0).size();
  burn(*sc.state, beam, tool, 0.5 * double(nRays), 6);
  ASSERT_GT(sc.state->ablatedCount(), 200U);

  RenderSettings s = smallSettings(96);
  const Camera cam = Camera::lookAt({0.0, -40.0, 80.0}, {0.0, 0.0, 10.0}, {0.0, 1.0, 0.0}, 40.0);
  VolumeRenderer energy(sc.ct, *sc.state, layerTf());
  energy.render(cam, s);
  s.opacitySource = render::OpacitySource::BinaryPeel;
  VolumeRenderer binary(sc.ct, *sc.state, layerTf());
  binary.render(cam, s);
  const double re = normalRoughness(energy, 96, 96, 30.0);
  const double rb = normalRoughness(binary, 96, 96, 30.0);
  RecordProperty("roughness_energy", std::to_string(re));
  RecordProperty("roughness_binary", std::to_string(rb));
  EXPECT_LT(re, 0.7 * rb) << "energy " << re << " vs binary " << rb;
}

// Paper §6: on a hard, low-absorption surface bared by ablation the energy profile is a step;
// mixing in V_O's smooth gradient brings the normals closer to the true sphere normals.
TEST(RenderFigures, GradientMixRestoresHardSurfaceNormals) {
  const double radiusMm = 9.0;
  Scene sc = softBlock(49, radiusMm);
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Square, 24.0};
  beam.raySpacingMm = 0.5;
  const ToolState tool = toolAbove(40.0);
  const std::size_t nRays = castRays(beam, tool, 1.0).size();
  burn(*sc.state, beam, tool, 6.0 * double(nRays), 10);

  RenderSettings s = smallSettings(64);
  const Camera cam = topView(32.0);  // 0.5 mm per pixel
  VolumeRenderer plain(sc.ct, *sc.state, layerTf());
  plain.render(cam, s);
  s.gradientMix = true;
  VolumeRenderer mixed(sc.ct, *sc.state, layerTf());
  mixed.render(cam, s);
  // True outward normal of the sphere seen from above at pixel (x, y).
  const auto error = [&](const VolumeRenderer& r) {
    double sum = 0.0;
    int count = 0;
    for (int y = 0; y < 64; ++y) {
      for (int x = 0; x < 64; ++x) {
        const double wx = (x + 0.5) / 64.0 * 32.0 - 16.0;
        const double wy = 16.0 - (y + 0.5) / 64.0 * 32.0;
        const double rr = wx * wx + wy * wy;
        if (rr > 0.64 * radiusMm * radiusMm) {
          continue;
        }
        const glm::dvec3 truth(wx / radiusMm, wy / radiusMm,
                               std::sqrt(1.0 - rr / (radiusMm * radiusMm)));
        const glm::vec3 nrm = r.surfaceNormals()[std::size_t(y) * 64 + std::size_t(x)];
        if (glm::length(nrm) < 0.5F) {
          return 1e9;
        }
        sum += glm::length(glm::dvec3(nrm) - truth);
        ++count;
      }
    }
    return sum / count;
  };
  const double ePlain = error(plain);
  const double eMixed = error(mixed);
  EXPECT_LT(eMixed, 0.8 * ePlain) << "mixed " << eMixed << " vs energy only " << ePlain;
  EXPECT_LT(eMixed, 0.15);
}

// Charring: partly heated tissue renders darker with charring on, the same with it off.
TEST(RenderFeatures, CharringDarkensTissueNearItsThreshold) {
  Scene sc = softBlock();
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 8.0};
  const ToolState tool = toolAbove(40.0);
  const std::size_t nRays = castRays(beam, tool, 1.0).size();
  burn(*sc.state, beam, tool, 1.6 * double(nRays));  // close to, not at, the threshold
  const double topFill = sc.state->fill(sc.ct.grid().linear(24, 24, 44));  // surface, beam axis
  ASSERT_GT(topFill, 0.75);
  ASSERT_LT(topFill, 1.0);
  RenderSettings s = smallSettings(32, false);
  VolumeRenderer r(sc.ct, *sc.state, layerTf());
  const glm::vec4 plain = r.render(topView(48.0), s).at(16, 16);
  const glm::vec4 plainRim = r.render(topView(48.0), s).at(5, 5);
  s.charring = true;
  const glm::vec4 charred = r.render(topView(48.0), s).at(16, 16);
  const glm::vec4 rim = r.render(topView(48.0), s).at(5, 5);  // outside the beam: unheated
  EXPECT_LT(charred.r, 0.8F * plain.r);
  EXPECT_NEAR(rim.r, plainRim.r, 1e-6F);
}

// Orthographic: a sphere of radius R covers π R² / (mm per pixel)² pixels.
TEST(RenderCamera, OrthographicSilhouetteMatchesSphereArea) {
  Scene sc = layeredSphere();
  VolumeRenderer r(sc.ct, *sc.state, layerTf());
  const Image& img = r.render(topView(60.0), smallSettings(120, false));  // 0.5 mm per px
  int covered = 0;
  for (const auto& p : img.pixels) {
    covered += p.a > 0.5F ? 1 : 0;
  }
  const double mmPerPx = 0.5;
  // Voxel centres inside r < 20 mm; the density 0.4 iso-line sits about half a voxel out.
  const double expected = 3.14159265358979 * std::pow(20.0 / mmPerPx, 2.0);
  EXPECT_NEAR(double(covered), expected, 0.06 * expected);
}

// Perspective: the silhouette radius is tan(asin(R/D)) / tan(fov/2) half-heights.
TEST(RenderCamera, PerspectiveSilhouetteMatchesSphereRadius) {
  Scene sc = layeredSphere();
  VolumeRenderer r(sc.ct, *sc.state, layerTf());
  const double dist = 80.0, fov = 40.0;
  const Camera cam = Camera::lookAt({0.0, 0.0, dist}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, fov);
  const Image& img = r.render(cam, smallSettings(128, false));
  int covered = 0;
  for (int x = 64; x < 128; ++x) {
    covered += img.at(x, 64).a > 0.5F ? 1 : 0;
  }
  const double rPx =
      std::tan(std::asin(20.0 / dist)) / std::tan(fov * 3.14159265358979 / 360.0) * 64.0;
  EXPECT_NEAR(double(covered), rPx, 0.06 * rPx);
}

// Images are bit-identical for any thread count and tile size.
TEST(RenderDeterminism, ThreadCountAndTilingDoNotChangeTheImage) {
  Scene sc = layeredSphere();
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 6.0};
  const ToolState tool = toolAbove(30.0);
  burn(*sc.state, beam, tool, 300.0, 4);
  VolumeRenderer r(sc.ct, *sc.state, TransferFunction::semiTransparent());
  RenderSettings s = smallSettings(80);
  s.charring = true;
  s.gradientMix = true;
  const Camera cam = Camera::lookAt({30.0, -50.0, 60.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 45.0);
  const std::vector<glm::vec4> one = r.render(cam, s).pixels;
  for (int threads : {2, 3, 4}) {
    s.threads = threads;
    s.tilePx = threads == 3 ? 8 : 16;
    const std::vector<glm::vec4>& many = r.render(cam, s).pixels;
    ASSERT_EQ(many.size(), one.size());
    EXPECT_EQ(std::memcmp(many.data(), one.data(), one.size() * sizeof(glm::vec4)), 0)
        << threads << " threads";
  }
  s.emptySpaceSkipping = false;  // skipping only skips samples of zero opacity
  const std::vector<glm::vec4>& noSkip = r.render(cam, s).pixels;
  EXPECT_EQ(std::memcmp(noSkip.data(), one.data(), one.size() * sizeof(glm::vec4)), 0);
}

// The AVX2 build of the ray march takes the same samples as the portable one; colours may
// differ only in their last bits (about 3e-5 here).
TEST(RenderDeterminism, VectorAndPortableMarchAgree) {
  Scene sc = layeredSphere();
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 6.0};
  burn(*sc.state, beam, toolAbove(30.0), 300.0, 4);
  VolumeRenderer r(sc.ct, *sc.state, TransferFunction::semiTransparent());
  RenderSettings s = smallSettings(80);
  s.charring = true;
  s.gradientMix = true;
  const Camera cam = Camera::lookAt({30.0, -50.0, 60.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 45.0);
  s.simd = false;
  const std::vector<glm::vec4> portable = r.render(cam, s).pixels;
  const std::uint64_t portableSamples = r.lastStats().samples;
  s.simd = true;
  const std::vector<glm::vec4>& vec = r.render(cam, s).pixels;
  EXPECT_EQ(r.lastStats().samples, portableSamples);
  ASSERT_EQ(vec.size(), portable.size());
  float maxDiff = 0.0F;
  for (std::size_t i = 0; i < vec.size(); ++i) {
    for (int c = 0; c < 4; ++c) {
      maxDiff = std::max(maxDiff, std::abs(vec[i][c] - portable[i][c]));
    }
  }
  EXPECT_LT(maxDiff, 1.0F / 255.0F);
}

// An incremental frame after a local ablation step equals a full frame and re-renders less.
TEST(RenderIncremental, MatchesFullRenderAfterLocalStep) {
  Scene sc = softBlock(65);
  const Camera cam = Camera::lookAt({20.0, -60.0, 90.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 45.0);
  RenderSettings s = smallSettings(192);
  s.charring = true;
  render::Overlays o;
  o.ablationOutline = true;
  VolumeRenderer inc(sc.ct, *sc.state, TransferFunction::opaqueSurface());
  inc.render(cam, s, o);
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 3.0};
  const ToolState tool = toolAbove(40.0, 5.0, -5.0);
  for (int step = 0; step < 4; ++step) {
    burn(*sc.state, beam, tool, 60.0);
    const Image& a = inc.renderIncremental(cam, s, o);
    EXPECT_TRUE(inc.lastStats().incremental);
    EXPECT_LT(inc.lastStats().tilesRendered * 3, inc.lastStats().tilesTotal);
    EXPECT_GT(inc.lastStats().tilesRendered, 0U);
    EXPECT_TRUE(
        matchesFullRender(a, sc.ct, *sc.state, TransferFunction::opaqueSurface(), cam, s, o))
        << "step " << step;
  }
  EXPECT_GT(sc.state->ablatedCount(), 0U);
  // A changed camera falls back to a full frame.
  const Camera moved = Camera::lookAt({25.0, -60.0, 90.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 45.0);
  inc.renderIncremental(moved, s, o);
  EXPECT_FALSE(inc.lastStats().incremental);
  // So does a changed transfer function.
  inc.renderIncremental(moved, s, o);
  EXPECT_TRUE(inc.lastStats().incremental);
  inc.setTransferFunction(TransferFunction::semiTransparent());
  inc.renderIncremental(moved, s, o);
  EXPECT_FALSE(inc.lastStats().incremental);
}

// A changed box with a corner behind a perspective eye cannot be projected: the incremental
// frame then re-renders every tile, and still equals a full frame. The eye sits inside the
// block, below the burn, looking away from it.
TEST(RenderIncremental, BoxBehindTheEyeReRendersEverything) {
  Scene sc = softBlock(65);
  const Camera cam = Camera::lookAt({5.0, -5.0, 10.0}, {5.0, -5.0, -20.0}, {0.0, 1.0, 0.0}, 60.0);
  RenderSettings s = smallSettings(96);
  VolumeRenderer inc(sc.ct, *sc.state, TransferFunction::semiTransparent());
  inc.render(cam, s);
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 3.0};
  for (int step = 0; step < 2; ++step) {
    burn(*sc.state, beam, toolAbove(40.0, 5.0, -5.0), 60.0);
    const Image& a = inc.renderIncremental(cam, s);
    EXPECT_TRUE(inc.lastStats().incremental);
    EXPECT_EQ(inc.lastStats().tilesRendered, inc.lastStats().tilesTotal) << "step " << step;
    EXPECT_TRUE(matchesFullRender(a, sc.ct, *sc.state, TransferFunction::semiTransparent(), cam, s))
        << "step " << step;
  }
  EXPECT_GT(sc.state->ablatedCount(), 0U);
}

// Incremental frames stay equal to full ones (bit for bit, full frames single-threaded) with
// both energy precisions, a tool overlay that moves between frames, and opacity sources
// switched under an existing energy snapshot; after the first update only voxels whose
// energy changed are re-derived.
TEST(RenderIncremental, MatchesFullRenderWithMovingToolAndSourceSwitch) {
  for (const EnergyPrecision precision : {EnergyPrecision::Float, EnergyPrecision::Double}) {
    Scene sc = softBlock(49);
    AblationState st(sc.state->tissueClass(), sc.state->tissues(), precision);
    const Camera cam = Camera::lookAt({-30.0, -70.0, 80.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 40.0);
    RenderSettings s = smallSettings(160);
    s.threads = 2;
    s.tilePx = 8;
    render::Overlays o;
    o.ablationOutline = true;
    VolumeRenderer inc(sc.ct, st, TransferFunction::opaqueSurface());
    inc.render(cam, s, o);
    BeamSpec beam;
    beam.shape = ParallelBeam{ApertureShape::Disk, 4.0};
    const ToolState tool = toolAbove(35.0, -4.0, 3.0);
    for (int step = 0; step < 7; ++step) {
      burn(st, beam, tool, 40.0);
      s.opacitySource =
          step >= 3 && step < 5 ? render::OpacitySource::BinaryPeel : render::OpacitySource::Energy;
      o.tool = toolAbove(35.0 + 2.0 * step, -4.0 + double(step), 3.0);
      const Image& a = inc.renderIncremental(cam, s, o);
      const bool switched = step == 3 || step == 5;
      EXPECT_EQ(inc.lastStats().incremental, !switched) << "step " << step;
      if (step == 2 || step == 4 || step == 6) {
        EXPECT_GT(inc.lastStats().voxelsDerived, 0U) << "step " << step;
        EXPECT_LT(inc.lastStats().voxelsDerived * 2, inc.lastStats().bricksUpdated * 512U)
            << "step " << step;
      }
      RenderSettings one = s;
      one.threads = 1;
      one.tilePx = 16;
      EXPECT_TRUE(matchesFullRender(a, sc.ct, st, TransferFunction::opaqueSurface(), cam, one, o))
          << "step " << step << (precision == EnergyPrecision::Double ? " double" : " float");
    }
    EXPECT_GT(st.ablatedCount(), 0U);
  }
}

// Changes behind an opaque surface re-render no pixel: every ray in front of them stopped
// before reaching them. The frame still equals a full one.
TEST(RenderIncremental, ChangesHiddenBehindASurfaceReRenderNothing) {
  Scene sc = softBlock(49);
  // From the front (−y), below the block's top: rays stop on the front face (y = −20 mm).
  const Camera cam = Camera::lookAt({0.0, -150.0, -30.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 30.0);
  RenderSettings s = smallSettings(128);
  s.threads = 2;
  VolumeRenderer inc(sc.ct, *sc.state, TransferFunction::opaqueSurface());
  inc.render(cam, s);
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 3.0};
  for (int step = 0; step < 3; ++step) {
    burn(*sc.state, beam, toolAbove(40.0, 0.0, 4.0), 60.0);  // a column 16 mm behind the face
    const Image& a = inc.renderIncremental(cam, s);
    EXPECT_TRUE(inc.lastStats().incremental);
    EXPECT_GT(inc.lastStats().bricksChanged, 0U);
    EXPECT_EQ(inc.lastStats().pixelsRendered, 0U) << "step " << step;
    EXPECT_TRUE(matchesFullRender(a, sc.ct, *sc.state, TransferFunction::opaqueSurface(), cam, s))
        << "step " << step;
  }
  EXPECT_GT(sc.state->ablatedCount(), 0U);
}

// roundHalfAway is std::lround for the products deriveVoxel rounds (0..255): integers, halves
// and their neighbours one ulp away, and a dense deterministic sweep.
TEST(RenderDerived, RoundHalfAwayRoundsLikeLround) {
  std::vector<double> xs;
  for (int k = -600; k <= 600; ++k) {
    const double x = 0.5 * double(k);
    xs.push_back(x);
    xs.push_back(std::nextafter(x, -1e9));
    xs.push_back(std::nextafter(x, 1e9));
  }
  for (int k = 0; k <= 1000000; ++k) {
    xs.push_back(300.0 * double(k) / 1000000.0 - 20.0);
  }
  xs.push_back(0.49999999999999994);
  xs.push_back(-0.49999999999999994);
  xs.push_back(4503599627370495.5);  // the largest half below 2^52
  for (double x : xs) {
    ASSERT_EQ(render::roundHalfAway(x), std::lround(x)) << std::hexfloat << x;
  }
}

// deriveVoxel against its formula, with AblationState::fill and std::lround, on a partly
// burnt block (air, fill between 0 and 1, ablated voxels) for several baseline bytes.
TEST(RenderDerived, DeriveVoxelMatchesItsFormula) {
  Scene sc = softBlock(33);
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 6.0};
  burn(*sc.state, beam, toolAbove(30.0), 400.0, 3);
  const AblationState& st = *sc.state;
  std::size_t partial = 0, ablated = 0;
  for (std::size_t v = 0; v < st.tissueClass().size(); ++v) {
    const double f = st.fill(v);
    partial += f > 0.0 && f < 1.0 ? 1 : 0;
    ablated += st.ablated(v) ? 1 : 0;
    for (int base : {0, 1, 77, 128, 254, 255}) {
      const render::DerivedVoxel d = render::deriveVoxel(st, v, std::uint8_t(base));
      const auto density = std::uint8_t(std::lround(double(base) * (1.0 - f)));
      const std::uint8_t fill =
          st.ablated(v)
              ? 255
              : (st.thresholdJ(v) > 0.0 ? std::uint8_t(1 + std::min(253L, std::lround(f * 253.0)))
                                        : 0);
      ASSERT_EQ(d.density, density) << "voxel " << v << " base " << base;
      ASSERT_EQ(d.fill, fill) << "voxel " << v << " base " << base;
    }
  }
  EXPECT_GT(partial, 100U);
  EXPECT_GT(ablated, 0U);
}

TEST(RenderOverlays, TumourTintAndToolAreDrawn) {
  Scene sc = layeredSphere();
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 6.0};
  const ToolState tool = toolAbove(30.0);
  VolumeRenderer r(sc.ct, *sc.state, layerTf());
  const RenderSettings s = smallSettings(65, false);
  render::Overlays o;
  o.tumourClass = 4;  // the core
  // Burn down to the core, then the core shows tinted green-white.
  const std::size_t nRays = castRays(beam, tool, 1.0).size();
  int guard = 0;
  while (layerOf(r.render(topView(50.0), s).at(32, 32)) != 3 && guard++ < 80) {
    burn(*sc.state, beam, tool, 1.5 * double(nRays));
  }
  ASSERT_EQ(layerOf(r.render(topView(50.0), s).at(32, 32)), 3);
  const glm::vec4 tinted = r.render(topView(50.0), s, o).at(32, 32);
  EXPECT_LT(tinted.b, 0.8F);  // white mixed towards the tint (0.2, 0.9, 0.2)
  EXPECT_GT(tinted.g, tinted.b + 0.2F);
  // The tool seen from above is a point at the centre; from the side it is a line.
  render::Overlays t;
  t.tool = toolAbove(30.0, 0.0, 0.0);
  const Camera side =
      Camera::orthographic({0.0, -200.0, 0.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 160.0);
  const Image& img = r.render(side, s, t);
  // Tip at z = 30 mm: row (1 − 30/80)·32.5 − 0.5 ≈ 19.8; the shaft runs up from it.
  const glm::vec4 shaft = img.at(32, 10);
  EXPECT_NEAR(shaft.r, t.toolColor.r, 1e-6F);
  EXPECT_NEAR(shaft.b, t.toolColor.b, 1e-6F);
}

TEST(RenderValidation, BadInputNamesTheField) {
  TransferFunction tf = TransferFunction::opaqueSurface();
  tf.opacityOverDensity = {{0.5, 0.0}, {0.5, 1.0}};
  try {
    tf.validate("tf");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "tf.opacityOverDensity[1]");
  }
  RenderSettings s;
  s.threads = 0;
  EXPECT_THROW(s.validate(), InputError);
  EXPECT_THROW(Camera::lookAt({0, 0, 0}, {0, 0, 0}, {0, 1, 0}, 30.0), InputError);
  EXPECT_THROW(Camera::lookAt({0, 0, 1}, {0, 0, 0}, {0, 0, 1}, 30.0), InputError);
  EXPECT_THROW(Camera::orthographic({0, 0, 1}, {0, 0, 0}, {0, 1, 0}, -1.0), InputError);
  Scene a = layeredSphere(17);
  Scene b = layeredSphere(19);
  EXPECT_THROW(VolumeRenderer(a.ct, *b.state, tf = TransferFunction::opaqueSurface()), InputError);
}

}  // namespace
}  // namespace ablate
