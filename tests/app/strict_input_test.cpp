// JSON and file input that used to be accepted silently or end in "internal error" (issue 19,
// classes 4, 5, 7 and 8): each case is one InputError (exit 2 from the CLI) naming the file and
// the JSON path.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "ablate/error.hpp"
#include "ablate/io.hpp"
#include "cli_support.hpp"
#include "json_reader.hpp"

namespace fs = std::filesystem;
using ablate::InputError;
using ablate::app::readJsonFile;
using ::testing::HasSubstr;
using ::testing::Not;

namespace {

fs::path dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("ablate_strict_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

fs::path write(const std::string& name, const std::string& text) {
  const fs::path p = dir() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

std::string jsonError(const fs::path& p) {
  try {
    (void)readJsonFile(p.string());
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

using Exit = ablate::test::CliExit;
using ablate::test::runCli;

// A scenario that validates (a phantom, a short scripted run), with `simulation` replaced.
std::string scenarioWith(const std::string& simulation) {
  return R"({"volume": {"phantom": "slab"}, "tissues": {"preset": "paper-heat"},
    "beam": {"type": "parallel", "radiusMm": 5},
    "device": {"type": "scripted", "keyframes": [{"timeS": 0, "tipMm": [0,0,-40], "direction": [0,0,1]}]},
    "simulation": )" +
         simulation + "}";
}

}  // namespace

TEST(StrictJson, NumbersBeyondDoubleAreErrorsNamingThePath) {
  const std::string digits400(400, '9');
  const struct {
    std::string text, path;
  } cases[] = {
      {R"({"a": 1e400})", "a"},
      {R"({"a": -1e400})", "a"},
      {R"({"a": {"b": [1, 2, 1e999]}})", "a.b[2]"},
      {"{\"n\": " + digits400 + "}", "n"},
      {"[0, -" + digits400 + "]", "[1]"},
      {R"({"x": [{"y": 1}, {"z": 1.8e308}]})", "x[1].z"},
  };
  for (const auto& c : cases) {
    const fs::path p = write("overflow.json", c.text);
    const std::string e = jsonError(p);
    EXPECT_THAT(e, HasSubstr(p.string() + ": " + c.path + ": number ")) << c.text.substr(0, 60);
    EXPECT_THAT(e, HasSubstr("is beyond the range of a double"));
    EXPECT_LT(e.size(), 300U);  // a 400-digit number is shown cut short
  }
  // Through the command line: exit 2 naming the field, not "internal error", exit 1.
  const fs::path s = write("overflow_scenario.json", scenarioWith(R"({"durationS": 1e400})"));
  const Exit e = runCli("validate " + s.string());
  EXPECT_EQ(e.code, 2) << e.err;
  EXPECT_THAT(e.err, HasSubstr(s.string() + ": simulation.durationS: number 1e400"));
  EXPECT_THAT(e.err, Not(HasSubstr("internal error")));
  // The largest doubles still read.
  EXPECT_EQ(readJsonFile(write("max.json", R"({"a": 1.7976931348623157e308})").string())
                .at("a")
                .get<double>(),
            std::numeric_limits<double>::max());
}

TEST(StrictJson, DuplicateKeysAreErrorsNamingFileAndPath) {
  const struct {
    std::string text, path;
  } cases[] = {
      {R"({"a": 1, "a": 2})", "a"},
      {R"({"beam": {"powerW": 1, "rays": 2, "powerW": 3}})", "beam.powerW"},
      {R"({"k": [{"x": 1}, {"x": 1, "x": 1}]})", "k[1].x"},
      {R"({"o": {"p": {}}, "o": {}})", "o"},
  };
  for (const auto& c : cases) {
    const fs::path p = write("dup.json", c.text);
    EXPECT_THAT(jsonError(p), HasSubstr(p.string() + ": " + c.path + ": duplicate key"))
        << c.text;
  }
  // The same key in different objects is fine.
  const auto j = readJsonFile(write("ok.json", R"({"a": {"x": 1}, "b": {"x": 2}, "x": 3})").string());
  EXPECT_EQ(j.at("b").at("x"), 2);
  const fs::path s = write("dup_scenario.json", scenarioWith(R"({"durationS": 2, "durationS": 3})"));
  const Exit e = runCli("validate " + s.string());
  EXPECT_EQ(e.code, 2);
  EXPECT_THAT(e.err, HasSubstr(s.string() + ": simulation.durationS: duplicate key"));
}

// 30 MB of '[' once took 2.3 GB: input size and nesting depth are capped, fast.
TEST(StrictJson, HugeOrDeepInputIsCappedNamingTheFile) {
  using ablate::app::kJsonLimits;
  const auto start = std::chrono::steady_clock::now();
  const fs::path huge = write("brackets.json", std::string(30U << 20, '['));
  EXPECT_THAT(jsonError(huge), HasSubstr(huge.string() + ": file of 31457280 bytes is over the "
                                                         "cap of 16777216 bytes"));
  const fs::path deep = write("deep.json", std::string(10U << 20, '['));
  EXPECT_THAT(jsonError(deep), HasSubstr("nested deeper than " +
                                         std::to_string(kJsonLimits.maxDepth)));
  const fs::path deepObj = write("deep_obj.json", [] {
    std::string t;
    for (int i = 0; i < 100; ++i) t += "{\"k\": ";
    return t;
  }());
  EXPECT_THAT(jsonError(deepObj), HasSubstr(deepObj.string() + ": k.k.k."));
  // Nesting up to the cap still parses.
  std::string ok = std::string(kJsonLimits.maxDepth, '[') + std::string(kJsonLimits.maxDepth, ']');
  EXPECT_NO_THROW((void)readJsonFile(write("ok_deep.json", ok).string()));
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 20.0);
}

TEST(StrictJson, ScenarioThatIsNotARegularFileIsRefusedByType) {
  const fs::path fifo = dir() / "pipe.json";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THAT(jsonError(fifo), HasSubstr(fifo.string() + ": is a FIFO (named pipe)"));
  EXPECT_THAT(jsonError(dir()), HasSubstr(dir().string() + ": is a folder"));
  EXPECT_THAT(jsonError("/dev/zero"), HasSubstr("/dev/zero: is a device"));
  EXPECT_THAT(jsonError(dir() / "absent.json"), HasSubstr("absent.json: cannot open the file: not found"));
  const Exit e = runCli("validate " + dir().string());
  EXPECT_EQ(e.code, 2);
  EXPECT_THAT(e.err, HasSubstr(dir().string() + ": is a folder"));
}

// The image errors reach the user as one line, exit 2: the NaN sform aborted with exit 134.
TEST(StrictJson, CorruptImagesExitTwoWithOneLine) {
  ablate::Grid g;
  g.size = {3, 3, 2};
  const fs::path nii = dir() / "sform_nan.nii";
  ablate::io::writeVolume(nii, ablate::Volume<float>(g, 1.0F));
  std::string b;
  {
    std::ifstream in(nii, std::ios::binary);
    b.assign(std::istreambuf_iterator<char>(in), {});
  }
  const std::int16_t one = 1;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(b.data() + 254, &one, 2);   // sform_code
  std::memcpy(b.data() + 280, &nan, 4);   // srow_x[0]
  std::ofstream(nii, std::ios::binary) << b;
  const Exit e = runCli("convert " + nii.string() + " " + (dir() / "out.nrrd").string());
  EXPECT_EQ(e.code, 2) << e.err;
  EXPECT_THAT(e.err, HasSubstr(nii.string() + ": sform"));
  EXPECT_EQ(std::count(e.err.begin(), e.err.end(), '\n'), 1) << e.err;

  const fs::path mha = write("ndims.mha", "NDims = -3\nDimSize = 1 1 1\nElementType = MET_SHORT\n"
                                          "ElementDataFile = LOCAL\n");
  const Exit m = runCli("convert " + mha.string() + " " + (dir() / "out.nrrd").string());
  EXPECT_EQ(m.code, 2);
  EXPECT_THAT(m.err, HasSubstr(mha.string() + ": header field NDims = -3"));
}

// An hid-recorder file with no report line is an error, not silence and exit 0.
TEST(StrictJson, HidReportsFileWithNoParseableLineIsAnError) {
  for (const std::string text : {"garbage\nmore garbage\n", "X: 1 2 3\n# only a comment\n", ""}) {
    const fs::path p = write("reports.txt", text);
    const Exit e = runCli("devices --reports " + p.string());
    EXPECT_EQ(e.code, 2) << text;
    EXPECT_THAT(e.err, HasSubstr(p.string() + ": no \"E: <seconds> <length> <bytes...>\" report "
                                              "lines"));
  }
}
