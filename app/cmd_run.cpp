// `ablate run`, `ablate validate` and `ablate record`: the main job and its helpers.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "preflight.hpp"
#include "scenario.hpp"
#include "session.hpp"

namespace ablate::app {

CommandRunner registerRun(CLI::App& app) {
  struct Opts {
    std::string scenario;
    std::string out = "out";
    int threads = 1;
    double durationS = 0.0;
    int renderSizePx = 0;
    std::string record;
    bool quiet = false;
  };
  auto o = std::make_shared<Opts>();
  auto* cmd = app.add_subcommand(
      "run", "run a scenario end to end: simulate, render, score, write the report");
  cmd->add_option("scenario", o->scenario, "scenario file (JSON)")->required();
  cmd->add_option("--out", o->out, "output folder (created)")->capture_default_str();
  cmd->add_option("--threads", o->threads, "worker threads (results do not depend on it)")
      ->check(integerIn(1, 256));
  cmd->add_option("--duration", o->durationS, "override simulation.durationS (s)")
      ->check(positiveFinite("s"));
  cmd->add_option("--render-size", o->renderSizePx, "override the frame size (pixels)")
      ->check(integerIn(8, kRunLimits.maxSidePx));
  cmd->add_option("--record", o->record, "also record the device stream to this JSON Lines file");
  cmd->add_flag("--quiet", o->quiet, "print nothing but errors");
  return [cmd, o]() -> int {
    if (!*cmd) {
      return -1;
    }
    const Scenario s = parseScenario(o->scenario);
    RunOptions ro;
    ro.outDir = o->out;
    ro.threads = o->threads;
    ro.progress = !o->quiet;
    if (o->durationS > 0) {
      ro.durationS = o->durationS;
    }
    if (o->renderSizePx > 0) {
      ro.renderSizePx = o->renderSizePx;
    }
    if (!o->record.empty()) {
      ro.recordTo = o->record;
    }
    ro.log = [q = o->quiet](const std::string& m) {
      if (!q) {
        std::cerr << "ablate: " << m << "\n";
      }
    };
    const RunResult r = runScenario(s, std::move(ro));
    if (!o->quiet) {
      std::cout << r.summary;
    }
    return 0;
  };
}

CommandRunner registerValidate(CLI::App& app) {
  auto file = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("validate",
                                 "check a scenario (and the files it names) without running it");
  cmd->add_option("scenario", *file, "scenario file (JSON)")->required();
  return [cmd, file]() -> int {
    if (!*cmd) {
      return -1;
    }
    const Scenario s = parseScenario(*file);
    // The session a run would start, up to its first step: the case (label names, tissue
    // rules), the caps, the camera, the device's script or recording (a hid device is not
    // opened) and the state. So validate refuses what run refuses, with the same message.
    SessionOptions so;
    so.openHid = false;
    const Session session(s, std::move(so));
    const Case& c = session.scenarioCase();
    std::cout << *file << ": ok (" << c.ct.grid().size.x << "x" << c.ct.grid().size.y << "x"
              << c.ct.grid().size.z << " voxels, " << c.rules.table.tissues.size() << " tissues, "
              << c.labelNames.size() << " labels)\n";
    return 0;
  };
}

CommandRunner registerRecord(CLI::App& app) {
  struct Opts {
    std::string scenario;
    std::string device = "scenario";
    std::string out;
    double durationS = 0.0;
  };
  auto o = std::make_shared<Opts>();
  auto* cmd =
      app.add_subcommand("record", "run a scenario with a device and record its ToolState stream");
  cmd->add_option("scenario", o->scenario, "scenario file (JSON)")->required();
  cmd->add_option("--device", o->device,
                  "\"scenario\" (its own device), \"hid\" or \"hid:/dev/hidrawN\"")
      ->capture_default_str();
  cmd->add_option("--out", o->out, "recording file (JSON Lines)")->required();
  cmd->add_option("--duration", o->durationS, "override simulation.durationS (s)")
      ->check(positiveFinite("s"));
  return [cmd, o]() -> int {
    if (!*cmd) {
      return -1;
    }
    Scenario s = parseScenario(o->scenario);
    // Exactly "hid" or "hid:PATH" (a prefix test took "hidrec:FILE" for hid with path "ec:FILE").
    if (o->device == "hid" || o->device.rfind("hid:", 0) == 0) {
      s.device.type = DeviceType::Hid;
      s.device.path = o->device.size() > 4 ? o->device.substr(4) : std::string();
    } else if (o->device != "scenario") {
      throw InputError("--device",
                       "expected \"scenario\", \"hid\" or \"hid:PATH\", got \"" + o->device + "\"");
    }
    RunOptions ro;
    ro.writeOutputs = false;
    ro.recordTo = o->out;
    ro.recordOption = "--out";
    ro.progress = true;
    if (o->durationS > 0) {
      ro.durationS = o->durationS;
    }
    ro.log = [](const std::string& m) { std::cerr << "ablate: " << m << "\n"; };
    const RunResult r = runScenario(s, std::move(ro));
    std::cout << r.summary << "  recording  " << o->out << "\n";
    return 0;
  };
}

}  // namespace ablate::app
