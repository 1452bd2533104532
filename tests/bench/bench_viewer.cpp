// ablate_bench_viewer: the viewer's GPU ray caster (GpuRaycaster) in a hidden GLFW window, on
// the state of a scenario after some simulated seconds. Times full frames (render + glFinish)
// for the scenario's settings and with single features off, interleaved in one process so the
// ratios hold on a loaded machine; prints samples per frame from the shader's counters.
//   xvfb-run -a ablate_bench_viewer [SCENARIO] [--seconds S] [--rounds R] [--size PX]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "gl.hpp"
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "gpu_raycaster.hpp"
#include "live_session.hpp"
#include "session.hpp"

using namespace ablate;

int main(int argc, char** argv) {
  std::string scen = std::string(ABLATE_SOURCE_DIR) + "/tests/viewer/bench-256.json";
  double seconds = 30.0;
  int rounds = 5;
  int size = 512;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--seconds" && i + 1 < argc) {
      seconds = std::stod(argv[++i]);
    } else if (a == "--rounds" && i + 1 < argc) {
      rounds = std::stoi(argv[++i]);
    } else if (a == "--size" && i + 1 < argc) {
      size = std::stoi(argv[++i]);
    } else {
      scen = a;
    }
  }
  const app::Scenario s = app::parseScenario(scen);
  app::SessionOptions so;
  so.threads = 2;
  so.durationS = seconds;
  app::Session session(s, std::move(so));
  const app::Case& c = session.scenarioCase();
  app::SessionStepper& stepper = session.stepper();
  const std::int64_t steps = session.stepsTotal();
  for (std::int64_t k = 0; k < steps; ++k) {
    (void)stepper.step();
  }
  std::printf("%s: %lld steps (%.0f s), %zu voxels ablated\n", s.name.c_str(),
              static_cast<long long>(steps), seconds, stepper.state().ablatedCount());

  if (glfwInit() != GLFW_TRUE) {
    std::fprintf(stderr, "no display\n");
    return 1;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, GLFW_FALSE);
  GLFWwindow* w = glfwCreateWindow(size, size, "bench", nullptr, nullptr);
  if (w == nullptr) {
    std::fprintf(stderr, "no OpenGL 4.3 core context\n");
    glfwTerminate();
    return 1;
  }
  glfwMakeContextCurrent(w);
  std::printf("GL_RENDERER %s\n", reinterpret_cast<const char*>(glGetString(GL_RENDERER)));
  {
    const render::TransferFunction tf = app::scenarioTransfer(s);
    viewer::GpuRaycaster gpu(c.ct, c.classes, stepper.state().tissues());
    gpu.setTransferFunction(tf);
    const std::vector<std::uint8_t> lut = render::baselineLut(tf);
    std::vector<viewer::BrickBytes> bricks(stepper.state().brickVersion().size());
    for (std::uint32_t b = 0; b < bricks.size(); ++b) {
      viewer::deriveBrick(c.ct, stepper.state(), lut, b, bricks[b]);
    }
    gpu.uploadBricks(bricks);
    const render::Camera cam = app::scenarioCamera(s, c.ct.grid());
    const render::RenderSettings base = session.renderSettings(size, size);
    const render::Overlays o = session.overlays();

    struct Variant {
      const char* name;
      render::RenderSettings s;
      std::vector<double> ms;
      viewer::GpuStats stats;
    };
    std::vector<Variant> vs;
    vs.push_back({"scenario settings", base, {}, {}});
    auto off = [&](const char* name, auto change) {
      render::RenderSettings r = base;
      change(r);
      vs.push_back({name, r, {}, {}});
    };
    off("shading off", [](render::RenderSettings& r) { r.shading = false; });
    off("charring off", [](render::RenderSettings& r) { r.charring = false; });
    off("gradient mix off", [](render::RenderSettings& r) { r.gradientMix = false; });
    off("shading, charring off", [](render::RenderSettings& r) { r.shading = r.charring = false; });
    off("empty-space skipping off",
        [](render::RenderSettings& r) { r.emptySpaceSkipping = false; });
    for (Variant& v : vs) {  // warm-up (shader variants, LUTs) and the counters
      gpu.setCountSamples(true);
      gpu.render(cam, v.s, o);
      v.stats = gpu.lastStats();
      gpu.setCountSamples(false);
      gpu.render(cam, v.s, o);
      glFinish();
    }
    for (int r = 0; r < rounds; ++r) {
      for (Variant& v : vs) {
        const auto t0 = std::chrono::steady_clock::now();
        gpu.render(cam, v.s, o);
        glFinish();
        v.ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
      }
    }
    const double ref = [&] {
      std::vector<double> m = vs[0].ms;
      std::sort(m.begin(), m.end());
      return m[m.size() / 2];
    }();
    std::printf("%-26s %9s %7s %8s %12s %12s %12s\n", "variant", "median ms", "ratio", "frames/s",
                "samples/px", "shaded/px", "skips/px");
    const double px = double(size) * double(size);
    for (Variant& v : vs) {
      std::sort(v.ms.begin(), v.ms.end());
      const double med = v.ms[v.ms.size() / 2];
      std::printf("%-26s %9.1f %7.2f %8.2f %12.2f %12.2f %12.2f\n", v.name, med, med / ref,
                  1000.0 / med, double(v.stats.samples) / px, double(v.stats.shaded) / px,
                  double(v.stats.skips) / px);
    }
  }
  glfwDestroyWindow(w);
  glfwTerminate();
  return 0;
}
