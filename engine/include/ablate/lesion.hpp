#pragma once
// Planted lesions: a synthetic tumour inserted into a real CT so any normal scan becomes a
// practice case. Deterministic for a seed.
#include <cstdint>
#include <string>

#include <glm/vec3.hpp>

#include "ablate/tissue.hpp"

namespace ablate {

struct LesionSpec {
  glm::dvec3 centerMm{0.0};  // world (LPS) position of the centre
  glm::dvec3 radiiMm{10.0};  // semi-axes along world x, y, z
  double lobulation = 0;     // 0 = ellipsoid; up to 0.5: seeded bumps of that relative height
  std::uint64_t seed = 1;
  double contrastHu = -40;  // lesion HU minus the median HU of its surroundings
  double edgeMm = 1.5;      // width of the smooth boundary
  int label = 1;            // label value written inside the boundary (1..255)
  std::string name = "tumour";
  void validate(const std::string& where) const;  // throws InputError naming the field
};

// Writes the lesion into `hu` and `labels` (which must share a grid). The lesion's volume
// (voxels labelled) is 4/3·π·a·b·c for any lobulation, to within a voxel layer. Voxels
// farther than edgeMm/2 outside the boundary are left unchanged. Inside, HU becomes the
// surroundings' median + contrastHu plus half of the local texture (HU − median); across the
// boundary it blends smoothly into the original. Returns the number of voxels labelled.
std::size_t plantLesion(HuVolume& hu, LabelVolume& labels, const LesionSpec& spec);

}  // namespace ablate
