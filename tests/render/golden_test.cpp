// Golden images: a few scenes and ablation stages compared with the PNGs in golden/ through
// OpenImageIO's comparison. Regenerate all with (see README.md):
//   ABLATE_UPDATE_GOLDEN=1 ctest --test-dir build/release -R RenderGolden
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "ablate/images.hpp"
#include "ablate/render.hpp"
#include "ablate/slice.hpp"
#include "scenes.hpp"

namespace ablate {
namespace {

namespace fs = std::filesystem;
using namespace render;
using namespace testscenes;

bool updating() {
  const char* v =
      std::getenv("ABLATE_UPDATE_GOLDEN");  // NOLINT(concurrency-mt-unsafe): read before any thread
  return v != nullptr && std::string(v) == "1";
}

// A channel may differ by 4/255 (compilers, libm); at most 0.2 % of pixels may differ more.
void checkGolden(const std::string& name, const Image& rendered) {
  Image img = rendered;  // compared as a PNG holds it: clamped to [0, 1]
  for (auto& p : img.pixels) {
    p = glm::clamp(p, glm::vec4(0.0F), glm::vec4(1.0F));
  }
  const fs::path golden = fs::path(ABLATE_SOURCE_DIR) / "tests/render/golden" / (name + ".png");
  if (updating()) {
    images::writePng(golden, img);
    // Reported as skipped, never as passed: an update compares nothing.
    GTEST_SKIP() << "updated " << golden << " (ABLATE_UPDATE_GOLDEN=1): nothing was compared";
  }
  ASSERT_TRUE(fs::exists(golden)) << golden
                                  << " is missing; regenerate with ABLATE_UPDATE_GOLDEN=1";
  const Image ref = images::readImage(golden);
  const images::Comparison c = images::compare(img, ref, 4.0F / 255.0F, 1.0F / 255.0F);
  ASSERT_TRUE(c.sameSize) << name;
  EXPECT_LE(double(c.failures), 0.002 * double(img.pixels.size()))
      << name << ": " << c.failures << " pixels over tolerance, max error " << c.maxError;
  EXPECT_LT(c.meanError, 0.5 / 255.0) << name;
  if (::testing::Test::HasFailure()) {
    images::writePng(fs::path(ABLATE_BINARY_DIR) / (name + ".actual.png"), img);
  }
}

RenderSettings goldenSettings() {
  RenderSettings s;
  s.widthPx = 128;
  s.heightPx = 128;
  s.stepVoxels = 0.5;
  s.background = {0.05F, 0.05F, 0.1F};
  s.threads = 2;
  return s;
}

Camera oblique() {
  return Camera::lookAt({45.0, -55.0, 60.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 40.0);
}

void burnLayered(AblationState& st, int steps) {
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Disk, 6.0};
  const ToolState tool = toolAbove(30.0);
  const double e = 1.5 * double(castRays(beam, tool, 1.0).size());
  DepositionSettings ds;
  for (int i = 0; i < steps; ++i) {
    st.deposit(castRays(beam, tool, e), ds);
  }
}

TEST(RenderGolden, LayeredSphereStages) {
  Scene sc = layeredSphere();
  VolumeRenderer r(sc.ct, *sc.state, layerTf());
  Overlays o;
  o.tumourClass = 4;
  o.ablationOutline = true;
  o.tool = toolAbove(30.0);
  checkGolden("layered_sphere_intact", r.render(oblique(), goldenSettings(), o));
  burnLayered(*sc.state, 12);
  checkGolden("layered_sphere_burnt12", r.render(oblique(), goldenSettings(), o));
  burnLayered(*sc.state, 12);
  RenderSettings s = goldenSettings();
  s.charring = true;
  checkGolden("layered_sphere_burnt24_charred", r.render(oblique(), s, o));
}

TEST(RenderGolden, HardCubeAfterAblation) {
  Scene sc = hardCubeInSoftCube();
  TransferFunction tf = layerTf();
  tf.colorOverHu = {{40.0, {0.9F, 0.3F, 0.25F}}, {1000.0, {1.0F, 1.0F, 0.9F}}};
  VolumeRenderer r(sc.ct, *sc.state, tf);
  BeamSpec beam;
  beam.shape = ParallelBeam{ApertureShape::Square, 24.0};
  beam.raySpacingMm = 0.5;
  const ToolState tool = toolAbove(30.0);
  const double e = 4.0 * double(castRays(beam, tool, 1.0).size());
  DepositionSettings ds;
  for (int i = 0; i < 4; ++i) {
    sc.state->deposit(castRays(beam, tool, e), ds);
  }
  RenderSettings s = goldenSettings();
  s.gradientMix = true;
  checkGolden("hard_cube_partly_removed", r.render(oblique(), s));
  for (int i = 0; i < 8; ++i) {
    sc.state->deposit(castRays(beam, tool, e), ds);
  }
  checkGolden("hard_cube_removed", r.render(oblique(), s));
}

TEST(RenderGolden, SemiTransparentAndSlice) {
  Scene sc = layeredSphere();
  burnLayered(*sc.state, 10);
  TransferFunction tf = layerTf();
  tf.opacityOverDensity = {{0.3, 0.0}, {0.5, 0.08}};
  VolumeRenderer r(sc.ct, *sc.state, tf);
  const Camera ortho =
      Camera::orthographic({0.0, -100.0, 30.0}, {0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 50.0);
  checkGolden("layered_sphere_semi_ortho", r.render(ortho, goldenSettings()));
  SliceSettings ss;
  ss.axis = SliceAxis::Coronal;
  ss.windowHu = 1500.0;
  ss.levelHu = 400.0;
  ss.tumourClass = 4;
  const std::vector<std::uint8_t> margin = marginMask(sc.state->tissueClass(), 4, 5.0);
  checkGolden("layered_sphere_coronal_slice", renderSlice(sc.ct, *sc.state, ss, &margin));
}

}  // namespace
}  // namespace ablate
