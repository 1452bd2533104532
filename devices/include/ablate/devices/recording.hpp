#pragma once
// Recordings: the sample stream as JSON Lines, one DeviceSample per line, flushed line by line
// so a crash leaves a valid prefix. Doubles are written so they read back bit for bit; a
// recording replays as a device producing the same stream.
//
//   {"format":"ablate-tool-recording","version":1,"device":"hid 056a:0081 ..."}   (header)
//   {"t":0.01,"status":"ok","lastInputS":0.0,"tipMm":[..],"orientation":[w,x,y,z],
//    "energyOn":false,"powerW":30.0,"buttons":0,"reports":[{"t":0.004,"hex":"0390.."}]}
//
// A session that edits a tissue's absorption or threshold live (the viewer's tissues panel)
// records each edit as a line of its own, in order with the samples, so a replay repeats it:
//   {"t":2.0,"tissueEdit":{"class":1,"attenuationPerMm":0.08,"thresholdJPerMl":60.0}}
// t is the start of the step the edit applies to (it applies before that step's deposition).
// Files without edits are exactly as before; readers older than this line type reject a file
// holding one (naming its line) instead of replaying it differently.
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "ablate/devices/device.hpp"

namespace ablate::devices {

// A tissue's absorption and threshold changed from the step starting at timeS on.
struct TissueEdit {
  double timeS = 0.0;
  int tissueClass = 0;
  double attenuationPerMm = 0.0;
  double thresholdJPerMl = 0.0;
};

class Recorder {
 public:
  // Creates or truncates `file` and writes the header; throws InputError naming the file.
  Recorder(const std::filesystem::path& file, const std::string& deviceName);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;
  // Writes one line and flushes it to the OS.
  void write(const DeviceSample& sample);
  void write(const TissueEdit& edit);

 private:
  void writeLine(const std::string& line);
  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
};

// Wraps a device and records every sample it returns.
class RecordingDevice final : public ToolDevice {
 public:
  RecordingDevice(std::unique_ptr<ToolDevice> inner, const std::filesystem::path& file);
  DeviceSample poll(double timeS) override;
  [[nodiscard]] std::string name() const override { return inner_->name(); }
  [[nodiscard]] bool live() const override { return inner_->live(); }
  // Records a session edit between two samples (call from the thread that polls).
  void record(const TissueEdit& edit) { recorder_.write(edit); }

 private:
  std::unique_ptr<ToolDevice> inner_;
  Recorder recorder_;
};

struct Recording {
  std::string deviceName;
  std::vector<DeviceSample> samples;
  std::vector<TissueEdit> tissueEdits;  // in file order
  bool truncated = false;  // the last line was cut short (a crash while writing) and dropped
};
// Throws InputError naming file:line for a bad header or a malformed complete line.
[[nodiscard]] Recording readRecording(const std::filesystem::path& file);

// Replays a recording: poll(t) returns the last sample recorded at or before t (the first one
// before it begins; raw reports only once), and status Ended after the last sample's time.
class ReplayDevice final : public ToolDevice {
 public:
  explicit ReplayDevice(Recording recording);
  DeviceSample poll(double timeS) override;
  [[nodiscard]] std::string name() const override { return "replay of " + rec_.deviceName; }

 private:
  Recording rec_;
  std::size_t next_ = 0;  // samples handed out so far
};

}  // namespace ablate::devices
