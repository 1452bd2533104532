// The needle through `ablate run` (runScenario, and the executable where the CLI matters):
// lengths in a cylinder of known radius, re-insertions, the pivot cone, critical punctures,
// control scans and their dose, record/replay, and files without the key unchanged.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <glm/geometric.hpp>
#include <gtest/gtest.h>

#include "scenario.hpp"
#include "session.hpp"
#include "temp_dir.hpp"

using namespace ablate;
using namespace ablate::app;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kTempPrefix = "ablate_needle_run";

// The liver phantom at 64 voxels of 1.5 mm with a vessel of radius 6 mm along z at
// (x, y) = (-9.6, 20.12) mm (phantoms.hpp: tumour centre (-9.6, -2.88, 3.84), radius 12,
// gap 5). The body's surface on the line x = -9.6, z = -20 lies near y = -30.2 mm.
constexpr double kSpacingMm = 1.5;
constexpr double kVesselRadiusMm = 6.0;
constexpr double kVesselX = -9.6;
constexpr double kVesselY = -2.88 + 12.0 + 5.0 + kVesselRadiusMm;

json baseScenario(const json& device, const json& needle) {
  json s = json::parse(R"({"volume": {"phantom": "liver", "sizeVoxels": 64, "spacingMm": 1.5,
      "vesselRadiusMm": 6.0, "vesselGapMm": 5.0},
    "tissues": {"preset": "rf-liver"},
    "beam": {"type": "needle", "tipLengthMm": 10, "rays": 60},
    "simulation": {"dtS": 1.0, "durationS": 20.0},
    "render": {"widthPx": 16, "slices": false},
    "score": {"tumour": "tumour", "critical": ["vessel"]}})");
  s["device"] = device;
  if (!needle.is_null()) {
    s["needle"] = needle;
  }
  return s;
}

json key(double t, const glm::dvec3& tip, const glm::dvec3& dir, bool on = false) {
  return {{"timeS", t}, {"tipMm", {tip.x, tip.y, tip.z}}, {"direction", {dir.x, dir.y, dir.z}},
          {"energyOn", on}, {"powerW", 20.0}};
}
json script(const json& keys) { return {{"type", "scripted"}, {"keyframes", keys}}; }

fs::path writeScenario(const fs::path& dir, const json& s, const std::string& name = "s.json") {
  std::ofstream(dir / name) << s.dump(2);
  return dir / name;
}

RunResult run(const fs::path& file, std::optional<fs::path> record = std::nullopt,
              std::optional<double> durationS = std::nullopt) {
  RunOptions o;
  o.writeOutputs = false;
  o.recordTo = std::move(record);
  o.durationS = durationS;
  return runScenario(parseScenario(file), std::move(o));
}

// Along +y through the vessel at height z, entering from outside the body.
json straightIn(double zMm, double xMm = kVesselX, double tipYMm = 28.0) {
  const glm::dvec3 y(0.0, 1.0, 0.0);
  return json::array({key(0.0, {xMm, -40.0, zMm}, y), key(10.0, {xMm, tipYMm, zMm}, y)});
}

json constrained(double toleranceMm = 2.0, double pivotDeg = 20.0) {
  return {{"constrained", true}, {"lateralToleranceMm", toleranceMm}, {"maxPivotDeg", pivotDeg},
          {"skinHu", -300.0}};
}

int runCli(const std::string& args) {
  const std::string cmd = std::string(ABLATE_EXE) + " " + args + " > /dev/null 2>&1";
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace

TEST(NeedleRun, LengthInsideACylinderIsItsChordWithinOneVoxel) {
  const fs::path dir = ablate::testing::freshTempDir(kTempPrefix, "chord");
  // Through the axis (chord 2r) and 3 mm off it (chord 2·sqrt(r² − 9)), through `ablate run`.
  for (const double offMm : {0.0, 3.0}) {
    SCOPED_TRACE(offMm);
    const fs::path sc =
        writeScenario(dir, baseScenario(script(straightIn(-20.0, kVesselX + offMm)), constrained()));
    ASSERT_EQ(runCli("run " + sc.string() + " --out " + (dir / "out").string() + " --quiet"), 0);
    const json r = json::parse(std::ifstream(dir / "out" / "report.json"));
    const json& n = r.at("needle");
    const double chordMm = 2.0 * std::sqrt(kVesselRadiusMm * kVesselRadiusMm - offMm * offMm);
    EXPECT_NEAR(n.at("structuresCrossed").at("vessel").get<double>(), chordMm, kSpacingMm);
    EXPECT_EQ(n.at("insertions"), 1);
    EXPECT_EQ(n.at("repositionings"), 0);
    // The entry is on the body's surface, the track runs to the tip at y = 28.
    const double entryY = n.at("entryMm")[1].get<double>();
    EXPECT_NEAR(entryY, -30.2, kSpacingMm);
    EXPECT_NEAR(n.at("trackLengthMm").get<double>(), 28.0 - entryY, 1e-9);
  }
}

TEST(NeedleRun, LateralSlipBeyondTheToleranceIsOneReinsertionAndWithinItNone) {
  const fs::path dir = ablate::testing::freshTempDir(kTempPrefix, "slip");
  const glm::dvec3 y(0.0, 1.0, 0.0);
  for (const double slipMm : {1.5, 3.0}) {
    SCOPED_TRACE(slipMm);
    const json keys = json::array({key(0.0, {kVesselX, -40.0, -20.0}, y),
                                   key(8.0, {kVesselX, 0.0, -20.0}, y),
                                   key(10.0, {kVesselX + slipMm, 0.0, -20.0}, y),
                                   key(14.0, {kVesselX + slipMm, 8.0, -20.0}, y)});
    const json n = run(writeScenario(dir, baseScenario(script(keys), constrained(2.0))))
                       .report.at("needle");
    const int expected = slipMm > 2.0 ? 1 : 0;
    EXPECT_EQ(n.at("repositionings"), expected);
    EXPECT_EQ(n.at("insertions"), 1 + expected);
    // Within the tolerance the tip stays on the first track's line (x unchanged).
    if (expected == 0) {
      EXPECT_DOUBLE_EQ(n.at("entryMm")[0].get<double>(), kVesselX);
    } else {
      EXPECT_NEAR(n.at("entryMm")[0].get<double>(), kVesselX + slipMm, 1e-9);
    }
  }
}

TEST(NeedleRun, ThePivotConeHoldsForEveryStep) {
  const fs::path dir = ablate::testing::freshTempDir(kTempPrefix, "pivot");
  // Inserted along +y, then the device turns 30° about the entry (tip and direction together).
  const double maxDeg = 10.0;
  const glm::dvec3 y(0.0, 1.0, 0.0);
  const double a = 30.0 * 3.14159265358979323846 / 180.0;
  const glm::dvec3 turned(std::sin(a), std::cos(a), 0.0);
  const glm::dvec3 entry(kVesselX, -30.2, -20.0);
  const json keys = json::array({key(0.0, {kVesselX, -40.0, -20.0}, y),
                                 key(6.0, entry + 20.0 * y, y),
                                 key(12.0, entry + 20.0 * turned, turned)});
  const fs::path sc = writeScenario(dir, baseScenario(script(keys), constrained(2.0, maxDeg)));
  const Scenario s = parseScenario(sc);
  SessionOptions so;
  Session session(s, std::move(so));
  std::optional<glm::dvec3> axis;
  double largestDeg = 0.0;
  for (std::int64_t k = 0; k < session.stepsTotal(); ++k) {
    const SessionStepper::Step st = session.stepper().step();
    const NeedlePose& p = session.stepper().needle()->pose();
    if (!p.inserted) {
      continue;
    }
    if (!axis) {
      axis = p.axis;
    }
    const glm::dvec3 d = st.sample.state.direction();
    const double deg = std::acos(std::clamp(glm::dot(d, *axis), -1.0, 1.0)) * 180.0 /
                       3.14159265358979323846;
    EXPECT_LE(deg, maxDeg + 1e-9) << "step " << k;
    largestDeg = std::max(largestDeg, deg);
    // The constrained tip lies on the shaft from the entry.
    const glm::dvec3 r = st.sample.state.tipMm - p.entryMm;
    EXPECT_NEAR(glm::length(r - glm::dot(r, d) * d), 0.0, 1e-9) << "step " << k;
  }
  ASSERT_TRUE(axis.has_value());
  EXPECT_NEAR(largestDeg, maxDeg, 1e-6);  // the turn reached the cone's edge and stopped there
  const NeedleReport n = session.stepper().needle()->report();
  EXPECT_EQ(n.insertions, 1);  // a pivot about the entry is no re-insertion
}

TEST(NeedleRun, CriticalPuncturesCountTheCriticalLabelAndNothingElse) {
  const fs::path dir = ablate::testing::freshTempDir(kTempPrefix, "critical");
  // Through the vessel (critical): one puncture, however many poses the shaft stays in it.
  const json through =
      run(writeScenario(dir, baseScenario(script(straightIn(-20.0)), constrained())))
          .report.at("needle");
  EXPECT_EQ(through.at("criticalPunctures"), 1);
  ASSERT_EQ(through.at("punctures").size(), 1u);
  EXPECT_EQ(through.at("punctures")[0].at("structure"), "vessel");
  EXPECT_NEAR(through.at("punctures")[0].at("pointMm")[1].get<double>(),
              kVesselY - kVesselRadiusMm, kSpacingMm);
  // Through the liver and the tumour but stopping before the vessel: none.
  const json before = run(writeScenario(dir, baseScenario(script(straightIn(3.84, kVesselX, 8.0)),
                                                          constrained())))
                          .report.at("needle");
  EXPECT_GT(before.at("structuresCrossed").at("tumour").get<double>(), 10.0);
  EXPECT_GT(before.at("structuresCrossed").at("liver").get<double>(), 0.0);
  EXPECT_FALSE(before.at("structuresCrossed").contains("vessel"));
  EXPECT_EQ(before.at("criticalPunctures"), 0);
  // The vessel crossed, but not named critical: no puncture.
  json plain = baseScenario(script(straightIn(-20.0)), constrained());
  plain["score"]["critical"] = json::array();
  const json notCritical = run(writeScenario(dir, plain)).report.at("needle");
  EXPECT_GT(notCritical.at("structuresCrossed").at("vessel").get<double>(), 10.0);
  EXPECT_EQ(notCritical.at("criticalPunctures"), 0);
}

TEST(NeedleRun, ScriptedControlScansAreCountedWithTheStatedDose) {
  const fs::path dir = ablate::testing::freshTempDir(kTempPrefix, "scans");
  json needle = constrained();
  needle["scansAtS"] = {4.0, 7.0, 8.0};  // 8 s: the next step after 7 s (one poll apart)
  needle["ctdiVolMGy"] = 12.5;
  needle["scanSlices"] = 8;
  needle["scanSliceThicknessMm"] = 1.25;
  const json n =
      run(writeScenario(dir, baseScenario(script(straightIn(-20.0)), needle))).report.at("needle");
  EXPECT_EQ(n.at("controlScans"), 3);
  // DLP = CTDIvol · N · T = 12.5 mGy · 1 cm per scan.
  EXPECT_NEAR(n.at("doseLengthProductMGyCm").get<double>(), 3 * 12.5 * 8 * 1.25 / 10.0, 1e-12);
  ASSERT_EQ(n.at("scans").size(), 3u);
  EXPECT_DOUBLE_EQ(n.at("scans")[0].at("timeS").get<double>(), 4.0);
  EXPECT_DOUBLE_EQ(n.at("scans")[1].at("timeS").get<double>(), 7.0);
  EXPECT_DOUBLE_EQ(n.at("scans")[2].at("timeS").get<double>(), 9.0);  // 8 s was taken by 7 s
  // The slab is centred on the tip at the scan: at 4 s, y = -40 + 68 · 4/10.
  EXPECT_NEAR(n.at("scans")[0].at("centreMm")[2].get<double>(), -20.0, 1e-9);
  EXPECT_NEAR(n.at("scans")[0].at("toMm").get<double>() - n.at("scans")[0].at("fromMm").get<double>(),
              10.0, 1e-12);
  // Without scans: none, and no dose.
  const json none = run(writeScenario(dir, baseScenario(script(straightIn(-20.0)), constrained())))
                        .report.at("needle");
  EXPECT_EQ(none.at("controlScans"), 0);
  EXPECT_EQ(none.at("doseLengthProductMGyCm").get<double>(), 0.0);
}

TEST(NeedleRun, RecordThenReplayGivesTheSameNeedleFieldsAndStateHash) {
  const fs::path dir = ablate::testing::freshTempDir(kTempPrefix, "replay");
  json needle = constrained();
  needle["scansAtS"] = {3.0, 9.0};
  const glm::dvec3 y(0.0, 1.0, 0.0);
  const json keys = json::array({key(0.0, {kVesselX, -40.0, -20.0}, y),
                                 key(8.0, {kVesselX, 0.0, -20.0}, y),
                                 key(10.0, {kVesselX + 3.0, 0.0, -20.0}, y),
                                 key(14.0, {kVesselX + 3.0, 26.0, -20.0}, y, true)});
  const fs::path live = writeScenario(dir, baseScenario(script(keys), needle), "live.json");
  const RunResult a = run(live, dir / "session.jsonl");
  ASSERT_TRUE(fs::exists(dir / "session.jsonl"));
  // The replay's scenario has no scansAtS: the scans come from the recorded stream.
  const fs::path replay = writeScenario(
      dir, baseScenario({{"type", "recording"}, {"path", "session.jsonl"}}, constrained()),
      "replay.json");
  const RunResult b = run(replay);
  EXPECT_EQ(a.report.at("needle"), b.report.at("needle"));
  EXPECT_EQ(a.report.at("stateHash"), b.report.at("stateHash"));
  EXPECT_EQ(a.report.at("needle").at("controlScans"), 2);
  EXPECT_EQ(a.report.at("needle").at("repositionings"), 1);
  EXPECT_GT(a.report.at("needle").at("criticalPunctures").get<int>(), 0);
  EXPECT_DOUBLE_EQ(a.report.at("needle").at("timeToFirstEnergyS").get<double>(), 14.0);
  EXPECT_GT(a.report.at("energy").at("emittedJ").get<double>(), 0.0);
}

TEST(NeedleRun, FilesWithoutTheKeyAreUnchanged) {
  const fs::path dir = ablate::testing::freshTempDir(kTempPrefix, "unchanged");
  // A library scenario run as it is gives the stateHash main gave before the key existed
  // (97e3b4a: `ablate run scenarios/hifu-liver.json --duration 5`), and has no needle object.
  const fs::path lib = fs::path(ABLATE_SOURCE_DIR) / "scenarios" / "hifu-liver.json";
  const double durationS = 5.0;
  const RunResult r = run(lib, std::nullopt, durationS);
  EXPECT_EQ(r.report.at("stateHash"), "44a1371e294a3f80");
  EXPECT_FALSE(r.report.contains("needle"));
  // An unconstrained needle only measures: the beam follows the same poses.
  json j = json::parse(std::ifstream(lib));
  const fs::path copy = writeScenario(dir, j, "plain.json");
  j["needle"] = {{"constrained", false}};
  const fs::path measured = writeScenario(dir, j, "measured.json");
  // Relative paths in the library file resolve against its folder; this one has none.
  ASSERT_FALSE(j.at("volume").contains("path"));
  const RunResult plain = run(copy, std::nullopt, durationS);
  const RunResult m = run(measured, std::nullopt, durationS);
  EXPECT_EQ(plain.report.at("stateHash"), r.report.at("stateHash"));
  EXPECT_EQ(m.report.at("stateHash"), r.report.at("stateHash"));
  EXPECT_EQ(m.report.at("energy"), r.report.at("energy"));
  EXPECT_TRUE(m.report.contains("needle"));
}

TEST(NeedleRun, ValidateNamesTheNeedleField) {
  const fs::path dir = ablate::testing::freshTempDir(kTempPrefix, "validate");
  json bad = baseScenario(script(straightIn(-20.0)), constrained());
  bad["needle"]["skinLabel"] = "skin";
  EXPECT_THROW((void)parseScenario(writeScenario(dir, bad)), InputError);
  try {
    (void)parseScenario(writeScenario(dir, bad));
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("needle.skinLabel"), std::string::npos) << e.what();
  }
  json tol = baseScenario(script(straightIn(-20.0)), constrained(-1.0));
  try {
    (void)parseScenario(writeScenario(dir, tol));
    ADD_FAILURE() << "negative tolerance accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("needle.lateralToleranceMm"), std::string::npos)
        << e.what();
  }
  json unknown = baseScenario(script(straightIn(-20.0)), constrained());
  unknown["needle"]["maxPivot"] = 5;
  try {
    (void)parseScenario(writeScenario(dir, unknown));
    ADD_FAILURE() << "unknown key accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("needle.maxPivot"), std::string::npos) << e.what();
  }
  json guided = baseScenario(script(straightIn(-20.0)), nullptr);
  guided["render"]["guidance"] = "ct";
  try {
    (void)parseScenario(writeScenario(dir, guided));
    ADD_FAILURE() << "CT guidance without a needle accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("render.guidance"), std::string::npos) << e.what();
  }
  guided["needle"] = constrained();
  EXPECT_EQ(parseScenario(writeScenario(dir, guided)).render.guidance, Guidance::Ct);
  // A skin label the case lacks: `ablate validate` loads the case and names the field.
  json label = baseScenario(script(straightIn(-20.0)), {{"skinLabel", "skin"}});
  const fs::path lf = writeScenario(dir, label, "label.json");
  EXPECT_EQ(runCli("validate " + lf.string()), 2);
  label["needle"]["skinLabel"] = "body";
  writeScenario(dir, label, "label.json");
  EXPECT_EQ(runCli("validate " + lf.string()), 0);
}
