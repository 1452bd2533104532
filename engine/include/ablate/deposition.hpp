#pragma once
// Energy deposition (paper section 3, equations (1)–(6)), on the two-volume state:
// the tissue classes (derived from V_O and labels, never changed) and the energy volume V_E.
//
// One deposition step marches every ray through the grid. Each sample at the midpoint of a
// step of length Δs splats the ray's energy E onto a voxel neighbourhood with weights w_i
// summing to one over voxels inside the grid; voxel i absorbs
//     ΔE_i = min(w_i · E · α_i, E_th,i − E_i),   α_i = 1 − exp(−μ_i · Δs),
// (a voxel within a relative 1e-12 of its threshold is taken to reach it exactly),
// and the ray continues with E − Σ ΔE_i until it leaves the grid (escaped) or falls below
// cutoffFraction of its starting energy (cut off).
//
// Interior trilinear samples update their eight voxels in one kernel (scalar, or AVX2 where
// the CPU has it): the same IEEE operations in the same order, no fused multiply-add, so the
// result does not depend on the kernel either (see Splat8Scalar in deposition.cpp).
//
// Determinism: the result of a step is, bit for bit, that of processing the rays one after
// another in the order given. With several threads, each ray is cut into segments of
// segmentSteps steps (tasks); a task runs after its ray's previous segment and after every
// earlier task (in ray order, then segment order) whose brick footprint shares one of its
// 8³ bricks. Every brick therefore sees its updates in the sequential order, and tasks that
// share no brick commute exactly, so the outcome matches the sequential order for any thread
// count and any segment length. Rays that all start in one place (a needle's tip, a cone's
// apex) serialise only their first segments and pipeline the rest. Ledger sums are reduced
// in ray order.
//
// The task graph depends only on the rays' geometry (and the grid and step settings): it is
// kept from step to step while the tool stays put, whatever its power, and rebuilt when it
// moves (scheduleBuilds()), unless the last graph was too narrow to pay for building one
// every step (rebuildMinTasksPerWave): then a moving tool's steps, and the first step, run
// on one thread until the rays repeat; so does a step whose rays, the step before, died
// early (minLiveStepFraction). Each thread owns blocks of consecutive rays (so that
// neighbouring rays' voxels stay in its core's cache), or in a narrow graph part i of every
// ray (alongRaysBelowTasksPerWave, so that the chain where the rays cross stays on one
// core), runs its tasks in wave order as their predecessors finish, and takes another
// thread's ready task only when none of its own is ready. A graph narrower than
// minTasksPerWave runs on one thread.
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "ablate/beam.hpp"
#include "ablate/tissue.hpp"

namespace ablate {

namespace detail {
struct DepositionSchedule;  // the threaded deposition's task graph (deposition.cpp)
}

enum class SplatKernelType { Trilinear, Gaussian };
struct SplatKernel {
  SplatKernelType type = SplatKernelType::Trilinear;
  double sigmaVoxels = 0.6;  // Gaussian only
  int radiusVoxels = 1;      // Gaussian only: the box of (2r+1)³ voxels around the nearest one
};

enum class EnergyPrecision { Float, Double };

struct DepositionSettings {
  SplatKernel kernel;
  double stepMm = 0.0;           // 0: the grid's smallest spacing
  double cutoffFraction = 1e-6;  // stop a ray below this fraction of its starting energy
  int threads = 1;               // >= 1; results do not depend on it
  bool simd = true;              // AVX2 kernel where the CPU has it; results do not depend on it
  int segmentSteps = 32;         // >= 1; steps per scheduled task with threads; results do not depend on it
  // Threads: a step whose task graph has fewer tasks per wave than this (on average; the
  // bound on its speed-up) runs on one thread. 4 from measurements on a 2-core machine: with
  // owners along the rays (below) a focused beam at 4.5 tasks per wave ran 1.2× faster on
  // two threads than on one (with ray blocks, 1.1–1.5× slower, which had set 5 before).
  // Results do not depend on it.
  double minTasksPerWave = 4.0;
  // Threads: in a graph with fewer tasks per wave than this, thread i owns part i of every
  // ray (its live steps split evenly) instead of blocks of neighbouring rays: a narrow graph's
  // longest chain runs through consecutive rays' segments where they cross (a focus, a
  // needle's tip), and ray blocks hand it from core to core with its cache lines. 16 from
  // measurements on a 2-core machine, two threads against one: cone (6.8 tasks per wave),
  // needle (6.2) and focused beam (4.5) 1.2–1.3× along the rays against 1.0–1.2× with
  // blocks; the 128² parallel beam (43) 0.9× along the rays against 1.2× with blocks in
  // tissue that absorbs its rays inside. 0: always blocks; infinity: always along the rays.
  // Results do not depend on it.
  double alongRaysBelowTasksPerWave = 16.0;
  // Threads, rays changed since the last step (a moving tool): a new graph costs about as
  // much as marching a narrow one on one thread, and only pays within the step if the graph
  // is wide. So when the rays differ from the last step's and the last graph built (none:
  // width 0) had fewer tasks per wave than this, the step runs on one thread and builds
  // none; a graph is built once the rays repeat (the tool held still for a step), and kept
  // while they do. 64 from measurements on a 2-core machine with the tool moved every step:
  // rebuilding broke even for a 128² parallel beam (43 tasks per wave) and lost for the 64²
  // one (22: 0.8×), cones and needles (6–7: 0.8–0.95×). Infinity: never rebuild for a moving
  // tool. Results do not depend on it.
  double rebuildMinTasksPerWave = 64.0;
  // Threads: when the last step with the same rays marched less than this fraction of the
  // steps their task graph covers (rays absorbed or cut off before they cross the grid), the
  // step runs on one thread: its tasks then carry too little work for their scheduling. 0.5
  // from measurements on a 2-core machine through 256³: at 0.27 of the covered steps two
  // threads took 1.3× as long as one for a cone and a needle (as long for a 128² parallel
  // beam), at 0.54 about as long, at 0.77 and above up to 1.45× less. Results do not depend
  // on it.
  double minLiveStepFraction = 0.5;
  void validate(const std::string& where = "deposition") const;
};

// Energy accounting in J, in double. emitted = absorbed + escaped + cutoff, to rounding.
struct Ledger {
  double emittedJ = 0.0;
  double absorbedJ = 0.0;
  double escapedJ = 0.0;  // rays that left or missed the grid
  double cutoffJ = 0.0;   // what stopped rays still carried
  std::uint64_t rays = 0;
  std::uint64_t raySteps = 0;  // samples splatted
  [[nodiscard]] double imbalanceJ() const { return emittedJ - absorbedJ - escapedJ - cutoffJ; }
  Ledger& operator+=(const Ledger& o);
};

class AblationState {
 public:
  static constexpr int kBrickLog2 = 3;  // 8³-voxel bricks for scheduling and dirty tracking

  AblationState(ClassVolume tissueClass, TissueTable table,
                EnergyPrecision precision = EnergyPrecision::Float);

  [[nodiscard]] const Grid& grid() const { return classes_.grid(); }
  [[nodiscard]] const ClassVolume& tissueClass() const { return classes_; }
  [[nodiscard]] const TissueTable& tissues() const { return table_; }
  [[nodiscard]] EnergyPrecision precision() const { return precision_; }

  [[nodiscard]] double energyJ(std::size_t voxel) const {
    return precision_ == EnergyPrecision::Float ? double(energyF_[voxel]) : energyD_[voxel];
  }
  [[nodiscard]] double thresholdJ(std::size_t voxel) const {
    return double(thresholdJ_[classes_[voxel]]);
  }
  // A voxel is ablated once its energy has reached its threshold (exactly reaching counts).
  // Tissue with threshold 0 (air) or marked as a heat sink is never ablated.
  [[nodiscard]] bool ablated(std::size_t voxel) const {
    const std::uint8_t c = classes_[voxel];
    return ablatable_[c] && energyJ(voxel) >= double(thresholdJ_[c]);
  }
  // Fraction of the latent energy taken up, in [0, 1] (1 where the threshold is 0).
  [[nodiscard]] double fill(std::size_t voxel) const;

  // The energy volume as float32 J per voxel (a copy in double precision mode).
  [[nodiscard]] Volume<float> energyVolume() const;
  [[nodiscard]] std::span<const float> energyFloat() const { return energyF_; }
  [[nodiscard]] std::span<const double> energyDouble() const { return energyD_; }

  // One deposition step with the given rays. Returns the step's ledger (also accumulated).
  Ledger deposit(std::span<const Ray> rays, const DepositionSettings& settings);
  [[nodiscard]] const Ledger& total() const { return total_; }

  [[nodiscard]] std::size_t ablatedCount() const;
  [[nodiscard]] double totalEnergyJ() const;  // sum over voxels, in double
  [[nodiscard]] bool allFinite() const;
  // FNV-1a 64 over the energy volume's bytes: equal states, equal hashes.
  [[nodiscard]] std::uint64_t stateHash() const;

  // Changes tissue class `tissueClass`'s absorption μ and latent threshold from the next
  // deposition step on (the viewer edits them live, between steps). Validated like the tissue
  // table: InputError naming tissues[c].attenuationPerMm / .thresholdJPerMl, or tissueClass.
  // The energy already absorbed stays exactly as it is (the edit creates or destroys none and
  // the ledger is untouched): with a raised threshold a saturated voxel has room again and
  // absorbs on; with a lowered one, voxels whose energy reaches the new threshold count as
  // ablated (fill 1) and keep their energy above it, absorbing nothing more. A changed
  // threshold is a new version: every brick holding a voxel of that class is marked with it,
  // so renderers and counters re-derive them. A change of μ alone alters nothing stored and
  // marks nothing; an edit to the current values is a no-op.
  void setTissueResponse(std::uint8_t tissueClass, double attenuationPerMm, double thresholdJPerMl);

  // Change tracking for consumers (renderer, viewer), each keeping its own last-seen version:
  // version() counts deposition steps and threshold edits; brickVersion()[b] is the version
  // of the last step or edit that changed a voxel's energy or threshold in brick b (index
  // bx + nbx*(by + nby*bz), bricks of 2^kBrickLog2 voxels).
  [[nodiscard]] glm::ivec3 brickCounts() const { return bricks_; }
  [[nodiscard]] std::uint32_t version() const { return version_; }
  [[nodiscard]] const std::vector<std::uint32_t>& brickVersion() const { return brickVersion_; }

  // How many task graphs the threaded deposition has built: one per change of the rays'
  // geometry (origins, directions, which rays carry energy), of the grid step, the kernel's
  // reach, segmentSteps or minTasksPerWave, except while a narrow graph's tool keeps moving
  // (see rebuildMinTasksPerWave); a tool that stays put reuses its graph, whatever its power.
  [[nodiscard]] std::uint64_t scheduleBuilds() const { return scheduleBuilds_; }
  // How many deposition steps ran on more than one thread (the others on one: threads = 1,
  // few rays, or one of the rules above).
  [[nodiscard]] std::uint64_t threadedSteps() const { return threadedSteps_; }
  // Tasks per wave (the bound on its speed-up) of the last task graph built; 0 before any.
  [[nodiscard]] double scheduleTasksPerWave() const;

  // Bytes of per-voxel state this object holds (tissue class + energy + brick versions).
  [[nodiscard]] std::size_t stateBytes() const;

 private:
  template <class T>
  Ledger depositImpl(std::span<const Ray> rays, const DepositionSettings& s, T* energy);

  ClassVolume classes_;
  TissueTable table_;
  EnergyPrecision precision_;
  std::vector<float> energyF_;
  std::vector<double> energyD_;
  std::vector<double> muPerMm_;    // per class
  std::vector<float> thresholdJ_;  // per class, J per voxel
  std::vector<bool> ablatable_;    // per class
  glm::ivec3 bricks_{0};
  std::uint32_t version_ = 0;
  std::vector<std::uint32_t> brickVersion_;
  std::vector<std::int16_t> brickClass_;  // per brick: its one tissue class (see deposition.cpp), or -1
  Ledger total_;
  std::shared_ptr<const detail::DepositionSchedule> schedule_;  // the last one built (threads)
  std::uint64_t scheduleBuilds_ = 0;
  std::uint64_t lastGeometry_ = 0;  // geometryKey() of the last threaded step's rays
  std::vector<std::uint32_t> lastRaySteps_;  // and the steps each of them marched
  std::uint64_t threadedSteps_ = 0;
};

}  // namespace ablate
