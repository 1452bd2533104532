#pragma once
// What a run checks before its first step, in one place, so that `ablate validate` and
// `ablate run` refuse the same scenarios with the same message: the caps on time and memory
// (scenarios/README.md, "Bounds"), and the checks that need the volume's grid (camera, ray
// count, beam.stepMm, the power a step delivers). Every error names the scenario file and the
// JSON path as written, or the command-line option that overrode it.
#include <cstdint>
#include <optional>
#include <string>

#include "case.hpp"
#include "scenario.hpp"

namespace ablate::app {

// The caps, a line each (the README's table states each with its reason).
struct RunLimits {
  std::int64_t maxSteps = 1'000'000;           // simulation.durationS / dtS
  double maxRaysPerStep = double(1 << 20);     // rays cast each step (beam)
  std::int64_t maxVoxels = std::int64_t(1) << 28;  // CT voxels, phantom or file
  int maxPhantomSizeVoxels = 512;              // volume.sizeVoxels
  std::int64_t maxFramePixels = std::int64_t(2048) * 2048;  // render.widthPx × heightPx (or --render-size²)
  int maxSidePx = 4096;                        // render.widthPx, heightPx, slices.sizePx
  std::size_t maxFrames = 10'000;              // render.framesAtS entries
  double maxPowerW = 1e6;                      // device.keyframes[i].powerW
  double maxCoordinateMm = 1e6;                // |tipMm|, |eyeMm|, |targetMm| components
  double minStepFraction = 1e-3;               // beam.stepMm >= this × the smallest spacing
};
inline constexpr RunLimits kRunLimits{};

// Overrides from the command line, named in errors by their option.
struct RunOverrides {
  std::optional<double> durationS;  // --duration
  std::optional<int> renderSizePx;  // --render-size
};

// The number of steps of dtS in the run; InputError at simulation.durationS (or --duration)
// when it is below one step or over kRunLimits.maxSteps.
[[nodiscard]] std::int64_t checkedStepCount(const Scenario& s, const std::optional<double>& durationS);

// The checks needing no volume: step count, frame and slice sizes, frame count, keyframe power
// and coordinates. parseScenario runs them, so every command sees them.
void checkScenarioBounds(const Scenario& s);

// Whole numbers below 1e15 in full (caps read "1048576"), others as a stream writes them; and
// the error for a value over its cap, naming the field and the cap.
[[nodiscard]] std::string capNumber(double v);
[[noreturn]] void overCap(const Scenario& s, const std::string& path, const std::string& what,
                          double cap, const std::string& unit);

// Everything else a run checks before its first step: the CT's voxel count, the ray count per
// step, beam.stepMm against the grid, the camera, and the overrides.
void preflightRun(const Scenario& s, const Case& c, const RunOverrides& o);

}  // namespace ablate::app
