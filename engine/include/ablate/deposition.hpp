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
// result does not depend on the kernel either (deposition/absorption.hpp).
//
// Determinism: the result of a step is, bit for bit, that of processing the rays one after
// another in the order given, whatever the kernel and whatever the thread count: who runs
// the rays is the DepositionScheduler's business (deposition_scheduler.hpp), steered by
// SchedulerPolicy (scheduler_policy.hpp); docs/deposition-threading.md explains both.
//
// Where each concept lives (engine/src/deposition/): absorption.hpp, equation (6);
// splat_kernels.hpp, the kernels and brick marking; ray_march.hpp, clipping, steps and the
// march; task_graph.*, footprints and the graph; executor.*, owners, look-ahead and
// stealing; scheduler.cpp, the rules; energy_state.cpp, V_E and the tissue tables;
// deposit.cpp, one step.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "ablate/beam.hpp"
#include "ablate/deposition_scheduler.hpp"
#include "ablate/scheduler_policy.hpp"
#include "ablate/tissue.hpp"

namespace ablate {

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
  SchedulerPolicy scheduling;    // with threads: how rays are cut and run; results do not depend on it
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
  // The rays run on this state's own scheduler(), or on `scheduler` (one per tool, say).
  Ledger deposit(std::span<const Ray> rays, const DepositionSettings& settings);
  Ledger deposit(std::span<const Ray> rays, const DepositionSettings& settings,
                 DepositionScheduler& scheduler);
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

  // Sets each voxel's energy to its threshold times clamp(fill[i], 0, 1): how another physics
  // model (the bioheat tier's damage, fill = min(1, Ω) or CEM43/240) drives the ablated mask,
  // the score and the renderer, which read only energy and threshold. fill 1 makes a voxel
  // ablated (exactly its threshold); a heat sink or threshold-0 tissue stays unablated. The
  // ledger is untouched (no rays ran); bricks with a changed voxel get a new version. The
  // energy model never calls it. InputError naming `fill` when its size is not the grid's.
  void setFill(std::span<const float> fill);

  // Change tracking for consumers (renderer, viewer), each keeping its own last-seen version:
  // version() counts deposition steps and threshold edits; brickVersion()[b] is the version
  // of the last step or edit that changed a voxel's energy or threshold in brick b (index
  // bx + nbx*(by + nby*bz), bricks of 2^kBrickLog2 voxels).
  [[nodiscard]] glm::ivec3 brickCounts() const { return bricks_; }
  [[nodiscard]] std::uint32_t version() const { return version_; }
  [[nodiscard]] const std::vector<std::uint32_t>& brickVersion() const { return brickVersion_; }

  // Who ran the rays of the steps deposit(rays, settings) took (its graphs and counters).
  [[nodiscard]] const DepositionScheduler& scheduler() const { return scheduler_; }

  // Bytes of per-voxel state this object holds (tissue class + energy + brick versions).
  [[nodiscard]] std::size_t stateBytes() const;

 private:
  template <class T>
  Ledger depositImpl(std::span<const Ray> rays, const DepositionSettings& s, T* energy,
                     DepositionScheduler& scheduler);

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
  std::vector<std::int16_t> brickClass_;  // per brick: its one tissue class (see energy_state.cpp), or -1
  Ledger total_;
  DepositionScheduler scheduler_;
};

}  // namespace ablate
