// What `ablate run` shows of an interior ablation (issue 18's focus and context): the zone is
// visible in the default scenario's final frame and the anatomy outside the cut is untouched,
// liver-rf's frame holds both the tumour's and the zone's colours, the automatic rule picks the
// cut per scene, and render.cutaway's errors name the field.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "ablate/images.hpp"
#include "ablate/io.hpp"
#include "scenario.hpp"
#include "session.hpp"
#include "shared_data.hpp"

using namespace ablate;
using namespace ablate::app;
namespace fs = std::filesystem;

namespace {

fs::path scenarioFile(const std::string& name) {
  return fs::path(ABLATE_SOURCE_DIR) / "scenarios" / name;
}

fs::path outDir(const std::string& name) {
  return fs::temp_directory_path() / ("ablate_cutaway_test_" + std::to_string(::getpid())) / name;
}

// Runs a scenario (frames at its size) and returns the output folder.
fs::path run(const Scenario& s) {
  const fs::path out = outDir(s.file.stem().string());
  fs::remove_all(out);
  RunOptions o;
  o.outDir = out;
  o.threads = 2;
  (void)runScenario(s, std::move(o));
  return out;
}

// The pixel box [x0, x1] × [y0, y1] of the projection of a world box (the camera's View
// arithmetic of engine/render/view.hpp, perspective).
struct PixelBox {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
};
PixelBox project(const render::Camera& c, int w, int h, const glm::dvec3& lo,
                 const glm::dvec3& hi) {
  const glm::dvec3 f = glm::normalize(c.targetMm - c.eyeMm);
  const glm::dvec3 r = glm::normalize(glm::cross(f, c.up));
  const glm::dvec3 u = glm::cross(r, f);
  const double halfH = std::tan(0.5 * c.fovDeg * M_PI / 180.0);
  const double halfW = halfH * double(w) / double(h);
  PixelBox b;
  for (int k = 0; k < 8; ++k) {
    const glm::dvec3 p((k & 1) != 0 ? hi.x : lo.x, (k & 2) != 0 ? hi.y : lo.y,
                       (k & 4) != 0 ? hi.z : lo.z);
    const glm::dvec3 v = p - c.eyeMm;
    const double z = glm::dot(v, f);
    const double px = (glm::dot(v, r) / z / halfW + 1.0) * 0.5 * double(w) - 0.5;
    const double py = (1.0 - glm::dot(v, u) / z / halfH) * 0.5 * double(h) - 0.5;
    b.x0 = std::min(b.x0, int(std::floor(px)));
    b.x1 = std::max(b.x1, int(std::ceil(px)));
    b.y0 = std::min(b.y0, int(std::floor(py)));
    b.y1 = std::max(b.y1, int(std::ceil(py)));
  }
  b.x0 = std::max(b.x0, 0);
  b.y0 = std::max(b.y0, 0);
  b.x1 = std::min(b.x1, w - 1);
  b.y1 = std::min(b.y1, h - 1);
  return b;
}

// The world box of the voxels labelled `label`.
std::pair<glm::dvec3, glm::dvec3> labelBoxMm(const LabelVolume& labels, int label) {
  const Grid& g = labels.grid();
  glm::dvec3 lo(1e300), hi(-1e300);
  for (int z = 0; z < g.size.z; ++z) {
    for (int y = 0; y < g.size.y; ++y) {
      for (int x = 0; x < g.size.x; ++x) {
        if (labels[g.linear(x, y, z)] == label) {
          const glm::dvec3 p = g.indexToWorld(glm::dvec3(x, y, z));
          lo = glm::min(lo, p);
          hi = glm::max(hi, p);
        }
      }
    }
  }
  return {lo, hi};
}

std::pair<glm::dvec3, glm::dvec3> labelBoxMm(const Case& c, int label) {
  return labelBoxMm(c.labels, label);
}

bool near(const glm::vec3& a, const glm::vec3& b, float tol) { return glm::length(a - b) < tol; }

}  // namespace

TEST(CutawayRun, TheAutomaticRuleCutsForInteriorToolsOnly) {
  // The paper's own scenes (surface beams) keep their look; a needle or a focus gets a box.
  for (const auto& [name, kind] : {std::pair{"layered-sphere.json", render::CutawayKind::None},
                                   std::pair{"hard-cube.json", render::CutawayKind::None},
                                   std::pair{"hifu-liver.json", render::CutawayKind::Box}}) {
    const Scenario s = parseScenario(scenarioFile(name));
    const Session session(s, {});
    EXPECT_EQ(session.cutawayKind(), kind) << name;
  }
  const Scenario liver = parseScenario(scenarioFile("liver-rf.json"));
  const Session b(liver, {});
  EXPECT_EQ(b.cutawayKind(), render::CutawayKind::Box);
  const render::Camera cam = scenarioCamera(liver, b.scenarioCase().ct.grid());
  const render::Cutaway box = b.cutaway(cam, std::nullopt);
  // The box holds the tumour with its margin.
  const auto [lo, hi] = labelBoxMm(b.scenarioCase(), b.scenarioCase().tumourLabel);
  const Grid& g = b.scenarioCase().ct.grid();
  const glm::dvec3 loI = g.worldToIndex(lo), hiI = g.worldToIndex(hi);
  for (int a3 = 0; a3 < 3; ++a3) {
    EXPECT_LT(box.boxLo[a3], std::min(loI[a3], hiI[a3]) - liver.score.marginMm / g.spacingMm[a3]);
    EXPECT_GT(box.boxHi[a3], std::max(loI[a3], hiI[a3]) + liver.score.marginMm / g.spacingMm[a3]);
  }
}

TEST(CutawayRun, BadCutawayNamesTheField) {
  std::ifstream in(scenarioFile("liver-rf.json"));
  nlohmann::json j = nlohmann::json::parse(in);
  j["render"]["cutaway"] = "slab";
  try {
    (void)parseScenario(j, "bad.json");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("render.cutaway"), std::string::npos) << e.what();
  }
}

// The zone is visible: inside the tumour's projected box the final frame differs from the
// t = 0 frame by a mean of at least 0.1 (mean over pixels of the mean |Δ| over R, G, B). And
// the cut removes nothing else: every pixel outside the projection of the cut-away box (the
// tumour's and the final zone's voxels grown by score.marginMm + CutawayPolicy's 2 mm pad, and a
// voxel more for the voxels' extent) is the pixel of the same run rendered with
// render.cutaway "none", and that region shows the head.
TEST(CutawayRun, DefaultScenarioFinalFrameShowsTheZone) {
  if (!fs::exists(fs::path(ABLATE_SOURCE_DIR) / "data/Cranium.inv3")) {
    if (ablate::testing::sharedDataRequired()) {
      FAIL() << "data/Cranium.inv3 missing: run cmake/setup-debian.sh";
    }
    GTEST_SKIP() << "data/Cranium.inv3 missing: run cmake/setup-debian.sh";
  }
  const Scenario s = parseScenario(scenarioFile("default.json"));
  const fs::path out = run(s);
  const render::Image t0 = images::readImage(out / "frame_00000.0s.png");
  const render::Image end = images::readImage(out / "frame_00720.0s.png");
  const Case c = loadCase(s);
  const auto [lo, hi] = labelBoxMm(c, c.tumourLabel);
  const render::Camera camera = scenarioCamera(s, c.ct.grid());
  const PixelBox b = project(camera, end.width, end.height, lo, hi);
  ASSERT_GT(b.x1 - b.x0, 10);
  double sum = 0.0;
  for (int y = b.y0; y <= b.y1; ++y) {
    for (int x = b.x0; x <= b.x1; ++x) {
      const glm::vec4 d = glm::abs(end.at(x, y) - t0.at(x, y));
      sum += (double(d.r) + double(d.g) + double(d.b)) / 3.0;
    }
  }
  const double mean = sum / double((b.x1 - b.x0 + 1) * (b.y1 - b.y0 + 1));
  std::cout << "mean |final - t0| in the tumour's box: " << mean << "\n";
  EXPECT_GE(mean, 0.1);

  // The cut-away box at the end: tumour ∪ zone (ablation.nrrd), grown.
  const LabelVolume zone = io::readLabels(out / "ablation.nrrd").labels;
  ASSERT_EQ(zone.grid().size, c.ct.grid().size);
  const auto [zLo, zHi] = labelBoxMm(zone, 1);
  const glm::dvec3 voxel = c.ct.grid().spacingMm;
  const glm::dvec3 pad = glm::dvec3(s.score.marginMm + 2.0) + voxel;
  const PixelBox cut = project(camera, end.width, end.height, glm::min(lo, zLo) - pad,
                               glm::max(hi, zHi) + pad);
  nlohmann::json j = nlohmann::json::parse(std::ifstream(scenarioFile("default.json")));
  j["render"]["cutaway"] = "none";
  j["render"]["framesAtS"] = {720};  // the final frame only
  j["render"]["slices"] = false;
  const fs::path plainOut = run(parseScenario(j, scenarioFile("default-no-cut.json")));
  const render::Image plain = images::readImage(plainOut / "frame_00720.0s.png");
  ASSERT_EQ(plain.width, end.width);
  std::size_t outside = 0, differ = 0, head = 0;
  const glm::vec4 corner = plain.at(0, 0);
  for (int y = 0; y < end.height; ++y) {
    for (int x = 0; x < end.width; ++x) {
      if (x >= cut.x0 && x <= cut.x1 && y >= cut.y0 && y <= cut.y1) {
        continue;
      }
      ++outside;
      differ += end.at(x, y) != plain.at(x, y) ? 1 : 0;
      head += glm::length(plain.at(x, y) - corner) > 0.1F ? 1 : 0;
    }
  }
  std::cout << "outside the cut's box: " << outside << " pixels, " << head << " of the head, "
            << differ << " differ from the frame without a cut\n";
  EXPECT_GT(outside, std::size_t(end.width * end.height) / 2);
  EXPECT_GT(head, 10000U);
  EXPECT_EQ(differ, 0U);
  fs::remove_all(out);
  fs::remove_all(plainOut);
}

// Both the tumour's and the zone's colours appear in liver-rf's final frame: pixels whose
// chromaticity (the colour's direction, free of shading's brightness) is within 0.12 of the
// viable or ablated tumour's, or of the zone's; at t = 0 no pixel passes for the zone.
TEST(CutawayRun, LiverRfFinalFrameShowsTumourAndZone) {
  const Scenario s = parseScenario(scenarioFile("liver-rf.json"));
  const fs::path out = run(s);
  const render::Cutaway ref;  // the colours the run uses
  const auto count = [&](const render::Image& img, std::size_t& tumourPx, std::size_t& zonePx) {
    for (const glm::vec4& p : img.pixels) {
      const glm::vec3 c(p);
      if (glm::length(c) < 0.15F) continue;
      const glm::vec3 n = glm::normalize(c);
      tumourPx += near(n, glm::normalize(ref.tumourColor), 0.12F) ||
                          near(n, glm::normalize(ref.ablatedTumourColor), 0.12F)
                      ? 1
                      : 0;
      zonePx += near(n, glm::normalize(ref.zoneColor), 0.12F) ? 1 : 0;
    }
  };
  std::size_t tumourPx = 0, zonePx = 0, tumour0 = 0, zone0 = 0;
  count(images::readImage(out / "frame_00720.0s.png"), tumourPx, zonePx);
  count(images::readImage(out / "frame_00000.0s.png"), tumour0, zone0);
  std::cout << "tumour-coloured pixels " << tumourPx << ", zone-coloured " << zonePx
            << " (t = 0: " << tumour0 << ", " << zone0 << ")\n";
  EXPECT_GT(tumourPx, 100U);
  EXPECT_GT(zonePx, 100U);
  EXPECT_GT(tumour0, 100U);  // the tumour is there from the start ...
  EXPECT_LT(zone0, 10U);     // ... the zone is not, and the anatomy does not pass for it
  // The focus frame shows the same end from closer: both colours, each on several times the
  // pixels, and report.html shows it.
  std::size_t tumourFocus = 0, zoneFocus = 0;
  count(images::readImage(out / "focus_frame.png"), tumourFocus, zoneFocus);
  std::cout << "focus frame: tumour-coloured " << tumourFocus << ", zone-coloured " << zoneFocus
            << "\n";
  EXPECT_GT(tumourFocus, 3 * tumourPx);
  EXPECT_GT(zoneFocus, 3 * zonePx);
  std::ifstream html(out / "report.html");
  const std::string page((std::istreambuf_iterator<char>(html)), {});
  EXPECT_NE(page.find("the cut-away around the tumour and the zone"), std::string::npos);
  fs::remove_all(out);
}

// Without a cut-away box (the paper's scenes) there is no focus frame.
TEST(CutawayRun, NoFocusFrameWithoutABox) {
  const Scenario s = parseScenario(scenarioFile("layered-sphere.json"));
  const fs::path out = run(s);
  EXPECT_TRUE(fs::exists(out / "report.json"));
  EXPECT_FALSE(fs::exists(out / "focus_frame.png"));
  fs::remove_all(out);
}
