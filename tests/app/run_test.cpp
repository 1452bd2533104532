// The main job end to end: every library scenario runs (scaled down) and writes a complete
// report; runs are reproducible across repeats, thread counts and record/replay.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "cli_support.hpp"

#include "scenario.hpp"
#include "session.hpp"
#include "temp_dir.hpp"
#include "shared_data.hpp"

using namespace ablate;
using namespace ablate::app;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

fs::path tempDir(const std::string& name) {
  return ablate::testing::freshTempDir("ablate_run_test", name);
}

void expectCompleteReport(const json& r, const std::string& what) {
  for (const char* k : {"emittedJ", "absorbedJ", "escapedJ", "cutoffJ"})
    EXPECT_TRUE(r.at("energy").contains(k)) << what << k;
  const auto& e = r.at("energy");
  const double emitted = e.at("emittedJ").get<double>();
  EXPECT_NEAR(emitted - e.at("absorbedJ").get<double>() - e.at("escapedJ").get<double>() -
                  e.at("cutoffJ").get<double>(),
              0.0, 1e-9 * std::max(1.0, emitted))
      << what;
  EXPECT_TRUE(r.contains("ablatedMl")) << what;
  const auto& s = r.at("score");
  for (const char* k : {"tumourMl", "tumourAblatedMl", "coverage", "residualTumourMl",
                        "minMarginMm", "marginHistogram", "healthyAblatedMl", "structures"})
    EXPECT_TRUE(s.contains(k)) << what << ": score." << k;
  EXPECT_NEAR(s.at("tumourAblatedMl").get<double>() + s.at("healthyAblatedMl").get<double>(),
              r.at("ablatedMl").get<double>(),
              1e-9 * std::max(1.0, r.at("ablatedMl").get<double>()))
      << what;
  EXPECT_GE(s.at("coverage").get<double>(), 0.0);
  EXPECT_LE(s.at("coverage").get<double>(), 1.0);
  for (const char* k : {"depositMsPerStep", "renderMsPerFrame", "steps", "threads"})
    EXPECT_TRUE(r.at("timing").contains(k)) << what << k;
  EXPECT_EQ(r.at("stateHash").get<std::string>().size(), 16u) << what;
}

RunResult runSmall(const fs::path& scenario, const fs::path& out, int threads = 1,
                   bool write = true, std::optional<fs::path> record = std::nullopt) {
  Scenario s = parseScenario(scenario);
  RunOptions o;
  o.outDir = out;
  o.threads = threads;
  o.writeOutputs = write;
  o.durationS = 3.0 * s.dtS;
  o.renderSizePx = 48;
  o.recordTo = std::move(record);
  return runScenario(s, std::move(o));
}

bool needsHeadCt(const fs::path& scenario) {
  const json j = json::parse(std::ifstream(scenario));
  return j.at("volume").contains("path") &&
         j["volume"]["path"].get<std::string>().find("Cranium.inv3") != std::string::npos;
}

fs::path smallLiverScenario(const fs::path& dir, const std::string& deviceJson) {
  const fs::path p = dir / "small.json";
  std::ofstream(p) << R"({"volume": {"phantom": "liver", "sizeVoxels": 48, "spacingMm": 3.0},
    "tissues": {"preset": "rf-liver"},
    "beam": {"type": "needle", "tipLengthMm": 12, "rays": 300},
    "device": )" << deviceJson
                   << R"(,
    "simulation": {"dtS": 2.0, "durationS": 40.0},
    "render": {"widthPx": 32, "slices": false},
    "score": {"tumour": "tumour", "critical": ["vessel"]}})";
  return p;
}
const char* kScript = R"({"type": "scripted", "keyframes": [
      {"timeS": 0, "tipMm": [-14.4, -4.3, 12.0], "direction": [0, 0.2, 1], "energyOn": true, "powerW": 60},
      {"timeS": 20, "tipMm": [-12.0, -4.3, 12.0], "direction": [0, 0, 1], "energyOn": false, "powerW": 60},
      {"timeS": 26, "tipMm": [-12.0, -2.0, 12.0], "direction": [0.1, 0, 1], "energyOn": true, "powerW": 45}]})";

}  // namespace

TEST(Run, EveryLibraryScenarioProducesACompleteReport) {
  int ran = 0;
  for (const auto& e : fs::directory_iterator(fs::path(ABLATE_SOURCE_DIR) / "scenarios")) {
    if (e.path().extension() != ".json" || e.path().filename() == "scenario.schema.json") continue;
    if (needsHeadCt(e.path()) && !fs::exists(fs::path(ABLATE_SOURCE_DIR) / "data/Cranium.inv3")) {
      if (ablate::testing::sharedDataRequired())
        ADD_FAILURE() << "data/Cranium.inv3 missing: run cmake/setup-debian.sh";
      continue;
    }
    if (const json j = json::parse(std::ifstream(e.path()));
        j.at("volume").contains("path") &&
        !fs::exists(e.path().parent_path() / j["volume"]["path"].get<std::string>())) {
      if (ablate::testing::sharedDataRequired())
        ADD_FAILURE() << e.path().filename() << ": its CT is missing (../shared/data)";
      continue;  // a library case on the shared data, in a clone without it
    }
    SCOPED_TRACE(e.path().filename().string());
    const fs::path out = tempDir(e.path().stem().string());
    const RunResult r = runSmall(e.path(), out);
    expectCompleteReport(r.report, e.path().filename().string());
    const bool bioheat = r.report.at("physics").at("model") == "bioheat";
    if (bioheat) {
      // The heat comes from the bioheat tier's electrode or power field.
      EXPECT_GT(r.report.at("thermal").at("deliveredJ").get<double>(), 0.0);
      for (const char* f : {"temperature.nrrd", "damage.nrrd"})
        EXPECT_TRUE(fs::exists(out / f)) << f;
    } else {
      EXPECT_EQ(r.report.at("physics").at("model"), "energy");
      EXPECT_FALSE(r.report.contains("thermal"));
      // A needle case places the needle first: no energy in the first steps.
      const bool placing = r.report.contains("needle") &&
                           r.report["needle"].at("timeToFirstEnergyS").is_null();
      if (placing) {
        EXPECT_EQ(r.report.at("energy").at("emittedJ").get<double>(), 0.0);
      } else {
        EXPECT_GT(r.report.at("energy").at("absorbedJ").get<double>(), 0.0);
      }
    }
    if (r.report.contains("needle")) {
      for (const char* k : {"entryMm", "insertions", "repositionings", "trackLengthMm",
                            "structuresCrossed", "criticalPunctures", "controlScans",
                            "doseLengthProductMGyCm", "timeToFirstEnergyS"})
        EXPECT_TRUE(r.report["needle"].contains(k)) << "needle." << k;
    }
    for (const char* f :
         {"report.json", "ablation.nrrd", "energy.nrrd", "timeline.csv", "timeline.png"})
      EXPECT_TRUE(fs::exists(out / f)) << f;
    const json onDisk = json::parse(std::ifstream(out / "report.json"));
    EXPECT_EQ(onDisk.at("stateHash"), r.report.at("stateHash"));
    ++ran;
  }
  EXPECT_GE(ran, 5);
}

TEST(Run, SameStateHashTwiceAndForOneAndTwoThreads) {
  const fs::path dir = tempDir("repeat");
  const fs::path sc = smallLiverScenario(dir, kScript);
  const std::string h1 = runSmall(sc, dir / "a", 1, false).report.at("stateHash");
  const std::string h2 = runSmall(sc, dir / "b", 1, false).report.at("stateHash");
  const std::string h3 = runSmall(sc, dir / "c", 2, false).report.at("stateHash");
  EXPECT_EQ(h1, h2);
  EXPECT_EQ(h1, h3);
}

TEST(Run, RecordedScriptReplaysToTheSameStateHash) {
  const fs::path dir = tempDir("replay");
  const fs::path rec = dir / "session.jsonl";
  const fs::path sc = smallLiverScenario(dir, kScript);
  Scenario s = parseScenario(sc);
  RunOptions o;
  o.writeOutputs = false;
  o.recordTo = rec;
  const RunResult live = runScenario(s, std::move(o));
  ASSERT_TRUE(fs::exists(rec));
  const fs::path replay =
      smallLiverScenario(dir, R"({"type": "recording", "path": "session.jsonl"})");
  RunOptions o2;
  o2.writeOutputs = false;
  const RunResult again = runScenario(parseScenario(replay), std::move(o2));
  EXPECT_EQ(live.report.at("stateHash"), again.report.at("stateHash"));
  EXPECT_GT(live.report.at("energy").at("emittedJ").get<double>(), 0.0);
  EXPECT_EQ(live.report.at("energy"), again.report.at("energy"));
}

using ablate::test::CliExit;
using ablate::test::runCli;

TEST(Cli, BadScenarioExitsWithTwoNamingFileAndField) {
  const fs::path dir = tempDir("cli");
  const fs::path bad = dir / "bad.json";
  std::ofstream(bad) << R"({"volume": {"phantom": "slab"}, "tissues": {"preset": "paper-heat"},
    "beam": {"type": "parallel", "radiusMm": 5, "profile": "gausian"},
    "device": {"type": "scripted", "keyframes": [{"timeS": 0, "tipMm": [0,0,-40], "direction": [0,0,1]}]},
    "simulation": {"durationS": 2}})";
  for (const char* cmd : {"run", "validate"}) {
    const std::string out = std::string(cmd) == "run" ? " --out " + (dir / "out").string() : "";
    const CliExit e = runCli(std::string(cmd) + " " + bad.string() + out);
    EXPECT_EQ(e.code, 2) << cmd << ": " << e.err;
    EXPECT_NE(e.err.find("bad.json: beam.profile: unknown value \"gausian\""), std::string::npos)
        << e.err;
    EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << "one clear error: " << e.err;
  }
  const CliExit usage = runCli("run " + bad.string() + " --no-such-flag");
  EXPECT_EQ(usage.code, 2) << usage.err;
  const CliExit missing = runCli("run " + (dir / "nope.json").string());
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("nope.json: cannot open the file"), std::string::npos) << missing.err;
}

TEST(Cli, ValidateAcceptsAGoodScenario) {
  const fs::path dir = tempDir("cli-ok");
  const CliExit e = runCli("validate " + smallLiverScenario(dir, kScript).string());
  EXPECT_EQ(e.code, 0) << e.err;
}
