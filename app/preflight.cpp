// The checks a run makes before its first step that need the volume (see preflight.hpp).
#include "preflight.hpp"

#include <cmath>
#include <numbers>

#include "session.hpp"

namespace ablate::app {

namespace {

// The rays a beam casts each step, counted before any is made: the ray count, or the
// aperture's area over the ray spacing squared (the spacing resolved against the grid).
double raysPerStep(const BeamSpec& b, double spacingMm, bool& counted) {
  double radiusMm = 0.0;
  bool square = false;
  if (const auto* p = std::get_if<ParallelBeam>(&b.shape)) {
    radiusMm = p->radiusMm;
    square = p->aperture == ApertureShape::Square;
  } else if (const auto* c = std::get_if<ConeBeam>(&b.shape)) {
    radiusMm = c->radiusMm;
  } else if (const auto* f = std::get_if<FocusedBeam>(&b.shape)) {
    radiusMm = f->radiusMm;
  }
  counted = radiusMm == 0.0;  // a point source: needle or cone from its apex
  if (counted) {
    return double(b.rays);
  }
  const double across = radiusMm / spacingMm;
  return square ? 4.0 * across * across : std::numbers::pi * across * across;
}

}  // namespace

void preflightRun(const Scenario& s, const Case& c, const RunOverrides& o) {
  const Grid& g = c.ct.grid();
  const std::int64_t voxels = std::int64_t(g.size.x) * g.size.y * g.size.z;
  if (voxels > kRunLimits.maxVoxels) {
    overCap(s, s.volume.path ? "volume.path" : "volume.sizeVoxels",
            std::to_string(g.size.x) + " × " + std::to_string(g.size.y) + " × " +
                std::to_string(g.size.z) + " voxels",
            double(kRunLimits.maxVoxels), "voxels");
  }
  (void)checkedStepCount(s, o.durationS);
  if (o.renderSizePx) {
    if (std::int64_t(*o.renderSizePx) * *o.renderSizePx > kRunLimits.maxFramePixels) {
      throw InputError("--render-size", std::to_string(*o.renderSizePx) + "² pixels a frame is "
                                        "over the cap of " +
                                            std::to_string(kRunLimits.maxFramePixels) + " pixels");
    }
  }
  const double minStepMm = kRunLimits.minStepFraction * g.minSpacingMm();
  if (s.deposition.stepMm > 0.0 && s.deposition.stepMm < minStepMm) {
    throw InputError(where(s, "beam.stepMm"),
                     capNumber(s.deposition.stepMm) + " mm is below the cap of " + capNumber(minStepMm) +
                         " mm (1/1000 of the smallest voxel spacing, " + capNumber(g.minSpacingMm()) +
                         " mm): the steps along each ray would not end");
  }
  const double spacingMm = s.beam.raySpacingMm > 0.0 ? s.beam.raySpacingMm : 0.5 * g.minSpacingMm();
  bool counted = false;
  const double rays = raysPerStep(s.beam, spacingMm, counted);
  if (rays > kRunLimits.maxRaysPerStep) {
    overCap(s, counted ? "beam.rays" : "beam.raySpacingMm",
            "about " + capNumber(rays) + " rays a step (aperture over raySpacingMm " + capNumber(spacingMm) +
                " mm)",
            kRunLimits.maxRaysPerStep, "rays");
  }
  // The camera as the renderer will build it (render.camera errors are named as written).
  try {
    (void)scenarioCamera(s, g);
  } catch (const InputError& e) {
    throw InputError(where(s, "render." + e.where()), e.problem());
  }
}

}  // namespace ablate::app
