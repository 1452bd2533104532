#pragma once
// The viewer's CT-guided mode (render.guidance "ct"): the slices the trainee sees are those of
// the last control scan, blanked outside its slab, with the needle drawn as it was at the scan.
#include <array>
#include <optional>

#include "ablate/needle.hpp"
#include "ablate/render.hpp"
#include "session.hpp"

namespace ablate::viewer {

// The three slice views (axial, coronal, sagittal) of `scan`: through its centre, every row
// outside the slab's CT slices black, the track entry → tip drawn; all black before any scan.
[[nodiscard]] std::array<render::Image, 3> scanSlices(const app::Session& session,
                                                      const std::optional<ControlScan>& scan,
                                                      const std::optional<NeedlePose>& track);

// Draws the shaft entry → tip onto slice views made by app::Session::slices (one pixel a
// voxel: axial (i, j), coronal (i, nz−1−k), sagittal (j, nz−1−k)), projected along each
// view's normal.
void drawTrack(std::array<render::Image, 3>& views, const Grid& g, const glm::dvec3& entryMm,
               const glm::dvec3& tipMm);

}  // namespace ablate::viewer
