// `ablate render`: the headless view of the built-in demo case (a liver block under an RF
// needle): a volume rendering (PNG, and EXR of the float buffer) and an axial slice through
// the tool tip with window/level and contours. Same renderer the tests compare.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"
#include "ablate/images.hpp"
#include "ablate/render.hpp"
#include "ablate/slice.hpp"
#include "commands.hpp"

namespace ablate::app {
namespace {

int runRender(int steps, int threads, int sizePx, const std::string& outPrefix) {
  // A 64³ block of liver (HU 60) with a 12 mm "tumour" (HU 90) at its centre, 1 mm voxels.
  Grid g;
  g.size = {64, 64, 64};
  g.originMm = {-31.5, -31.5, -31.5};
  HuVolume ct(g, std::int16_t{-1000});
  ClassVolume cls(g, std::uint8_t{0});
  for (int k = 4; k < 60; ++k) {
    for (int j = 4; j < 60; ++j) {
      for (int i = 4; i < 60; ++i) {
        const glm::dvec3 p = g.indexToWorld(glm::dvec3(i, j, k));
        const bool tumour = glm::length(p - glm::dvec3(0.0, 0.0, 8.0)) < 6.0;
        ct.at(i, j, k) = tumour ? 90 : 60;
        cls.at(i, j, k) = tumour ? 2 : 1;
      }
    }
  }
  TissueTable table;
  table.tissues.push_back({"air", 0.0, 0.0, false});
  table.tissues.push_back({"liver", 0.25, 1240.0, false});
  table.tissues.push_back({"tumour", 0.3, 1240.0, false});
  AblationState state(cls, table);

  BeamSpec beam;
  beam.shape = NeedleBeam{15.0};
  beam.rays = 512;
  ToolState tool;
  tool.tipMm = {0.0, 0.0, 0.0};  // active segment z in [0, 15] mm crosses the tumour
  tool.orientation = orientationFromDirection({0.0, 0.0, -1.0});
  DepositionSettings ds;
  ds.threads = threads;
  for (int s = 0; s < steps; ++s) {
    state.deposit(castRays(beam, tool, 60.0), ds);
  }

  render::VolumeRenderer renderer(ct, state, render::TransferFunction::semiTransparent());
  render::RenderSettings rs;
  rs.widthPx = sizePx;
  rs.heightPx = sizePx;
  rs.threads = threads;
  rs.charring = true;
  render::Overlays ov;
  ov.tumourClass = 2;
  ov.ablationOutline = true;
  ov.tool = tool;
  const render::Camera cam = render::Camera::framing(g, {1.0, 1.0, -1.0}, {0.0, 0.0, 1.0}, 35.0);
  const render::Image& img = renderer.render(cam, rs, ov);
  images::writePng(outPrefix + "view.png", img);
  images::writeExr(outPrefix + "view.exr", img);

  render::SliceSettings ss;
  ss.axis = render::SliceAxis::Coronal;
  ss.throughMm = tool.tipMm;
  ss.windowHu = 400.0;
  ss.levelHu = 40.0;
  ss.tumourClass = 2;
  const std::vector<std::uint8_t> margin = render::marginMask(state.tissueClass(), 2, 5.0);
  images::writePng(outPrefix + "coronal.png", render::renderSlice(ct, state, ss, &margin));
  std::printf("ablated %.3f mL after %d s; wrote %sview.png, %sview.exr, %scoronal.png\n",
              double(state.ablatedCount()) * g.voxelVolumeMl(), steps, outPrefix.c_str(),
              outPrefix.c_str(), outPrefix.c_str());
  return 0;
}

}  // namespace

CommandRunner registerRender(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "render the demo case to PNG/EXR (view and slice)");
  auto steps = std::make_shared<int>(30);
  auto threads = std::make_shared<int>(2);
  auto size = std::make_shared<int>(512);
  auto out = std::make_shared<std::string>("ablate-");
  cmd->add_option("--steps", *steps, "time steps of 1 s at 60 W")->check(CLI::NonNegativeNumber);
  cmd->add_option("--threads", *threads, "worker threads")->check(integerIn(1, 256));
  cmd->add_option("--size", *size, "image size in pixels")->check(integerIn(16, 4096));
  cmd->add_option("--out", *out, "output path prefix");
  return [cmd, steps, threads, size, out]() {
    return *cmd ? runRender(*steps, *threads, *size, *out) : -1;
  };
}

}  // namespace ablate::app
