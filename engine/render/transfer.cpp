// Transfer functions, cameras and settings: the value types of the renderer.
#include <algorithm>
#include <cmath>
#include <string>

#include <glm/geometric.hpp>

#include "ablate/error.hpp"
#include "ablate/piecewise_linear.hpp"
#include "ablate/render.hpp"

namespace ablate::render {
namespace {

template <class P, class X>
void validatePoints(const std::vector<P>& pts, const std::string& where, X getX) {
  if (pts.empty()) {
    throw InputError(where, "needs at least one point");
  }
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (!std::isfinite(getX(pts[i]))) {
      throw InputError(where + "[" + std::to_string(i) + "]", "x must be finite");
    }
    if (i > 0 && !(getX(pts[i]) > getX(pts[i - 1]))) {
      throw InputError(where + "[" + std::to_string(i) + "]",
                       "x must be strictly increasing, got " + std::to_string(getX(pts[i])) +
                           " after " + std::to_string(getX(pts[i - 1])));
    }
  }
}

double evalScalar(const std::vector<ScalarPoint>& pts, double x) {
  return evalPiecewiseLinear(
      pts, x, [](const ScalarPoint& p) { return p.x; }, [](const ScalarPoint& p) { return p.y; },
      0.0);
}

// CT colours shared by the presets: dark red muscle, pale soft tissue, ivory bone.
std::vector<ColorPoint> ctColors() {
  return {{-1000.0, {0.0F, 0.0F, 0.0F}}, {-400.0, {0.75F, 0.45F, 0.35F}},
          {0.0, {0.85F, 0.55F, 0.45F}},  {80.0, {0.8F, 0.3F, 0.25F}},
          {250.0, {0.95F, 0.85F, 0.7F}}, {1200.0, {1.0F, 1.0F, 0.95F}}};
}
std::vector<ScalarPoint> ctBaseline() {
  return {{-500.0, 0.0}, {-300.0, 1.0}};
}

}  // namespace

double TransferFunction::baseline(double hu) const {
  return std::clamp(evalScalar(baselineOverHu, hu), 0.0, 1.0);
}
double TransferFunction::opacity(double density) const {
  return std::clamp(evalScalar(opacityOverDensity, density), 0.0, 1.0);
}
glm::vec3 TransferFunction::color(double hu) const {
  return evalPiecewiseLinear(
      colorOverHu, hu, [](const ColorPoint& p) { return p.hu; },
      [](const ColorPoint& p) { return p.color; }, glm::vec3(1.0F));
}

void TransferFunction::validate(const std::string& where) const {
  validatePoints(baselineOverHu, where + ".baselineOverHu",
                 [](const ScalarPoint& p) { return p.x; });
  validatePoints(colorOverHu, where + ".colorOverHu", [](const ColorPoint& p) { return p.hu; });
  validatePoints(opacityOverDensity, where + ".opacityOverDensity",
                 [](const ScalarPoint& p) { return p.x; });
  for (std::size_t i = 0; i < opacityOverDensity.size(); ++i) {
    const double y = opacityOverDensity[i].y;
    if (!(y >= 0.0 && y <= 1.0)) {
      throw InputError(where + ".opacityOverDensity[" + std::to_string(i) + "]",
                       "opacity must lie in [0, 1], got " + std::to_string(y));
    }
  }
  for (std::size_t i = 0; i < baselineOverHu.size(); ++i) {
    const double y = baselineOverHu[i].y;
    if (!(y >= 0.0 && y <= 1.0)) {
      throw InputError(where + ".baselineOverHu[" + std::to_string(i) + "]",
                       "baseline density must lie in [0, 1], got " + std::to_string(y));
    }
  }
  for (std::size_t i = 0; i < colorOverHu.size(); ++i) {
    const glm::vec3 c = colorOverHu[i].color;
    if (!(c.r >= 0.0F && c.g >= 0.0F && c.b >= 0.0F && std::isfinite(c.r + c.g + c.b))) {
      throw InputError(where + ".colorOverHu[" + std::to_string(i) + "]",
                       "colour must be finite and >= 0");
    }
  }
}

TransferFunction TransferFunction::opaqueSurface() {
  return {ctBaseline(), ctColors(), {{0.3, 0.0}, {0.5, 1.0}}};
}
TransferFunction TransferFunction::semiTransparent() {
  return {ctBaseline(), ctColors(), {{0.3, 0.0}, {0.5, 0.1}}};
}
TransferFunction TransferFunction::noEarlyTermination() {
  // 1 − (1 − 0.008)^443 ≈ 0.97 < 0.99 even along the 256³ diagonal at one sample per voxel.
  return {ctBaseline(), ctColors(), {{0.3, 0.0}, {0.5, 0.008}}};
}

Camera Camera::lookAt(const glm::dvec3& eyeMm, const glm::dvec3& targetMm, const glm::dvec3& up,
                      double fovDeg) {
  const Camera c{.projection = Projection::Perspective,
                 .eyeMm = eyeMm,
                 .targetMm = targetMm,
                 .up = up,
                 .fovDeg = fovDeg};
  c.validate();
  return c;
}

Camera Camera::orthographic(const glm::dvec3& eyeMm, const glm::dvec3& targetMm,
                            const glm::dvec3& up, double heightMm) {
  const Camera c{.projection = Projection::Orthographic,
                 .eyeMm = eyeMm,
                 .targetMm = targetMm,
                 .up = up,
                 .heightMm = heightMm};
  c.validate();
  return c;
}

Camera Camera::framing(const Grid& grid, const glm::dvec3& viewDir, const glm::dvec3& up,
                       double fovDeg) {
  const auto b = grid.worldBounds();
  const double radius = 0.5 * glm::length(b[1] - b[0]);
  const double dist = radius / std::sin(0.5 * fovDeg * 3.14159265358979323846 / 180.0);
  const glm::dvec3 c = grid.centerMm();
  const double len = glm::length(viewDir);
  if (!(len > 0.0)) {
    throw InputError("camera.viewDir", "must be non-zero");
  }
  return lookAt(c - viewDir / len * dist, c, up, fovDeg);
}

void Camera::validate(const std::string& where) const {
  const glm::dvec3 f = targetMm - eyeMm;
  if (!(glm::length(f) > 0.0) || !std::isfinite(glm::length(f))) {
    throw InputError(where, "eye and target must be distinct finite points");
  }
  if (!(glm::length(glm::cross(f, up)) > 1e-9 * glm::length(f) * glm::length(up))) {
    throw InputError(where + ".up", "must be non-zero and not parallel to the view direction");
  }
  if (projection == Projection::Perspective && !(fovDeg > 0.0 && fovDeg < 179.0)) {
    throw InputError(where + ".fovDeg",
                     "must lie in (0, 179) degrees, got " + std::to_string(fovDeg));
  }
  if (projection == Projection::Orthographic && !(heightMm > 0.0 && std::isfinite(heightMm))) {
    throw InputError(where + ".heightMm",
                     "must be finite and > 0 mm, got " + std::to_string(heightMm));
  }
}

void RenderSettings::validate(const std::string& where) const {
  if (widthPx < 1 || heightPx < 1 || widthPx > 16384 || heightPx > 16384) {
    throw InputError(where + ".size", "image size must lie in [1, 16384] px, got " +
                                          std::to_string(widthPx) + "x" + std::to_string(heightPx));
  }
  if (!(stepVoxels >= 0.05 && stepVoxels <= 8.0)) {
    throw InputError(where + ".stepVoxels",
                     "must lie in [0.05, 8] voxels, got " + std::to_string(stepVoxels));
  }
  if (threads < 1) {
    throw InputError(where + ".threads", "must be >= 1, got " + std::to_string(threads));
  }
  if (tilePx < 4 || tilePx > 256) {
    throw InputError(where + ".tilePx", "must lie in [4, 256] px, got " + std::to_string(tilePx));
  }
  if (!(earlyTerminationAlpha > 0.0F && earlyTerminationAlpha <= 1.0F)) {
    throw InputError(where + ".earlyTerminationAlpha", "must lie in (0, 1]");
  }
  if (!(gradientMixLengthMm >= 0.0) || !std::isfinite(gradientMixLengthMm)) {
    throw InputError(where + ".gradientMixLengthMm", "must be finite and >= 0 mm");
  }
  if (!(charStartFill >= 0.0F && charStartFill < 1.0F)) {
    throw InputError(where + ".charStartFill", "must lie in [0, 1)");
  }
  if (!(charDarkness >= 0.0F && charDarkness <= 1.0F)) {
    throw InputError(where + ".charDarkness", "must lie in [0, 1]");
  }
  if (!(phong.shininess >= 1.0F && phong.shininess <= 256.0F)) {
    throw InputError(where + ".phong.shininess", "must lie in [1, 256]");
  }
}

}  // namespace ablate::render

namespace ablate::render {

void Cutaway::validate(const std::string& where) const {
  const auto unit = [](float a) { return a >= 0.0F && a <= 1.0F; };
  if (!unit(tumourAlpha) || !unit(zoneAlpha) || !unit(zoneShellAlpha)) {
    throw InputError(where, "the focus opacities must lie in [0, 1]");
  }
  if (kind == CutawayKind::Box &&
      !(boxLo.x < boxHi.x && boxLo.y < boxHi.y && boxLo.z < boxHi.z)) {
    throw InputError(where + ".box", "needs lo < hi on every axis");
  }
  if (kind == CutawayKind::Plane &&
      (!(std::abs(glm::length(normal) - 1.0) < 1e-6) || !std::isfinite(glm::length(pointMm)))) {
    throw InputError(where + ".plane", "needs a finite point and a unit normal");
  }
}

}  // namespace ablate::render
