#pragma once
// The margin map of ablation-confirmation tools: the tumour's surface coloured by its local
// margin m(t) (SCORE.md): red where m < 0 (tumour left outside the zone), amber where
// 0 ≤ m < marginMm (covered, margin insufficient), green where m ≥ marginMm. Two orthographic
// views, from the camera's side and from the opposite side, so every part of the surface is
// seen. The surface is drawn smooth: the solid tumour its surface voxels enclose, blurred by
// a Gaussian of under a voxel on each axis, is ray-cast at its half level, each point
// coloured by the margin of its nearest surface voxel and shaded by the surface's normal. A
// colour bar names the three classes with their share of the surface. Texts are labels for
// the image layer, as in slice_view.hpp.
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "ablate/grid.hpp"
#include "ablate/render.hpp"
#include "ablate/scoring.hpp"
#include "ablate/slice_view.hpp"

namespace ablate::render {

struct MarginMapSettings {
  double marginMm = 5.0;               // the score's target margin: amber below, green above
  int widthPx = 1024;                  // both views side by side
  int heightPx = 560;                  // the views and the colour bar below them
  glm::dvec3 viewDir{0.0, 0.0, -1.0};  // the first view looks along this world direction
  glm::dvec3 up{0.0, -1.0, 0.0};       // world direction shown upwards
  glm::vec3 belowZeroColor{0.90F, 0.12F, 0.10F};
  glm::vec3 belowMarginColor{1.00F, 0.65F, 0.05F};
  glm::vec3 atLeastMarginColor{0.15F, 0.80F, 0.25F};
  glm::vec3 backgroundColor{0.08F, 0.08F, 0.10F};
  void validate(const std::string& where = "marginMap") const;  // throws InputError
};

// The colour of a margin's class (marginClass(), scoring.hpp).
[[nodiscard]] glm::vec3 marginColor(double marginMm, const MarginMapSettings& settings);

struct MarginMap {
  Image image;
  std::vector<SliceLabel> labels;
  // Orthographic projection of each view: pixel = centrePx + scalePxPerMm·(dot(p−c, right),
  // −dot(p−c, up)).
  struct View {
    glm::dvec3 right{1.0, 0.0, 0.0};
    glm::dvec3 up{0.0, 1.0, 0.0};
    glm::dvec3 forward{0.0, 0.0, -1.0};
    glm::dvec2 centrePx{0.0};
  };
  View views[2];
  glm::dvec3 centreMm{0.0};
  double scalePxPerMm = 1.0;
  [[nodiscard]] glm::dvec2 pixelOf(int view, const glm::dvec3& worldMm) const;
};

// Renders the map of `surface` (Score::surfaceMargins) on `grid`. An empty surface gives the
// background with a label saying there is no tumour.
[[nodiscard]] MarginMap renderMarginMap(const Grid& grid, const std::vector<SurfaceMargin>& surface,
                                        const MarginMapSettings& settings);

}  // namespace ablate::render
