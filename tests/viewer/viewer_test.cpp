// The viewer in a real GLFW window under Xvfb + Mesa llvmpipe: the GPU ray caster against the
// CPU renderer on the same state, input through the GLFW callbacks, the score against
// `ablate run`, recordings cut by closing the window, and `ablate view` without a display.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <GLFW/glfw3.h>
#include <gtest/gtest.h>

#include "ablate/devices/recording.hpp"
#include "ablate/images.hpp"
#include "ablate/render.hpp"
#include "session.hpp"
#include "viewer.hpp"

namespace fs = std::filesystem;
using namespace ablate;

namespace {

app::Scenario scenario(const std::string& name) {
  return app::parseScenario(fs::path(ABLATE_SOURCE_DIR) / "scenarios" / name);
}

// A hidden window with the panels, stepping as fast as it can for durationS.
viewer::ViewerOptions flatOut(int viewPx, double durationS) {
  viewer::ViewerOptions o;
  o.viewPx = viewPx;
  o.speed = 0.0;
  o.durationS = durationS;
  o.visible = false;
  return o;
}

// Draws frames until the session has finished, then waits for its thread.
void runToEnd(viewer::Viewer& v) {
  while (!v.session().status().finished) ASSERT_TRUE(v.frame());
  v.session().waitFinished();
}

fs::path tempDir(const std::string& name) {
  fs::path d = fs::path(ABLATE_BINARY_DIR) / "test-out" / "viewer" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

struct Diff {
  double meanAbs = 0.0;       // over RGB of all pixels
  double fractionOver = 0.0;  // pixels whose largest channel difference exceeds `limit`
  double maxAbs = 0.0;
};

Diff compare(const render::Image& a, const render::Image& b, double limit) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  Diff d;
  std::size_t over = 0;
  for (std::size_t i = 0; i < a.pixels.size() && i < b.pixels.size(); ++i) {
    double m = 0.0;
    for (int c = 0; c < 4; ++c) {
      const double e = std::abs(double(a.pixels[i][c]) - double(b.pixels[i][c]));
      if (c < 3) d.meanAbs += e;
      m = std::max(m, e);
    }
    d.maxAbs = std::max(d.maxAbs, m);
    over += m > limit ? 1 : 0;
  }
  d.meanAbs /= 3.0 * double(a.pixels.size());
  d.fractionOver = double(over) / double(a.pixels.size());
  return d;
}

std::size_t covered(const render::Image& img) {
  std::size_t n = 0;
  for (const auto& p : img.pixels) n += p.a > 0.5F ? 1 : 0;
  return n;
}

// The CPU renderer's image of the viewer's current state, camera, settings and transfer.
render::Image cpuImage(viewer::Viewer& v) {
  render::VolumeRenderer cpu(v.scenarioCase().ct, v.session().state(), v.transferFunction());
  render::RenderSettings s = v.renderSettings();
  s.threads = 2;
  render::Overlays o;
  o.tumourClass = v.overlays().tumourClass;
  o.cutaway = v.overlays().cutaway;
  return cpu.render(v.camera(), s, o);
}

void expectClose(const render::Image& gpu, const render::Image& cpu) {
  // Float32 on the GPU against double ray set-up on the CPU: a sample near a LUT step or a
  // brick edge may classify differently, so a few pixels differ; the image as a whole agrees.
  const Diff d = compare(gpu, cpu, 0.1);
  std::cout << "GPU vs CPU: mean |diff| " << d.meanAbs << ", pixels > 0.1: " << d.fractionOver * 100.0
            << " %, max " << d.maxAbs << "\n";
  EXPECT_LT(d.meanAbs, 0.002) << "max " << d.maxAbs;
  EXPECT_LT(d.fractionOver, 0.003) << "mean " << d.meanAbs << " max " << d.maxAbs;
}

}  // namespace

// liver-rf's needle gets the automatic cut-away box; `cutaway` overrides it.
void expectGpuMatchesCpuAfterScriptedFrames(app::CutawayChoice cutaway,
                                            render::CutawayKind expected) {
  app::Scenario s = scenario("liver-rf.json");  // semi-transparent: long rays, tumour tint
  s.render.cutaway = cutaway;
  viewer::ViewerOptions o;
  o.viewPx = 256;
  o.speed = 0.0;  // as fast as the simulation goes
  o.durationS = 120.0;
  o.threads = 2;
  o.visible = false;
  viewer::Viewer v(s, std::move(o));
  constexpr int kFrames = 20;
  for (int f = 0; f < kFrames; ++f) ASSERT_TRUE(v.frame());
  v.session().waitFinished();
  v.session().stop();
  ASSERT_TRUE(v.frame());  // takes the last bricks
  EXPECT_TRUE(v.session().status().finished);
  const AblationState& st = v.session().state();
  ASSERT_GT(st.ablatedCount(), 100U);
  const std::size_t bricks = st.brickVersion().size();
  // Everything once at the start, then only changed bricks: far below a whole volume a frame.
  EXPECT_GT(v.bricksUploaded(), bricks);
  EXPECT_LT(v.bricksUploaded(), bricks * (kFrames + 1) / 4);

  ASSERT_EQ(v.overlays().cutaway.kind, expected);
  const render::Image gpu = v.readVolumeView();
  const render::Image cpu = cpuImage(v);
  ASSERT_GT(covered(cpu), std::size_t(256 * 256 / 10));
  expectClose(gpu, cpu);
  if (expected != render::CutawayKind::None) {  // and the cut changed the picture
    render::VolumeRenderer plain(v.scenarioCase().ct, v.session().state(), v.transferFunction());
    render::Overlays uncut;
    uncut.tumourClass = v.overlays().tumourClass;
    EXPECT_GT(compare(cpu, plain.render(v.camera(), v.renderSettings(), uncut), 0.1).fractionOver,
              0.005);
  }
}

TEST(Viewer, GpuFrameMatchesCpuRendererAfterScriptedFrames) {
  expectGpuMatchesCpuAfterScriptedFrames(app::CutawayChoice::None, render::CutawayKind::None);
}

TEST(Viewer, GpuCutawayBoxMatchesCpu) {
  expectGpuMatchesCpuAfterScriptedFrames(app::CutawayChoice::Auto, render::CutawayKind::Box);
}

TEST(Viewer, GpuCutawayPlaneMatchesCpu) {
  expectGpuMatchesCpuAfterScriptedFrames(app::CutawayChoice::Plane, render::CutawayKind::Plane);
}

TEST(Viewer, OpaqueFrameWithShadingAndGradientMixMatchesCpu) {
  app::Scenario s = scenario("layered-sphere.json");
  viewer::ViewerOptions o;
  o.viewPx = 200;
  o.speed = 0.0;
  o.durationS = 10.0;
  o.visible = false;
  o.ui = false;
  viewer::Viewer v(s, std::move(o));
  v.session().waitFinished();
  v.session().stop();
  ASSERT_TRUE(v.frame());
  ASSERT_GT(v.session().state().ablatedCount(), 50U);
  const render::Image cpu = cpuImage(v);
  ASSERT_GT(covered(cpu), std::size_t(200 * 200 / 10));
  expectClose(v.readVolumeView(), cpu);
}

TEST(Viewer, KeyAndScrollThroughGlfwChangeTheTransferFunction) {
  const app::Scenario s = scenario("layered-sphere.json");
  viewer::ViewerOptions o;
  o.viewPx = 160;
  o.speed = 0.0;
  o.durationS = 2.0;
  o.visible = false;
  viewer::Viewer v(s, std::move(o));  // with the ImGui panels, whose callbacks chain to ours
  v.session().waitFinished();
  v.session().stop();
  ASSERT_TRUE(v.frame());
  const render::Image before = v.readVolumeView();
  const double x0 = v.transferFunction().opacityOverDensity.front().x;

  // The callbacks GLFW would call: take them out and put them back.
  GLFWwindow* w = v.window();
  const GLFWkeyfun key = glfwSetKeyCallback(w, nullptr);
  glfwSetKeyCallback(w, key);
  ASSERT_NE(key, nullptr);
  key(w, GLFW_KEY_RIGHT_BRACKET, glfwGetKeyScancode(GLFW_KEY_RIGHT_BRACKET), GLFW_PRESS, 0);
  key(w, GLFW_KEY_RIGHT_BRACKET, glfwGetKeyScancode(GLFW_KEY_RIGHT_BRACKET), GLFW_RELEASE, 0);
  EXPECT_NEAR(v.transferFunction().opacityOverDensity.front().x, x0 + 0.05, 1e-12);
  ASSERT_TRUE(v.frame());
  const render::Image afterKey = v.readVolumeView();
  EXPECT_GT(compare(before, afterKey, 0.05).fractionOver, 0.005);  // the surface moved
  expectClose(afterKey, cpuImage(v));                              // and is the CPU's

  const GLFWscrollfun scroll = glfwSetScrollCallback(w, nullptr);
  glfwSetScrollCallback(w, scroll);
  ASSERT_NE(scroll, nullptr);
  scroll(w, 0.0, -8.0);  // opacity × 1.25^−8 ≈ 0.17: tissue turns translucent
  EXPECT_NEAR(v.transferFunction().opacityOverDensity.back().y, std::pow(1.25, -8.0), 1e-12);
  ASSERT_TRUE(v.frame());
  const render::Image afterScroll = v.readVolumeView();
  EXPECT_GT(compare(afterKey, afterScroll, 0.05).fractionOver, 0.05);
  expectClose(afterScroll, cpuImage(v));
}

TEST(Viewer, ScoreEqualsAblateRunReport) {
  const app::Scenario s = scenario("liver-rf.json");
  app::RunOptions ro;
  ro.writeOutputs = false;
  ro.durationS = 90.0;
  const app::RunResult run = app::runScenario(s, std::move(ro));

  viewer::ViewerOptions o = flatOut(128, 90.0);
  o.threads = 2;  // deposition is thread-count independent
  viewer::Viewer v(s, std::move(o));
  runToEnd(v);
  const viewer::LiveStatus st = v.session().status();
  ASSERT_TRUE(st.score.has_value());
  EXPECT_DOUBLE_EQ(st.timeS, run.report["simulation"]["durationS"].get<double>());
  EXPECT_EQ(*st.score, run.report["score"]);
  EXPECT_EQ(st.stateHash, run.report["stateHash"].get<std::string>());
  EXPECT_GT(st.score->at("coverage").get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(st.emittedJ, run.report["energy"]["emittedJ"].get<double>());
}

// The margin map the Score panel shows (issue 18 item 2: "the viewer shows it live on
// request") is margin_map.png of `ablate run` for the same session, to the PNG's 8 bits.
TEST(Viewer, MarginMapShownWithTheScoreIsAblateRunsMarginMap) {
  const app::Scenario s = scenario("liver-rf.json");
  const fs::path out = tempDir("margin-map") / "run";
  app::RunOptions ro;
  ro.outDir = out;
  ro.durationS = 90.0;
  (void)app::runScenario(s, std::move(ro));
  const render::Image png = images::readImage(out / "margin_map.png");

  viewer::Viewer v(s, flatOut(128, 90.0));
  EXPECT_EQ(v.session().status().marginMap, nullptr);  // none before a score
  runToEnd(v);
  ASSERT_TRUE(v.frame());  // the panel uploads and draws it
  const viewer::LiveStatus st = v.session().status();
  ASSERT_NE(st.marginMap, nullptr);
  EXPECT_GT(st.marginMapVersion, 0U);
  ASSERT_EQ(st.marginMap->width, png.width);
  ASSERT_EQ(st.marginMap->height, png.height);
  double worst = 0.0;
  for (std::size_t i = 0; i < png.pixels.size(); ++i) {
    const glm::vec4 d = glm::abs(glm::clamp(st.marginMap->pixels[i], 0.0F, 1.0F) - png.pixels[i]);
    worst = std::max({worst, double(d.r), double(d.g), double(d.b)});
  }
  EXPECT_LE(worst, 1.0 / 255.0 + 1e-6);
}

// As ablate run's (RunOutputSet.FocusedBeamSlicesGoThroughTheFocus): a focused beam's slices
// go through its focus, not through the transducer outside the body (mostly air there).
// F closes in on the cut-away box (the camera of focus_frame.png: the box's centre as target,
// its grown bounding sphere filling the view along the same direction), Ctrl + wheel's zoom
// scales the distance to the target, R returns to the scenario's camera; through the key
// callback GLFW calls.
TEST(Viewer, FocusKeyClosesInOnTheCutawayAndResetReturns) {
  const app::Scenario s = scenario("liver-rf.json");
  viewer::Viewer v(s, flatOut(128, 8.0));
  runToEnd(v);
  ASSERT_TRUE(v.frame());
  const render::Camera home = v.camera();
  const render::Cutaway box = v.session().status().cutaway;
  ASSERT_EQ(box.kind, render::CutawayKind::Box);
  GLFWwindow* w = v.window();
  const GLFWkeyfun key = glfwSetKeyCallback(w, nullptr);
  glfwSetKeyCallback(w, key);
  key(w, GLFW_KEY_F, glfwGetKeyScancode(GLFW_KEY_F), GLFW_PRESS, 0);
  const render::Camera focus = v.camera();
  const Grid g = app::loadCase(s).ct.grid();
  const glm::dvec3 centre = g.indexToWorld(0.5 * (box.boxLo + box.boxHi));
  EXPECT_LT(glm::length(focus.targetMm - centre), 1e-6);
  const double dHome = glm::length(home.eyeMm - home.targetMm);
  const double dFocus = glm::length(focus.eyeMm - focus.targetMm);
  EXPECT_LT(dFocus, 0.5 * dHome);
  EXPECT_LT(glm::length(glm::normalize(focus.targetMm - focus.eyeMm) -
                        glm::normalize(home.targetMm - home.eyeMm)),
            1e-9);  // the same direction
  const render::Camera expected = app::focusCamera(home, box, g);
  EXPECT_LT(glm::length(focus.eyeMm - expected.eyeMm), 1e-9);
  ASSERT_TRUE(v.frame());  // draws from there
  v.zoom(0.5);
  EXPECT_NEAR(glm::length(v.camera().eyeMm - v.camera().targetMm), 0.5 * dFocus, 1e-9);
  key(w, GLFW_KEY_R, glfwGetKeyScancode(GLFW_KEY_R), GLFW_PRESS, 0);
  EXPECT_EQ(v.camera().eyeMm, home.eyeMm);
  EXPECT_EQ(v.camera().targetMm, home.targetMm);
}

TEST(Viewer, FocusedBeamSlicesGoThroughTheFocus) {
  const app::Scenario s = scenario("hifu-liver.json");
  viewer::Viewer v(s, flatOut(128, 2.0));
  runToEnd(v);
  ASSERT_TRUE(v.frame());
  std::array<render::Image, 3> imgs;
  (void)v.session().slices(&imgs);
  for (const render::Image& img : imgs) {
    ASSERT_GT(img.width, 0);
    std::size_t tissue = 0;
    for (const glm::vec4& p : img.pixels) {
      tissue += p.g > 0.2F ? 1 : 0;
    }
    EXPECT_GT(double(tissue), 0.3 * double(img.pixels.size()));
  }
}

TEST(Viewer, ClosingMidSessionLeavesAValidRecording) {
  const app::Scenario s = scenario("layered-sphere.json");
  const fs::path file = tempDir("record") / "tool.jsonl";
  std::int64_t stepsRun = 0;
  {
    viewer::ViewerOptions o;
    o.viewPx = 96;
    // Paced at 20 simulated s per wall s, 600 s cannot end in less than 30 s of wall time, so
    // stopping after 5 steps cuts it on any machine (a slow one only runs fewer steps).
    o.speed = 20.0;
    o.durationS = 600.0;
    o.visible = false;
    o.ui = false;
    o.recordTo = file;
    viewer::Viewer v(s, std::move(o));
    while (v.session().status().steps < 5) ASSERT_TRUE(v.frame());
    glfwSetWindowShouldClose(v.window(), GLFW_TRUE);
    EXPECT_FALSE(v.frame());
    v.session().stop();  // what closing does: stops after the step in progress
    const viewer::LiveStatus st = v.session().status();
    stepsRun = st.steps;
    EXPECT_FALSE(st.finished);
    EXPECT_LT(st.steps, st.stepsTotal);
  }
  const devices::Recording r = devices::readRecording(file);
  EXPECT_FALSE(r.truncated);
  // One recorded sample per step the session ran, none after the stop.
  EXPECT_EQ(std::int64_t(r.samples.size()), stepsRun);
  for (std::size_t i = 0; i < r.samples.size(); ++i) {
    EXPECT_DOUBLE_EQ(r.samples[i].state.timeS, 0.5 * double(i));
  }
}

TEST(Viewer, ViewWithoutDisplayFailsWithOneLineAndRunIsUnaffected) {
  const fs::path d = tempDir("nodisplay");
  const std::string scen = (fs::path(ABLATE_SOURCE_DIR) / "scenarios" / "layered-sphere.json").string();
  const std::string env = "env -u DISPLAY -u WAYLAND_DISPLAY ";
  // One test process, one thread: system() is safe here.
  const std::string viewCmd = env + ABLATE_EXE + " view " + scen + " >" + (d / "out.txt").string() +
                              " 2>" + (d / "err.txt").string();
  const int view = std::system(viewCmd.c_str());  // NOLINT(concurrency-mt-unsafe)
  ASSERT_TRUE(WIFEXITED(view));
  EXPECT_EQ(WEXITSTATUS(view), 1);
  std::ifstream err(d / "err.txt");
  std::stringstream ss;
  ss << err.rdbuf();
  const std::string text = ss.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_NE(text.find("display"), std::string::npos) << text;

  const std::string runCmd = env + ABLATE_EXE + " run " + scen + " --duration 2 --quiet --out " +
                             (d / "run").string();
  const int run = std::system(runCmd.c_str());  // NOLINT(concurrency-mt-unsafe)
  ASSERT_TRUE(WIFEXITED(run));
  EXPECT_EQ(WEXITSTATUS(run), 0);
  EXPECT_TRUE(fs::exists(d / "run" / "report.json"));
}

TEST(Viewer, KeyboardToolMovesTheTipAndSpaceDeliversEnergy) {
  const app::Scenario s = scenario("layered-sphere.json");
  viewer::ViewerOptions o;
  o.viewPx = 96;
  o.speed = 4.0;  // a 0.5 s step every 125 ms of wall time
  o.visible = false;
  o.ui = false;
  o.keyboardTool = true;
  viewer::Viewer v(s, std::move(o));
  GLFWwindow* w = v.window();
  const GLFWkeyfun key = glfwSetKeyCallback(w, nullptr);
  glfwSetKeyCallback(w, key);
  ASSERT_TRUE(v.frame());
  const auto waitSteps = [&](std::int64_t n) {
    const std::int64_t until = v.session().status().steps + n;
    while (v.session().status().steps < until && !v.session().status().finished) ASSERT_TRUE(v.frame());
  };
  waitSteps(1);
  const viewer::LiveStatus start = v.session().status();
  EXPECT_FALSE(start.energyOn);  // the keyboard tool starts with energy off
  EXPECT_EQ(start.emittedJ, 0.0);
  for (int i = 0; i < 3; ++i) key(w, GLFW_KEY_D, 0, GLFW_PRESS, 0);  // +x, 1 mm each
  key(w, GLFW_KEY_E, 0, GLFW_PRESS, GLFW_MOD_SHIFT);                   // −z, 5 mm
  key(w, GLFW_KEY_SPACE, 0, GLFW_PRESS, 0);
  waitSteps(2);
  const viewer::LiveStatus on = v.session().status();
  EXPECT_NEAR(on.tool.tipMm.x, start.tool.tipMm.x + 3.0, 1e-9);
  EXPECT_NEAR(on.tool.tipMm.z, start.tool.tipMm.z - 5.0, 1e-9);
  EXPECT_TRUE(on.energyOn);
  EXPECT_GT(on.emittedJ, 0.0);
  key(w, GLFW_KEY_SPACE, 0, GLFW_RELEASE, 0);
  waitSteps(2);
  const viewer::LiveStatus off = v.session().status();
  EXPECT_FALSE(off.energyOn);
  ASSERT_FALSE(off.finished);
  waitSteps(1);
  EXPECT_EQ(v.session().status().emittedJ, off.emittedJ);  // nothing delivered once released
}

TEST(Viewer, TissueThresholdEditAppliesBetweenStepsIsRecordedAndReplays) {
  app::Scenario s = scenario("liver-rf.json");
  // The energy model: a lower latent threshold there ablates more (under bioheat the zone is
  // the damage, which a threshold does not change).
  s.physics = app::PhysicsSpec{};
  const fs::path file = tempDir("tissue-edit") / "tool.jsonl";
  app::RunOptions ro;
  ro.writeOutputs = false;
  ro.durationS = 90.0;
  const app::RunResult plain = app::runScenario(s, std::move(ro));  // without the edit

  viewer::ViewerOptions o;
  o.viewPx = 128;
  o.speed = 0.0;
  o.durationS = 90.0;
  o.visible = false;
  o.recordTo = file;
  viewer::Viewer v(s, std::move(o));
  v.session().setPaused(true);
  const int liver = v.scenarioCase().rules.table.find("liver");
  ASSERT_GT(liver, 0);
  const Tissue before = v.scenarioCase().rules.table.tissues[std::size_t(liver)];
  // Bad values are refused at once, naming the field; nothing is queued.
  try {
    v.session().setTissueResponse(liver, -1.0, before.thresholdJPerMl);
    ADD_FAILURE() << "negative absorption accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "tissues[" + std::to_string(liver) + "].attenuationPerMm");
  }
  const double lowered = 0.5 * before.thresholdJPerMl;
  v.session().setTissueResponse(liver, before.attenuationPerMm, lowered);
  EXPECT_EQ(v.session().status().tissues[std::size_t(liver)].thresholdJPerMl,
            lowered);                                    // shown at once
  while (v.session().status().tissueEditsApplied < 1) {  // applied while paused
    ASSERT_TRUE(v.frame());
  }
  const std::int64_t editedAt = v.session().status().steps;
  ASSERT_LT(editedAt, 10);  // most of the 15 steps run with the edit
  v.session().setPaused(false);
  while (!v.session().status().finished) {
    ASSERT_TRUE(v.frame());
  }
  v.session().waitFinished();
  v.session().stop();
  ASSERT_TRUE(v.frame());  // takes the last bricks
  const viewer::LiveStatus st = v.session().status();
  ASSERT_TRUE(st.score.has_value());
  EXPECT_EQ(v.session().state().tissues().tissues[std::size_t(liver)].thresholdJPerMl, lowered);
  // Healthy liver ablates at half its threshold: more than the same session without the edit.
  EXPECT_GT(st.score->at("healthyAblatedMl").get<double>(),
            1.2 * plain.report["score"]["healthyAblatedMl"].get<double>());
  EXPECT_NE(st.stateHash, plain.report["stateHash"].get<std::string>());
  EXPECT_NEAR(v.session().state().total().imbalanceJ(), 0.0, 1e-9 * st.emittedJ);
  expectClose(v.readVolumeView(), cpuImage(v));  // the frame shows the edited state

  // The recording holds the edit at the start of the step it preceded; `ablate run` on the
  // recording replays the edited session bit for bit.
  const devices::Recording rec = devices::readRecording(file);
  ASSERT_EQ(rec.tissueEdits.size(), 1U);
  EXPECT_EQ(rec.tissueEdits[0].tissueClass, liver);
  EXPECT_EQ(rec.tissueEdits[0].thresholdJPerMl, lowered);
  EXPECT_EQ(rec.tissueEdits[0].timeS, double(editedAt) * s.dtS);
  app::Scenario replay = s;
  replay.device.type = app::DeviceType::Recording;
  replay.device.path = file;
  app::RunOptions ro2;
  ro2.writeOutputs = false;
  ro2.durationS = 90.0;
  const app::RunResult again = app::runScenario(replay, std::move(ro2));
  EXPECT_EQ(again.report["stateHash"].get<std::string>(), st.stateHash);
  EXPECT_EQ(again.report["score"], *st.score);
}

TEST(Viewer, TissueEditAfterTheRunReDerivesTheFrame) {
  app::Scenario s = scenario("layered-sphere.json");
  viewer::ViewerOptions o;
  o.viewPx = 160;
  o.speed = 0.0;
  o.durationS = 10.0;
  o.visible = false;
  viewer::Viewer v(s, std::move(o));
  v.session().waitFinished();
  ASSERT_TRUE(v.frame());
  const render::Image before = v.readVolumeView();
  const viewer::LiveStatus st0 = v.session().status();
  const double ablated0 = st0.tumourAblatedMl + st0.healthyAblatedMl;
  // Every tissue's threshold to a tenth: energy stays, more of it now counts as ablated.
  for (std::size_t c = 0; c < st0.tissues.size(); ++c) {
    v.session().setTissueResponse(int(c), st0.tissues[c].attenuationPerMm,
                                  0.1 * st0.tissues[c].thresholdJPerMl);
  }
  while (v.session().status().tissueEditsApplied < st0.tissues.size()) {
    ASSERT_TRUE(v.frame());
  }
  const viewer::LiveStatus st1 = v.session().status();
  EXPECT_EQ(st1.emittedJ, st0.emittedJ);  // no step ran
  EXPECT_GT(st1.tumourAblatedMl + st1.healthyAblatedMl, 1.1 * ablated0);
  v.session().stop();
  EXPECT_NEAR(
      st1.tumourAblatedMl + st1.healthyAblatedMl,
      double(v.session().state().ablatedCount()) * v.scenarioCase().ct.grid().voxelVolumeMl(),
      1e-9);
  ASSERT_TRUE(v.frame());
  const render::Image after = v.readVolumeView();
  EXPECT_GT(compare(before, after, 0.05).fractionOver, 0.005);  // the ablated zone grew
  expectClose(after, cpuImage(v));
}

// CT-guided mode (render.guidance "ct"): the slice views are black until the first control
// scan, then show that scan and nothing newer while the needle keeps moving, until the next
// scan (here the C key) replaces them.
TEST(Viewer, CtGuidedSlicesChangeOnlyWhenAScanIsAcquired) {
  const fs::path dir = tempDir("ct-guided");
  const fs::path file = dir / "ct.json";
  std::ofstream(file) << R"({"volume": {"phantom": "liver", "sizeVoxels": 48, "spacingMm": 3.0},
    "tissues": {"preset": "rf-liver"},
    "beam": {"type": "needle", "tipLengthMm": 10, "rays": 60},
    "device": {"type": "scripted", "keyframes": [
      {"timeS": 0, "tipMm": [-9.6, -60, -20], "direction": [0, 1, 0]},
      {"timeS": 16, "tipMm": [-9.6, 20, -20], "direction": [0, 1, 0]}]},
    "simulation": {"dtS": 1.0, "durationS": 24.0},
    "needle": {"scansAtS": [6]},
    "render": {"widthPx": 32, "guidance": "ct"},
    "score": {"tumour": "tumour", "critical": ["vessel"]}})";
  const app::Scenario s = app::parseScenario(file);
  viewer::ViewerOptions o;
  o.viewPx = 64;
  o.speed = 8.0;
  o.visible = false;
  viewer::Viewer v(s, std::move(o));
  GLFWwindow* w = v.window();
  const GLFWkeyfun key = glfwSetKeyCallback(w, nullptr);
  glfwSetKeyCallback(w, key);
  const auto allBlack = [](const std::array<render::Image, 3>& views) {
    for (const auto& img : views)
      for (const auto& p : img.pixels)
        if (p.r != 0.0F || p.g != 0.0F || p.b != 0.0F) return false;
    return true;
  };
  const auto same = [](const std::array<render::Image, 3>& a, const std::array<render::Image, 3>& b) {
    for (std::size_t i = 0; i < a.size(); ++i)
      if (a[i].pixels != b[i].pixels) return false;
    return true;
  };
  std::array<render::Image, 3> first;
  std::uint64_t v0 = 0;
  while ((v0 = v.session().slices(&first)) == 0) ASSERT_TRUE(v.frame());  // the blank views
  EXPECT_TRUE(allBlack(first));
  // Step by step: before 6 s nothing changes; at the scan, once.
  std::array<render::Image, 3> scan1;
  std::uint64_t vScan = 0;
  double tipAtScanY = 0.0;
  while (v.session().status().timeS < 12.0 && !v.session().status().finished) {
    ASSERT_TRUE(v.frame());
    std::array<render::Image, 3> now;
    const std::uint64_t ver = v.session().slices(&now);
    const viewer::LiveStatus st = v.session().status();
    const int scans = st.needle ? st.needle->controlScans : -1;
    if (scans == 0) {
      EXPECT_EQ(ver, v0);
      EXPECT_TRUE(allBlack(now));
    } else if (vScan == 0 && ver != v0) {
      vScan = ver;
      scan1 = now;
      tipAtScanY = st.tool.tipMm.y;
    } else if (vScan != 0) {
      EXPECT_EQ(ver, vScan) << "t = " << st.timeS;  // the needle moves, the slices stay
      EXPECT_TRUE(same(now, scan1)) << "t = " << st.timeS;
    }
  }
  ASSERT_NE(vScan, 0u) << "no scan shown";
  EXPECT_FALSE(allBlack(scan1));
  EXPECT_EQ(v.session().status().needle->controlScans, 1);
  EXPECT_GT(v.session().status().tool.tipMm.y, tipAtScanY);  // it moved on since the scan
  // The C key: one more scan at the next step, showing the needle where it is now.
  key(w, GLFW_KEY_C, 0, GLFW_PRESS, 0);
  std::array<render::Image, 3> scan2;
  std::uint64_t ver2 = vScan;
  while (ver2 == vScan && !v.session().status().finished) {
    ASSERT_TRUE(v.frame());
    ver2 = v.session().slices(&scan2);
  }
  EXPECT_EQ(ver2, vScan + 1);
  EXPECT_FALSE(same(scan2, scan1));
  EXPECT_EQ(v.session().status().needle->controlScans, 2);
}
