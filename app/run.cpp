// `ablate run`'s batch loop: a Session stepped to its end, frames rendered on the CPU at the
// requested times, the timeline kept per step, then the score and every output written.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <optional>
#include <thread>

#include "ablate/images.hpp"
#include "output_set.hpp"
#include "outputs.hpp"
#include "outputs_view.hpp"
#include "session.hpp"

namespace ablate::app {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The frames of a run: at the requested times within it and always at its end, rendered
// incrementally by the CPU renderer with the ablated zone outlined.
class FrameWriter {
 public:
  FrameWriter(const Session& session, const RunOptions& opt, fs::path outDir)
      : session_(session),
        out_(std::move(outDir)),
        write_(opt.writeOutputs),
        renderer_(session.scenarioCase().ct, session.state(), scenarioTransfer(session.scenario())),
        camera_(scenarioCamera(session.scenario(), session.scenarioCase().ct.grid())),
        overlays_(session.overlays()) {
    const RenderSpec& rs = session.scenario().render;
    settings_ = session.renderSettings(opt.renderSizePx.value_or(rs.widthPx),
                                       opt.renderSizePx.value_or(rs.heightPx));
    settings_.threads = opt.threads;
    overlays_.ablationOutline = true;
    const double dtS = session.scenario().dtS;
    for (double t : rs.framesAtS) {
      if (t < session.endS() - 0.5 * dtS) {
        times_.push_back(t);
      }
    }
    times_.push_back(session.endS());
  }

  // Frames asked for at the start show the untouched case (the tool is not known yet).
  void writeStart() {
    while (next_ < times_.size() && times_[next_] < 0.5 * session_.scenario().dtS) {
      write(0.0, nullptr);
      ++next_;
    }
  }
  // Frames due by the end of the step ending at `tEndS`, with the tool where it then was.
  void writeDue(double tEndS, const ToolState& pose) {
    while (next_ < times_.size() && times_[next_] <= tEndS + 0.5 * session_.scenario().dtS) {
      write(tEndS, &pose);
      ++next_;
    }
  }
  // With a cut-away box, the end once more from closer (focusCamera): the tumour, the zone
  // and the needle fill the frame with the anatomy around them (`focus_frame.png`). Called
  // after the final frame, whose tool and cut-away it keeps: a box does not depend on the
  // camera. Returns its name, or nothing without a box.
  std::optional<std::string> writeFocus() {
    if (!write_ || overlays_.cutaway.kind != render::CutawayKind::Box) {
      return std::nullopt;
    }
    const render::Camera focus =
        focusCamera(camera_, overlays_.cutaway, session_.scenarioCase().ct.grid());
    const std::string name = "focus_frame.png";
    images::writePng(out_ / name, renderer_.render(focus, settings_, overlays_));
    return name;
  }
  [[nodiscard]] const std::vector<std::string>& written() const { return written_; }
  [[nodiscard]] double msPerFrame() const { return frames_ > 0 ? renderMs_ / frames_ : 0.0; }

 private:
  void write(double tS, const ToolState* pose) {
    if (!write_) {
      return;
    }
    overlays_.tool = pose != nullptr ? std::optional<ToolState>(*pose) : std::nullopt;
    overlays_.cutaway = session_.cutaway(camera_, overlays_.tool);
    const auto r0 = Clock::now();
    const render::Image& img = renderer_.renderIncremental(camera_, settings_, overlays_);
    renderMs_ += msSince(r0);
    ++frames_;
    const std::string name = frameName(tS);
    images::writePng(out_ / name, img);
    if (std::find(written_.begin(), written_.end(), name) == written_.end()) {
      written_.push_back(name);
    }
  }

  const Session& session_;
  fs::path out_;
  bool write_;
  render::VolumeRenderer renderer_;
  render::Camera camera_;
  render::RenderSettings settings_;
  render::Overlays overlays_;
  std::vector<double> times_;
  std::size_t next_ = 0;
  std::vector<std::string> written_;
  double renderMs_ = 0.0;
  int frames_ = 0;
};

// The progress bar on stderr after step k (0-based) of `steps`.
void drawProgress(std::int64_t k, std::int64_t steps, double tEndS, double endS,
                  double coverage) {
  const int w = 30;
  const int done = int(double(w) * double(k + 1) / double(steps));
  std::fprintf(stderr, "\r[%s%s] %3d%%  t = %.1f / %.1f s  coverage %5.1f%%",
               std::string(std::size_t(done), '#').c_str(),
               std::string(std::size_t(w - done), ' ').c_str(), int(100 * (k + 1) / steps), tEndS,
               endS, coverage * 100.0);
  std::fflush(stderr);
}

RunResult runStaged(const Scenario& s, RunOptions opt, OutputSet* outputs,
                    RecordingFile* recording);

}  // namespace

RunResult runScenario(const Scenario& s, RunOptions opt) {
  // The outputs are staged beside --out and swapped in as one set at the end, the recording
  // written beside its target and renamed onto it at the end (output_set.hpp).
  std::optional<OutputSet> outputs;
  if (opt.writeOutputs) {
    outputs.emplace(opt.outDir);
  }
  std::optional<RecordingFile> recording;
  if (opt.recordTo) {
    recording.emplace(*opt.recordTo, opt.recordOption);
  }
  const auto log = opt.log;
  try {
    return runStaged(s, std::move(opt), outputs ? &*outputs : nullptr,
                     recording ? &*recording : nullptr);
  } catch (...) {
    if (recording && recording->keptPrefix() && log) {
      log("the run failed; the recording so far (a valid prefix) is kept in " +
              recording->tempPath().string() + "; " + recording->target().string() +
              " is unchanged");
    }
    throw;
  }
}

namespace {

RunResult runStaged(const Scenario& s, RunOptions opt, OutputSet* outputs,
                    RecordingFile* recording) {
  const auto t0 = Clock::now();
  SessionOptions so;
  so.threads = opt.threads;
  so.durationS = opt.durationS;
  so.renderSizePx = opt.renderSizePx;
  so.device = std::move(opt.device);
  if (recording != nullptr) {
    so.recordTo = recording->tempPath();
  }
  so.log = opt.log;
  const fs::path dir = outputs ? outputs->stagingDir() : opt.outDir;
  Session session(s, std::move(so));
  SessionStepper& stepper = session.stepper();
  const double voxelMl = session.scenarioCase().ct.grid().voxelVolumeMl();
  const std::int64_t steps = session.stepsTotal();
  FrameWriter frames(session, opt, dir);
  Timeline timeline;
  ToolState lastPose;
  double depositMs = 0.0;
  const bool tty = opt.progress && isatty(STDERR_FILENO) == 1;

  frames.writeStart();
  // A live device stamps its input on the wall clock, so the batch run keeps to it: step k
  // starts no earlier than k·dtS after the first. Scripts and recordings run flat out.
  const std::optional<Clock::time_point> paceFrom =
      stepper.liveDevice() ? std::optional(Clock::now()) : std::nullopt;
  for (std::int64_t k = 0; k < steps; ++k) {
    if (paceFrom) {
      std::this_thread::sleep_until(*paceFrom + std::chrono::duration_cast<Clock::duration>(
                                                    std::chrono::duration<double>(double(k) * s.dtS)));
    }
    const SessionStepper::Step st = stepper.step();
    lastPose = st.sample.state;
    depositMs += st.depositMs;
    const double tEnd = double(k + 1) * s.dtS;
    timeline.add(tEnd, st.energyOn, st.sample.state.powerW, session.state().total(),
                 double(stepper.zone().tumour()) * voxelMl,
                 double(stepper.zone().healthy()) * voxelMl, stepper.coverage(),
                 st.requestedPowerW, st.deliveredPowerW);
    frames.writeDue(tEnd, st.sample.state);
    if (tty) {
      drawProgress(k, steps, tEnd, session.endS(), stepper.coverage());
    }
  }
  if (tty) {
    std::fprintf(stderr, "\n");
  }

  const Score score = scoreState(s, session.scenarioCase(), session.state());
  nlohmann::json report =
      reportJson(session, score,
                 {depositMs / double(steps), frames.msPerFrame(), opt.threads,
                  std::chrono::duration<double>(Clock::now() - t0).count()});
  std::vector<std::string> written = frames.written();
  const std::string finalFrame = written.empty() ? std::string() : written.back();
  const std::optional<std::string> focusFrame = frames.writeFocus();
  if (focusFrame) {
    written.push_back(*focusFrame);
  }
  if (opt.writeOutputs) {
    for (const auto& files :
         {writeVolumes(dir, session.state()),
          writeSegmentation(dir, s, session.scenarioCase(), session.state()), timeline.write(dir)}) {
      written.insert(written.end(), files.begin(), files.end());
    }
    if (const ThermalCoupling* thermal = stepper.thermal()) {
      const auto files = writeThermalVolumes(dir, *thermal);
      written.insert(written.end(), files.begin(), files.end());
    }
    std::vector<HtmlImage> shown;  // report.html's images, in the order a trainee reads them
    for (const std::string& f : writeMarginMap(dir, session, score)) {
      written.push_back(f);
      shown.push_back({"the tumour's surface coloured by its local margin, seen from the "
                       "camera's side and from the opposite side",
                       f, "Margin map", true});
    }
    if (s.render.slices) {
      const auto files = writeSliceViews(dir, session, lastPose);
      written.insert(written.end(), files.begin(), files.end());
      const std::string tip = "Slices through " + toolSlicePlane(session) + " at the end";
      for (const bool tumour : {true, false}) {
        for (const std::string& f : files) {
          if ((f.rfind("slice_tumour_", 0) == 0) == tumour) {  // "slice_[tumour_]<axis>.png"
            const std::string axis = f.substr(f.rfind('_') + 1, f.size() - f.rfind('_') - 5);
            shown.push_back({axis, f, tumour ? "Slices through the tumour's centre" : tip});
          }
        }
      }
    }
    if (!finalFrame.empty()) {
      shown.push_back(
          {"final frame, with the ablation zone outlined", finalFrame, "3D view at the end", true});
    }
    if (focusFrame) {
      shown.push_back({"the same, closer: the cut-away around the tumour and the zone", *focusFrame,
                       "3D view at the end", true});
    }
    written.push_back("report.html");
    report["outputs"] = written;
    writeReport(dir, report);
    writeHtmlReport(dir, session, report, timeline.panels(), shown);
  }
  if (recording != nullptr) {
    recording->commit();  // every line is flushed already; the open file follows the rename
  }
  if (outputs != nullptr) {
    outputs->commit();
  }
  const auto reportFile =
      opt.writeOutputs ? std::optional<fs::path>(opt.outDir / "report.json") : std::nullopt;
  return {report, summaryText(session, score, opt.threads, reportFile, written.size() - 1)};
}

}  // namespace

}  // namespace ablate::app
