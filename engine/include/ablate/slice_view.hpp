#pragma once
// The slice a radiologist reads: an axial, coronal or sagittal plane of V_O resampled to
// square pixels in millimetres (so 1.5 mm slices are not squashed), at least `sizePx` on its
// long side, CT grey by window/level, with 2-pixel contours of the tumour, the ablation zone,
// the margin shell and the critical structures, the needle's path projected onto the plane,
// a 10 mm scale bar and the orientation letters. Text (letters, legend, the bar's length) is
// returned as labels with their positions, for the image layer to draw with a font: the
// engine links no font library.
//
// Index axes are taken as patient axes (i: right→left, j: anterior→posterior,
// k: inferior→superior, LPS with identity direction), so the view follows the radiological
// convention: the patient's right on the image's left, anterior (axial) or superior
// (coronal, sagittal) at the top.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "ablate/slice.hpp"

namespace ablate::render {

// A structure drawn with its own contour and legend entry (a `score.critical` label, say).
struct SliceStructure {
  std::string name;
  std::vector<std::uint8_t> mask;  // one byte per voxel of the CT grid, non-zero inside
  glm::vec3 color{1.0F, 0.2F, 0.8F};
};

struct SliceViewSettings {
  SliceSettings slice;             // axis, plane point, window/level, tumour class, colours
  int sizePx = 512;                // pixels on the long side, at least; never coarser than
                                   // the smallest voxel spacing
  int contourPx = 2;               // contour width in pixels
  double scaleBarMm = 10.0;        // length of the scale bar
  std::optional<glm::dvec3> needleBackMm;  // where the shaft leaves the view (entry or hub)
  std::optional<glm::dvec3> needleTipMm;   // the needle's tip; with needleBackMm, its path
  glm::vec3 needleColor{0.95F, 0.95F, 0.95F};
  std::string toolName = "needle";         // the path's legend entry
  std::vector<SliceStructure> structures;  // critical structures, each contoured and named
  void validate(const std::string& where = "slice") const;  // throws InputError
};

// A text for the image layer to draw: its top-left corner in pixels.
struct SliceLabel {
  std::string text;
  int xPx = 0;
  int yPx = 0;
  glm::vec3 color{1.0F};
  // Below 1: the image under the text's row (its measured width, one text height) is darkened
  // to this share before the text is drawn, so it reads over bright anatomy.
  float backdrop = 1.0F;
};

struct SliceView {
  Image image;
  double mmPerPx = 1.0;  // the square pixel's side
  int sliceIndex = 0;    // the voxel plane along the normal axis the view shows
  std::vector<SliceLabel> labels;
};

// The image's size and pixel spacing for a grid and view: square pixels of
// min(smallest voxel spacing, long side in mm / sizePx) mm, covering the grid's extent.
struct SliceRaster {
  int widthPx = 0;
  int heightPx = 0;
  double mmPerPx = 1.0;
};
[[nodiscard]] SliceRaster sliceRaster(const Grid& grid, SliceAxis axis, int sizePx);

// Renders the view. `margin` (a marginMask() result on the same grid) is optional.
[[nodiscard]] SliceView renderSliceView(const HuVolume& ct, const AblationState& state,
                                        const SliceViewSettings& settings,
                                        const std::vector<std::uint8_t>* margin = nullptr);

}  // namespace ablate::render
