// Recordings and HID files that are not what they claim (issue 19): a numeric `format`, a torn
// last line, a FIFO, a device or a folder. Each is one InputError naming the file (and line).
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "error_of.hpp"
#include "ablate/devices/hid_files.hpp"
#include "ablate/devices/recording.hpp"
#include "ablate/error.hpp"

namespace fs = std::filesystem;
using namespace ablate::devices;
using ::testing::HasSubstr;
using ablate::testing::errorOf;

namespace {

fs::path dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("ablate_devin_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string recordingError(const fs::path& p) {
  return errorOf([&] { (void)readRecording(p); });
}

}  // namespace

TEST(RecordingInput, HeaderWithWrongTypesIsAClearError) {
  const fs::path p = dir() / "header.jsonl";
  const struct {
    std::string header, expect;
  } cases[] = {
      {R"({"format": 7, "version": 1})", ":1: format: 7; expected an ablate-tool-recording"},
      {R"({"format": null, "version": 1})", ":1: format: null; expected"},
      {R"({"format": "other", "version": 1})", ":1: format: \"other\"; expected"},
      {R"({"version": 1})", ":1: format: missing; expected"},
      {R"({"format": "ablate-tool-recording", "version": "1"})", ":1: version: \"1\"; expected"},
      {R"({"format": "ablate-tool-recording", "version": 1, "device": 5})",
       ":1: device: expected a string, got 5"},
      {R"([1, 2])", ":1: the header is not an object"},
  };
  for (const auto& c : cases) {
    std::ofstream(p) << c.header << "\n";
    EXPECT_THAT(recordingError(p), HasSubstr(p.string() + c.expect)) << c.header;
  }
}

TEST(RecordingInput, TornLastLineIsDroppedWithTheMessage) {
  const fs::path p = dir() / "torn.jsonl";
  {
    Recorder r(p, "mock");
    DeviceSample s;
    for (int i = 0; i < 3; ++i) {
      s.state.timeS = i;
      r.write(s);
    }
  }
  fs::resize_file(p, fs::file_size(p) - 5);
  ::testing::internal::CaptureStderr();
  const Recording rec = readRecording(p);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_TRUE(rec.truncated);
  EXPECT_EQ(rec.samples.size(), 2U);
  EXPECT_THAT(err, HasSubstr(p.string() + ":4: torn last line"));
  EXPECT_THAT(err, HasSubstr("replaying the 2 complete sample(s)"));
  // An intact recording says nothing.
  {
    Recorder r(p, "mock");
    r.write(DeviceSample{});
  }
  ::testing::internal::CaptureStderr();
  EXPECT_FALSE(readRecording(p).truncated);
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
}

TEST(RecordingInput, NonRegularFilesAreRefusedByType) {
  const fs::path fifo = dir() / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THAT(recordingError(fifo), HasSubstr(fifo.string() + ": is a FIFO (named pipe)"));
  EXPECT_THAT(recordingError("/dev/zero"), HasSubstr("/dev/zero: is a device"));
  EXPECT_THAT(recordingError(dir()), HasSubstr(dir().string() + ": is a folder"));
  EXPECT_THAT(errorOf([&] { (void)readHidRecorder(fifo); }), HasSubstr(fifo.string() + ": is a FIFO"));
  EXPECT_THAT(errorOf([&] { (void)readHidRecorder("/dev/zero"); }), HasSubstr("is a device"));
  EXPECT_THAT(errorOf([&] { (void)readDescriptorFile("/dev/zero"); }),
              HasSubstr("/dev/zero: is a device; expected a regular file (HID report descriptor)"));
  EXPECT_THAT(errorOf([&] { (void)readDescriptorFile(dir()); }), HasSubstr("is a folder"));
}
