#pragma once
// The bioheat tier's internals: the per-voxel loops (bioheat_kernel.cpp, compiled without
// contraction) and the electrode's voxels (bioheat_sources.cpp).
// Arrays cover the solved box padded by one ghost voxel on every side: index
// x + px*(y + py*z) with (px, py, pz) = box size + 2; only interior voxels are written.
#include <cstdint>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "ablate/bioheat.hpp"

namespace ablate::detail {

struct BioheatBox {
  glm::ivec3 padded{0};         // px, py, pz
  std::vector<double> tempC;    // temperature
  std::vector<double> nextC;    // the sweep's output
  std::vector<float> invCapacity;  // 1/C in K/J (0: held or insulating)
  std::vector<float> perfusion;    // w ρ_b c_b V in W/K (0 where not free)
  std::vector<float> gx, gy, gz;   // conductance to the +x, +y, +z neighbour, W/K
  std::vector<std::uint8_t> kind;  // VoxelKind
  std::vector<std::uint8_t> tissue;  // tissue class
  std::vector<float> omega;      // Arrhenius Ω
  std::vector<float> cem43Min;   // CEM43 minutes
  [[nodiscard]] std::size_t at(int x, int y, int z) const {
    return std::size_t(x) + std::size_t(padded.x) * (std::size_t(y) + std::size_t(padded.y) * std::size_t(z));
  }
};

enum VoxelKind : std::uint8_t { kFree = 0, kVessel = 1, kElectrode = 2, kOutside = 3, kInsulating = 4 };

// nextC = tempC + dt/C·(Σ G·(T_n − T) − w ρ_b c_b V·(T − T_b)) on the interior; returns
// Σ w ρ_b c_b V·(T − T_b) (W), summed per row in fixed lanes, rows and slices in order.
double bioheatSweep(BioheatBox& box, double dtS, double bloodC, int threads);

// Per-class damage constants for bioheatDamage.
struct DamageConstants {
  std::vector<double> aPerS, eaOverR;  // A and Ea/R per class
  double minArrheniusC = 43.0;
};
// Adds dtS at the current temperature to Ω and CEM43 of the free interior voxels.
void bioheatDamage(BioheatBox& box, const DamageConstants& d, double dtS, int threads);

// The voxels of an RF electrode (see RfElectrode): `held` (sorted; cooled only) at the
// coolant temperature, `heat` the (voxel, share of the power) pairs, shares summing to 1.
struct RfVoxels {
  std::vector<std::size_t> held;
  std::vector<std::pair<std::size_t, double>> heat;
};
RfVoxels rfVoxels(const ClassVolume& classes, const std::vector<ThermalTissue>& tissues,
                  const RfElectrode& electrode);

}  // namespace ablate::detail
