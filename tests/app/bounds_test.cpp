// Issue 19, classes 4, 6 and 7: every cap on time and memory is an exit-2 error naming the
// field and the cap; `validate` refuses exactly what `run` refuses, with the same message;
// errors name the JSON path as written; command-line options are checked by name.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_support.hpp"

namespace {
namespace fs = std::filesystem;
using ablate::test::CliExit;
using ablate::test::runCli;
using ::testing::HasSubstr;
using ::testing::Not;

fs::path dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("ablate_bounds_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

// A small scenario that runs in well under a second, with `patch` merged in (RFC 7386: null
// removes a key, arrays are replaced whole).
fs::path scenario(const std::string& name, const nlohmann::json& patch) {
  nlohmann::json s = nlohmann::json::parse(R"({
    "volume": {"phantom": "slab", "sizeVoxels": 24}, "tissues": {"preset": "paper-heat"},
    "beam": {"type": "parallel", "radiusMm": 4},
    "device": {"type": "scripted", "keyframes": [
      {"timeS": 0, "tipMm": [0, 0, -30], "direction": [0, 0, 1], "energyOn": true, "powerW": 10}]},
    "simulation": {"dtS": 1, "durationS": 2},
    "render": {"widthPx": 16, "framesAtS": []}})");
  s.merge_patch(patch);
  const fs::path p = dir() / (name + ".json");
  std::ofstream(p) << s.dump(1);
  return p;
}

nlohmann::json keyframe(const std::string& key, const nlohmann::json& value) {
  nlohmann::json k = {{"timeS", 0},        {"tipMm", {0, 0, -30}}, {"direction", {0, 0, 1}},
                      {"energyOn", true}, {"powerW", 10}};
  k[key] = value;
  return {{"device", {{"keyframes", nlohmann::json::array({k})}}}};
}

struct BadCase {
  std::string name;
  nlohmann::json patch;
  std::string message;  // expected after "FILE: "
};

}  // namespace

TEST(Bounds, ValidateAndRunRefuseEachBadScenarioWithTheSameMessage) {
  const fs::path garbage = dir() / "garbage.jsonl";
  std::ofstream(garbage) << "garbage\n";
  const std::vector<BadCase> cases = {
      {"steps", {{"simulation", {{"dtS", 1e-9}, {"durationS", 720}}}},
       "simulation.durationS: durationS / dtS = 720000000000 steps is over the cap of 1000000 steps"},
      {"ray_spacing", {{"beam", {{"raySpacingMm", 1e-6}}}},
       "beam.raySpacingMm: about 5.02655e+13 rays a step"},
      {"ray_spacing_wide", {{"beam", {{"radiusMm", 1e4}, {"raySpacingMm", 0.01}}}},
       "beam.raySpacingMm: about 3.14159e+12 rays a step (aperture over raySpacingMm 0.01 mm) is "
       "over the cap of 1048576 rays"},
      {"rays", {{"beam", {{"type", "needle"}, {"radiusMm", nullptr}, {"tipLengthMm", 10},
                           {"rays", 2000000}}}},
       "beam.rays: must lie in [1, 1048576], got 2000000"},
      {"voxels", {{"volume", {{"sizeVoxels", 1024}}}},
       "volume.sizeVoxels: must lie in [8, 512], got 1024"},
      {"frame_side", {{"render", {{"widthPx", 8192}}}},
       "render.widthPx: must lie in [8, 4096], got 8192"},
      {"frame_pixels", {{"render", {{"widthPx", 4096}, {"heightPx", 2048}}}},
       "render.widthPx: 4096 × 2048 pixels a frame is over the cap of 4194304 pixels"},
      {"slice_side", {{"render", {{"slices", {{"sizePx", 8192}}}}}},
       "render.slices.sizePx: must lie in [16, 4096], got 8192"},
      {"frames", {{"render", {{"framesAtS", [] {
                     std::vector<double> t(10001);
                     for (std::size_t i = 0; i < t.size(); ++i) t[i] = 1e-4 * double(i);
                     return t;
                   }()}}}},
       "render.framesAtS: 10001 frames is over the cap of 10000 frames"},
      {"ortho_height",
       {{"render", {{"camera", {{"projection", "orthographic"}, {"eyeMm", {0, -100, 0}},
                                {"targetMm", {0, 0, 0}}, {"heightMm", 1e-300}}}}}},
       "render.camera.heightMm: must lie in [1"},
      {"power", keyframe("powerW", 1e308),
       "device.keyframes[0].powerW: 1e+308 W is over the cap of 1000000 W"},
      {"tip", keyframe("tipMm", {1e308, 0, 0}),
       "device.keyframes[0].tipMm: a coordinate of 1e+308 mm is over the cap of 1000000 mm"},
      {"direction_overflow", keyframe("direction", {1e300, 1e300, 0}),
       "device.keyframes[0].direction: its length overflows a double"},
      {"view_zero", {{"render", {{"camera", {{"viewDir", {0, 0, 0}}}}}}},
       "render.camera.viewDir: must be non-zero"},
      {"view_along_up", {{"render", {{"camera", {{"viewDir", {0, 0, 1}}}}}}},
       "render.camera.up: must be non-zero and not parallel to the view direction"},
      {"view_overflow", {{"render", {{"camera", {{"viewDir", {1e300, 1e300, 1e300}}}}}}},
       "render.camera.viewDir: its length overflows a double"},
      {"eye_is_target", {{"render", {{"camera", {{"eyeMm", {0, 0, 0}}, {"targetMm", {0, 0, 0}}}}}}},
       "render.camera: eye and target must be distinct finite points"},
      {"step_mm", {{"beam", {{"stepMm", 1e-9}}}},
       "beam.stepMm: 1e-09 mm is below the cap of 0.001 mm"},
      {"spacing_zero", {{"volume", {{"spacingMm", 0}}}},
       "volume.spacingMm: must lie in (0, 100], got 0"},
      {"recording_content",
       {{"device", {{"type", "recording"}, {"path", garbage.string()}, {"keyframes", nullptr}}}},
       "device.path: " + garbage.string() + ":1: not JSON: parse error at line 1, column 1"},
  };
  for (const BadCase& c : cases) {
    const fs::path s = scenario(c.name, c.patch);
    const fs::path out = dir() / ("out_" + c.name);
    const CliExit v = runCli("validate " + s.string());
    const CliExit r = runCli("run " + s.string() + " --quiet --out " + out.string());
    EXPECT_EQ(v.code, 2) << c.name << ": " << v.err;
    EXPECT_EQ(r.code, 2) << c.name << ": " << r.err;
    EXPECT_EQ(v.err, r.err) << c.name;
    EXPECT_THAT(v.err, HasSubstr("ablate: " + s.string() + ": " + c.message)) << c.name;
    EXPECT_THAT(v.err, Not(HasSubstr("json.exception"))) << c.name;
    EXPECT_EQ(std::count(v.err.begin(), v.err.end(), '\n'), 1) << c.name << ": " << v.err;
    EXPECT_FALSE(fs::exists(out)) << c.name << ": a refused run leaves no output folder";
  }
  // The base scenario itself passes both.
  const fs::path good = scenario("good", nlohmann::json::object());
  EXPECT_EQ(runCli("validate " + good.string()).code, 0);
  EXPECT_EQ(runCli("run " + good.string() + " --quiet --out " + (dir() / "good").string()).code, 0);
}

TEST(Bounds, CommandLineOptionsAreCheckedByName) {
  const fs::path s = scenario("cli", nlohmann::json::object());
  const std::string run = "run " + s.string() + " --quiet --out " + (dir() / "cli_out").string();
  const struct {
    std::string args, message;
  } cases[] = {
      {run + " --threads abc", "--threads: expected an integer in 1..256, got 'abc'"},
      {run + " --threads 0", "--threads: expected an integer in 1..256, got '0'"},
      {run + " --threads 2.5", "--threads: expected an integer in 1..256, got '2.5'"},
      {run + " --duration nan", "--duration: expected a finite number > 0 s, got 'nan'"},
      {run + " --duration inf", "--duration: expected a finite number > 0 s, got 'inf'"},
      {run + " --duration -3", "--duration: expected a finite number > 0 s, got '-3'"},
      {run + " --duration 1e12", "--duration: durationS / dtS = 1000000000000 steps is over the cap of "
                                 "1000000 steps"},
      {run + " --render-size 9000", "--render-size: expected an integer in 8..4096, got '9000'"},
      {run + " --render-size 4096", "--render-size: 4096² pixels a frame is over the cap of "
                                    "4194304 pixels"},
      {"record " + s.string() + " --out " + (dir() / "r.jsonl").string() + " --duration nan",
       "--duration: expected a finite number > 0 s, got 'nan'"},
  };
  for (const auto& c : cases) {
    const CliExit e = runCli(c.args);
    EXPECT_EQ(e.code, 2) << c.args << ": " << e.err;
    EXPECT_THAT(e.err, HasSubstr(c.message)) << c.args;
    EXPECT_THAT(e.err, Not(HasSubstr("internal error"))) << c.args;
  }
  EXPECT_FALSE(fs::exists(dir() / "cli_out"));
  EXPECT_FALSE(fs::exists(dir() / "r.jsonl"));
}

// A library's multi-line text (ITK's, with object addresses) only with --verbose.
TEST(Bounds, LibraryTextOnlyWithVerbose) {
  const fs::path ct = dir() / "small.nrrd";
  ASSERT_EQ(runCli("phantom slab --size 8 --out " + ct.string()).code, 0);
  // /proc takes no new files: ITK's NRRD writer fails with several lines of its own.
  const std::string out = "/proc/ablate_o.nrrd";
  const std::string args = "convert " + ct.string() + " " + out;
  const CliExit plain = runCli(args);
  const CliExit verbose = runCli("--verbose " + args);
  const CliExit after = runCli(args + " --verbose");  // the flag may follow the subcommand
  EXPECT_EQ(plain.code, 2) << plain.err;
  EXPECT_EQ(verbose.code, 2) << verbose.err;
  EXPECT_EQ(after.code, 2) << after.err;
  EXPECT_THAT(plain.err, HasSubstr("ablate: " + out + ": cannot write: "));
  EXPECT_EQ(std::count(plain.err.begin(), plain.err.end(), '\n'), 1) << plain.err;
  EXPECT_THAT(plain.err, Not(HasSubstr("0x")));
  for (const CliExit* v : {&verbose, &after}) {
    EXPECT_EQ(v->err.rfind("ablate: " + out + ": cannot write: ", 0), 0U) << v->err;
    EXPECT_THAT(v->err, HasSubstr("ITK ERROR: NrrdImageIO(0x"));
    EXPECT_GT(std::count(v->err.begin(), v->err.end(), '\n'), 1) << v->err;
  }
  // The NIfTI writer fails without an exception: named as one error, not "Success".
  const CliExit nii = runCli("convert " + ct.string() + " /proc/ablate_o.nii");
  EXPECT_EQ(nii.code, 2);
  EXPECT_THAT(nii.err, HasSubstr("ablate: /proc/ablate_o.nii: cannot write: no file could be "
                                 "created in /proc"));
}
