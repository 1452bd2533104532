// The `ablate` command line. Until the scenario runner lands, `ablate demo` runs a small
// built-in deposition case and prints its energy ledger.
#include <cstdio>
#include <exception>
#include <iostream>
#include <memory>

#include "commands.hpp"

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"
#include "ablate/error.hpp"

namespace ablate::app {
namespace {

int runDemo(int steps, int threads) {
  using namespace ablate;
  // A 64³ block of soft tissue (1 mm voxels) with an RF needle at its centre.
  Grid g;
  g.size = {64, 64, 64};
  g.spacingMm = {1.0, 1.0, 1.0};
  g.originMm = {-31.5, -31.5, -31.5};
  TissueTable table;
  table.tissues.push_back({"air", 0.0, 0.0, false});
  table.tissues.push_back({"liver", 0.25, 1240.0, false});
  AblationState state(ClassVolume(g, std::uint8_t{1}), table);

  BeamSpec beam;
  beam.shape = NeedleBeam{20.0};
  beam.rays = 512;
  ToolState tool;
  tool.tipMm = {0.0, 0.0, 10.0};
  tool.orientation = orientationFromDirection({0.0, 0.0, 1.0});
  tool.energyOn = true;
  tool.powerW = 60.0;
  const double dtS = 1.0;
  DepositionSettings settings;
  settings.threads = threads;
  for (int s = 0; s < steps; ++s) state.deposit(castRays(beam, tool, tool.powerW * dtS), settings);

  const Ledger& l = state.total();
  std::printf("Ablate demo: RF needle, 60 W for %d s in a 64^3 liver block (1 mm voxels)\n", steps);
  std::printf(
      "  emitted   %14.6f J\n  absorbed  %14.6f J\n  escaped   %14.6f J\n  cut off   %14.6f J\n",
      l.emittedJ, l.absorbedJ, l.escapedJ, l.cutoffJ);
  std::printf("  imbalance %14.3e J (relative %.3e)\n", l.imbalanceJ(),
              l.imbalanceJ() / l.emittedJ);
  std::printf("  ablated   %14.3f mL (%zu voxels)\n",
              double(state.ablatedCount()) * g.voxelVolumeMl(), state.ablatedCount());
  std::printf("  state hash %016llx\n", static_cast<unsigned long long>(state.stateHash()));
  return 0;
}

}  // namespace

CommandRunner registerDemo(CLI::App& app) {
  auto* cmd = app.add_subcommand("demo", "run the built-in deposition demo and print its ledger");
  auto steps = std::make_shared<int>(60);
  auto threads = std::make_shared<int>(1);
  cmd->add_option("--steps", *steps, "time steps of 1 s")->check(integerIn(1, 1000000));
  cmd->add_option("--threads", *threads, "worker threads")->check(integerIn(1, 256));
  return [cmd, steps, threads]() { return *cmd ? runDemo(*steps, *threads) : -1; };
}

}  // namespace ablate::app
