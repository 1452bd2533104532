// Issue 19, class 3 for recordings: `ablate record` writes beside its target and renames at the
// end, so a failed or killed record leaves the earlier recording byte for byte, a kill leaves a
// valid (replayable) prefix in the temporary file, and the next record removes that file.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "ablate/devices/recording.hpp"
#include "cli_support.hpp"

namespace {
namespace fs = std::filesystem;
using ablate::test::CliExit;
using ablate::test::runCli;
using ::testing::HasSubstr;

fs::path dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("ablate_record_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A scripted scenario of `durationS` in steps of 0.01 s through a small slab.
fs::path scenario(const std::string& name, double durationS) {
  const fs::path p = dir() / (name + ".json");
  std::ofstream(p) << R"({"volume": {"phantom": "slab", "sizeVoxels": 24},
    "tissues": {"preset": "paper-heat"}, "beam": {"type": "parallel", "radiusMm": 3},
    "device": {"type": "scripted", "keyframes": [
      {"timeS": 0, "tipMm": [0, 0, -30], "direction": [0, 0, 1], "energyOn": true, "powerW": 5},
      {"timeS": 1000, "tipMm": [2, 0, -30], "direction": [0, 0, 1], "energyOn": true, "powerW": 5}]},
    "simulation": {"dtS": 0.01, "durationS": )"
                   << durationS << "}, \"render\": {\"widthPx\": 16}}";
  return p;
}

// The temporary files beside `target` (".<name>.part-<pid>").
std::vector<fs::path> temps(const fs::path& target) {
  std::vector<fs::path> out;
  const std::string prefix = "." + target.filename().string() + ".part-";
  for (const fs::directory_entry& e : fs::directory_iterator(target.parent_path())) {
    if (e.path().filename().string().rfind(prefix, 0) == 0) {
      out.push_back(e.path());
    }
  }
  return out;
}

std::size_t lines(const fs::path& p) {
  const std::string t = readAll(p);
  return std::size_t(std::count(t.begin(), t.end(), '\n'));
}

// A good recording at `target`, made by a short record.
std::string goodRecording(const fs::path& target) {
  const CliExit e = runCli("record " + scenario("short", 0.05).string() + " --out " + target.string());
  EXPECT_EQ(e.code, 0) << e.err;
  EXPECT_TRUE(temps(target).empty());
  return readAll(target);
}

}  // namespace

TEST(RecordFile, AFailedRecordLeavesTheEarlierRecordingByteForByte) {
  const fs::path target = dir() / "kept.jsonl";
  const std::string before = goodRecording(target);
  ASSERT_GT(before.size(), 100U);
  const fs::path broken = dir() / "broken.json";
  std::ofstream(broken) << R"({"volume": {"phantom": "slab"}, "tissues": )";
  const fs::path good = scenario("good", 0.05);
  const struct {
    std::string args, message;
  } cases[] = {
      {"record " + good.string() + " --out " + target.string() + " --device bogus",
       "--device: expected \"scenario\", \"hid\" or \"hid:PATH\", got \"bogus\""},
      {"record " + good.string() + " --out " + target.string() + " --device hid:" +
           (dir() / "no-hidraw9").string(),
       (dir() / "no-hidraw9").string()},
      {"record " + broken.string() + " --out " + target.string(), broken.string() + ":"},
      {"record " + good.string() + " --out " + target.string() + " --duration nan",
       "--duration: expected a finite number > 0 s"},
      {"record " + scenario("too_short", 0.004).string() + " --out " + target.string(),
       "simulation.durationS: shorter than one time step dtS"},
  };
  for (const auto& c : cases) {
    const CliExit e = runCli(c.args);
    EXPECT_EQ(e.code, 2) << c.args << ": " << e.err;
    EXPECT_THAT(e.err, HasSubstr(c.message)) << c.args;
    EXPECT_EQ(readAll(target), before) << c.args;
    EXPECT_TRUE(temps(target).empty()) << c.args << ": no temporary file is left";
  }
  // A folder as the target is refused by name, before anything is written.
  const CliExit folder = runCli("record " + good.string() + " --out " + dir().string());
  EXPECT_EQ(folder.code, 2);
  EXPECT_THAT(folder.err, HasSubstr("--out " + dir().string() + ": is not a regular file"));
}

TEST(RecordFile, AKilledRecordLeavesTheEarlierRecordingAndAReplayablePrefix) {
  const fs::path target = dir() / "killed.jsonl";
  const std::string before = goodRecording(target);
  for (const std::size_t killAfterLines : {3U, 40U, 400U}) {
    const fs::path s = scenario("long", 1000.0);
    const pid_t pid = ::fork();
    if (pid == 0) {
      const int devNull = ::open("/dev/null", O_WRONLY);
      ::dup2(devNull, STDOUT_FILENO);
      ::dup2(devNull, STDERR_FILENO);
      ::execl(ABLATE_EXE, ABLATE_EXE, "record", s.c_str(), "--out", target.c_str(),
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    const fs::path temp = dir() / (".killed.jsonl.part-" + std::to_string(pid));
    const auto t0 = std::chrono::steady_clock::now();
    while (!(fs::exists(temp) && lines(temp) >= killAfterLines) &&
           std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ASSERT_EQ(::kill(pid, SIGKILL), 0);
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the record ended before the kill";
    EXPECT_EQ(readAll(target), before) << "killed after " << killAfterLines << " lines";
    ASSERT_TRUE(fs::exists(temp));
    // Only this one: each record removed the file the record killed before it left.
    EXPECT_EQ(temps(target), std::vector<fs::path>{temp});
    // The prefix reads as a recording (a torn last line is dropped and said so) ...
    const ablate::devices::Recording rec = ablate::devices::readRecording(temp);
    EXPECT_GE(rec.samples.size() + 1, killAfterLines - 1);
    // ... and replays through a scenario.
    const fs::path replay = dir() / "replay.json";
    std::ofstream(replay) << R"({"volume": {"phantom": "slab", "sizeVoxels": 24},
      "tissues": {"preset": "paper-heat"}, "beam": {"type": "parallel", "radiusMm": 3},
      "device": {"type": "recording", "path": ")"
                          << temp.string() << R"("}, "simulation": {"dtS": 0.01, "durationS": 0.02},
      "render": {"widthPx": 16}})";
    const CliExit v = runCli("validate " + replay.string());
    EXPECT_EQ(v.code, 0) << v.err;
  }
  // The next record removes the stale temporary file and replaces the recording.
  ASSERT_EQ(temps(target).size(), 1U);
  const CliExit e = runCli("record " + scenario("next", 0.07).string() + " --out " + target.string());
  EXPECT_EQ(e.code, 0) << e.err;
  EXPECT_TRUE(temps(target).empty());
  EXPECT_NE(readAll(target), before);
  EXPECT_EQ(ablate::devices::readRecording(target).samples.size(), 7U);
}
