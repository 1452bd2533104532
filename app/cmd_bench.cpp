// `ablate bench`: the speed-against-error study (study.hpp), written as CSV, Markdown and PNG.
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "study.hpp"
#include "study_model.hpp"

namespace ablate::app {
namespace {

int runModelFrontOnly(const std::string& outDir, bool quick) {
  const std::string machine = study::machineDescription();
  std::cout << "ablate bench --model-front" << (quick ? " --quick" : "") << " on " << machine
            << "\n";
  const std::vector<study::ModelRow> front = study::runModelFront({quick, &std::cout});
  study::writeModelFront(front, outDir, machine);
  std::cout << "wrote " << outDir << "/model_front.{csv,md}\n";
  return 0;
}

int runBench(const std::string& outDir, bool quick) {
  study::StudyOptions opt;
  opt.quick = quick;
  opt.log = &std::cout;
  const std::string machine = study::machineDescription();
  std::cout << "ablate bench" << (quick ? " --quick" : "") << " on " << machine << "\n";
  const study::StudyResult r = study::runStudy(opt);
  study::writeStudy(r, outDir, machine);
  std::cout << "wrote " << outDir << "/speed_vs_error.{csv,md,png}\n";
  const std::vector<study::ModelRow> front = study::runModelFront({quick, &std::cout});
  study::writeModelFront(front, outDir, machine);
  std::cout << "wrote " << outDir << "/model_front.{csv,md}\n";
  for (const study::Row& row : r.rows) {
    if (row.knee) {
      std::cout << "knee of " << row.caseName << ": " << row.family << ", h " << row.knobs.voxelMm
                << " mm\n";
    }
  }
  if (!r.allConverged()) {
    std::cerr << "ablate bench: an exact case does not converge (see the observed orders above)\n";
    return 1;
  }
  for (const study::ThreadCheck& c : r.threadChecks) {
    if (c.pairs == 0) {
      std::cerr << "ablate bench: case \"" << c.caseName
                << "\" has no rows to compare across thread counts (no run at 1 and at 2 "
                   "threads with the same voxel size)\n";
    } else if (!c.identical) {
      std::cerr << "ablate bench: case \"" << c.caseName
                << "\": results depend on the thread count\n";
    }
  }
  if (r.threadChecks.empty() || !r.threadIndependent()) {
    return 1;
  }
  return 0;
}

}  // namespace

CommandRunner registerBench(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "bench", "speed against error of the deposition settings (CSV, Markdown, PNG)");
  auto out = std::make_shared<std::string>("bench");
  auto quick = std::make_shared<bool>(false);
  cmd->add_option("--out", *out, "output folder");
  auto modelOnly = std::make_shared<bool>(false);
  cmd->add_flag("--quick", *quick, "the reduced study run in CI (about a minute)");
  cmd->add_flag("--model-front", *modelOnly,
                "only the model front: energy and coarse bioheat against a fine bioheat run");
  return [cmd, out, quick, modelOnly]() {
    if (!*cmd) {
      return -1;
    }
    return *modelOnly ? runModelFrontOnly(*out, *quick) : runBench(*out, *quick);
  };
}

}  // namespace ablate::app
