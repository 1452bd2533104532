#pragma once
// Tissue response: what each voxel does with energy (attenuation, latent threshold). How it
// looks is the renderer's transfer functions' business, not the tissue's. Voxels carry one byte
// of tissue class; the per-class values live in a table, so the engine's state stays at a few
// bytes per voxel.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "ablate/volume.hpp"

namespace ablate {

using HuVolume = Volume<std::int16_t>;     // V_O: CT numbers in HU, never modified
using LabelVolume = Volume<std::uint8_t>;  // segmentation label values
using ClassVolume = Volume<std::uint8_t>;  // tissue class per voxel (index into a TissueTable)

struct Tissue {
  std::string name;
  double attenuationPerMm = 0.0;  // μ: a step of length Δs absorbs α = 1 − exp(−μ·Δs)
  double thresholdJPerMl = 0.0;   // latent energy at which the tissue is ablated, J per mL
  bool heatSink = false;          // absorbs energy but never counts as ablated (vessels)
  void validate(const std::string& where) const;  // throws InputError naming the field
};

// Class 0 is always present: what a voxel is when no rule matches (air, outside the body).
struct TissueTable {
  std::vector<Tissue> tissues;
  [[nodiscard]] int find(const std::string& name) const;  // -1 when absent
  void validate(const std::string& where) const;
};

// How voxels get their class: HU ranges first (in order, the first matching range wins),
// then label rules, which override HU ("label wins").
struct HuRule {
  double loHu = 0.0;
  double hiHu = 0.0;  // inclusive range [lo, hi]
  int tissue = 0;
};
struct TissueRules {
  TissueTable table;
  std::vector<HuRule> huRules;
  std::map<int, int> labelRules;  // label value -> tissue class
  void validate(const std::string& where) const;
};

// Builds the class volume. `labels` may be null; when given it must share the CT's grid.
ClassVolume classify(const HuVolume& ct, const LabelVolume* labels, const TissueRules& rules);

// The paper's baseline transfer function (section 4.1, step 1): what the renderer's opacity
// side starts from. The energy-derived density of a voxel is baseline · (1 − min(1, E/E_th)),
// falling smoothly to zero as the voxel takes up its latent energy.
struct PiecewiseLinear {
  std::vector<std::pair<double, double>> points;  // (x, y), x strictly increasing
  [[nodiscard]] double operator()(double x) const;
};

}  // namespace ablate
