#pragma once
// Radiologist's slice views: an axial, coronal or sagittal plane of V_O through a point, in
// CT window/level grey, with contours of the tumour, the ablation zone and the margin shell.
// Index axes are taken as the patient axes (i: right→left, j: anterior→posterior,
// k: inferior→superior, as in LPS grids with identity direction); one pixel per voxel.
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "ablate/deposition.hpp"
#include "ablate/render.hpp"
#include "ablate/tissue.hpp"

namespace ablate::render {

enum class SliceAxis { Axial, Coronal, Sagittal };

struct SliceSettings {
  SliceAxis axis = SliceAxis::Axial;
  glm::dvec3 throughMm{0.0};  // world point the plane passes through (e.g. the tool tip)
  double windowHu = 400.0;    // width of the grey ramp
  double levelHu = 40.0;      // centre of the grey ramp
  int tumourClass = -1;       // tissue class of the tumour; -1: no tumour or margin contour
  bool ablationContour = true;
  glm::vec3 tumourColor{0.1F, 1.0F, 0.1F};
  glm::vec3 ablationColor{1.0F, 0.85F, 0.0F};
  glm::vec3 marginColor{0.2F, 0.6F, 1.0F};
  void validate(const std::string& where = "slice") const;  // throws InputError
};

// Voxels within marginMm (Euclidean, in mm, between voxel centres) of a voxel of class
// `tumourClass`, the tumour included: the 5 mm margin is this mask's boundary.
[[nodiscard]] std::vector<std::uint8_t> marginMask(const ClassVolume& classes, int tumourClass,
                                                   double marginMm);

// Renders the slice. `margin` (a marginMask() result on the same grid) is optional; without it
// no margin contour is drawn. Pixel (x, y): axial (i, j), coronal (i, nz−1−k),
// sagittal (j, nz−1−k). Contours are drawn on the pixels of a mask that touch its outside.
[[nodiscard]] Image renderSlice(const HuVolume& ct, const AblationState& state,
                                const SliceSettings& settings,
                                const std::vector<std::uint8_t>* margin = nullptr);

// Throws InputError ("slice", "slice.margin") unless the CT, the state and the margin mask
// (optional) share one grid.
void checkSliceInputs(const HuVolume& ct, const AblationState& state,
                      const std::vector<std::uint8_t>* margin);

// The slice index (along the plane's normal axis) that `settings.throughMm` falls in,
// clamped to the grid.
[[nodiscard]] int sliceIndex(const Grid& grid, const SliceSettings& settings);

}  // namespace ablate::render
