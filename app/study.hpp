#pragma once
// The speed-against-error study behind `ablate bench`: every exact case (half-space depth law,
// Gaussian-beam volume at normal and oblique incidence, 1-D chain) and a CT case (the liver
// phantom against a reference run at 4× finer rays and steps in double precision) swept over
// voxel size, ray spacing, step, splat kernel, precision and thread count; plus the cost of a
// small beam in a small and a large volume ("model only what a scene needs").
#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "exact_cases.hpp"

namespace ablate::study {

// What a setting family changes against the convergence family (trilinear, rays h/2, step h/2,
// double, 1 thread). The study decides by it, never by comparing a family's knobs, which
// sweeps and tables a family takes part in.
enum class Variation {
  None,                 // the convergence family itself: its observed order is printed
  Precision,            // float energy instead of double
  Threads,              // 2 threads: must give the same state as 1
  RaySpacing,           // rays at another fixed multiple of h
  RaySpacingQuadratic,  // rays at factor · h² / 1 mm (shrinking faster than h)
  Resolution,           // rays and step together at another multiple of h
  Kernel,               // a Gaussian splat kernel
  StepAndPrecision,     // step h in float
};

// A setting family: one curve of the plot, swept over voxel size.
struct Family {
  std::string name;
  exact::Knobs knobs;  // voxelMm is overwritten per point
  Variation variation = Variation::None;
  [[nodiscard]] bool convergence() const { return variation == Variation::None; }
  [[nodiscard]] bool raySpacingQuadratic() const {
    return variation == Variation::RaySpacingQuadratic;
  }
};

struct Row {
  std::string caseName;
  std::string family;
  Variation variation = Variation::None;  // the family's
  exact::Knobs knobs;
  double raySpacingMm = 0.0;
  double stepMm = 0.0;
  double value = 0.0;           // depth mm, volume mm³, length mm, or ablated mL (CT)
  double reference = 0.0;       // the exact value, or the reference run's
  double error = 0.0;           // |value − reference| / reference (CT: ablated-volume difference)
  double dice = -1.0;           // CT only (−1: not applicable)
  double secondsPerSimS = 0.0;  // wall time of deposition per simulated second
  std::uint64_t stateHash = 0;
  bool pareto = false;
  bool knee = false;
  // The plotted error: relative error for exact cases, 1 − Dice for the CT case.
  [[nodiscard]] double plotError() const { return dice >= 0.0 ? 1.0 - dice : error; }
};

struct Convergence {
  std::string caseName;
  std::string family;
  std::vector<double> voxelMm;
  std::vector<double> error;
  std::vector<double> order;  // log(e_i / e_{i+1}) / log(h_i / h_{i+1})
  bool converged = false;     // errors fall at every refinement
};

struct Scaling {
  int smallVoxels = 64;
  int largeVoxels = 512;
  int threads = 1;
  double muPerMm = 0.0;
  double smallStepS = 0.0;  // median wall time of one step
  double largeStepS = 0.0;
  [[nodiscard]] double ratio() const { return largeStepS / smallStepS; }
};

struct ThreadCheck {
  std::string caseName;
  int pairs = 0;           // (1 thread, more threads) row pairs compared
  bool identical = false;  // pairs > 0 and none differed: nothing compared is no pass
};

struct StudyOptions {
  bool quick = false;
  std::ostream* log = nullptr;  // progress lines (may be null)
};

struct StudyResult {
  bool quick = false;
  std::vector<Row> rows;
  std::vector<Convergence> convergence;
  std::vector<Scaling> scaling;
  std::vector<ThreadCheck> threadChecks;
  [[nodiscard]] bool allConverged() const;
  [[nodiscard]] bool threadIndependent() const;
};

[[nodiscard]] StudyResult runStudy(const StudyOptions& options);

// Marks each case's Pareto front (no other row of the case is both faster and more accurate)
// and its knee (the front point farthest from the chord joining the front's ends, log-log).
void markFront(std::vector<Row>& rows);

// Writes speed_vs_error.csv, speed_vs_error.md and speed_vs_error.png into `outDir`.
void writeStudy(const StudyResult& result, const std::filesystem::path& outDir,
                const std::string& machine);

// A line about this machine for the report: CPU model and core count.
[[nodiscard]] std::string machineDescription();

}  // namespace ablate::study
