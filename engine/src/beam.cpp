#include "ablate/beam.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "ablate/error.hpp"
#include "ablate/require.hpp"

namespace ablate {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

struct Frame {
  glm::dvec3 u, v, d;  // aperture axes and beam axis, orthonormal
};
Frame frameOf(const ToolState& pose) {
  const glm::dquat q = glm::normalize(pose.orientation);
  return {q * glm::dvec3(1, 0, 0), q * glm::dvec3(0, 1, 0), q * glm::dvec3(0, 0, 1)};
}

// Aperture points on a centred square grid of pitch `spacing`, clipped to the disk or square.
// Row-major in (v, u); returns local (x, y) in mm.
std::vector<glm::dvec2> aperturePoints(double radiusMm, double spacingMm, ApertureShape shape) {
  std::vector<glm::dvec2> pts;
  // Points at (i − (n−1)/2)·s; n chosen so the outermost points lie within the radius.
  const int n = std::max(1, int(std::floor(2.0 * radiusMm / spacingMm + 1e-9)) + 1);
  const double c = 0.5 * double(n - 1);
  const double r2 = radiusMm * radiusMm * (1.0 + 1e-12);
  pts.reserve(std::size_t(n) * std::size_t(n));
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const glm::dvec2 p((double(i) - c) * spacingMm, (double(j) - c) * spacingMm);
      if (shape == ApertureShape::Disk && glm::dot(p, p) > r2) {
        continue;
      }
      pts.push_back(p);
    }
  }
  return pts;
}

double gaussian(double x2, double sigma) {
  return std::exp(-x2 / (2.0 * sigma * sigma));
}

// Spherical Fibonacci point i of n on the cap cosθ ∈ [cosMax, 1] around +z: uniform in solid
// angle, deterministic and well spread.
glm::dvec3 fibonacciCap(int i, int n, double cosMax) {
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  const double z = 1.0 - (1.0 - cosMax) * (double(i) + 0.5) / double(n);
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  const double phi = golden * double(i);
  return {r * std::cos(phi), r * std::sin(phi), z};
}

void normalizeEnergies(std::vector<Ray>& rays, std::vector<double>& w, double energyJ) {
  double sum = 0.0;
  for (double x : w) {
    sum += x;
  }
  if (!(sum > 0.0)) {
    throw InputError("beam", "profile leaves no ray with energy");
  }
  for (std::size_t i = 0; i < rays.size(); ++i) {
    rays[i].energyJ = energyJ * (w[i] / sum);
  }
}

}  // namespace

const char* beamTypeName(const BeamShape& shape) {
  struct V {
    const char* operator()(const ParallelBeam&) const { return "parallel"; }
    const char* operator()(const ConeBeam&) const { return "cone"; }
    const char* operator()(const FocusedBeam&) const { return "focused"; }
    const char* operator()(const NeedleBeam&) const { return "needle"; }
  };
  return std::visit(V{}, shape);
}

void BeamSpec::validate(const std::string& where) const {
  const bool gaussianProfile = profile == Profile::Gaussian;
  const bool usesRayCount =
      std::holds_alternative<NeedleBeam>(shape) ||
      (std::holds_alternative<ConeBeam>(shape) && std::get<ConeBeam>(shape).radiusMm == 0.0);
  if (usesRayCount) {
    if (rays <= 0) {
      throw InputError(where + ".rays", "must be >= 1, got " + std::to_string(rays));
    }
    if (gaussianProfile) {
      requirePositive(sigmaDeg, where + ".sigmaDeg", "degrees");
    }
  } else {
    requirePositive(raySpacingMm, where + ".raySpacingMm", "mm");
    if (gaussianProfile) {
      requirePositive(sigmaMm, where + ".sigmaMm", "mm");
    }
  }
  if (const auto* p = std::get_if<ParallelBeam>(&shape)) {
    requirePositive(p->radiusMm, where + ".radiusMm", "mm");
  } else if (const auto* c = std::get_if<ConeBeam>(&shape)) {
    requireNonNegative(c->radiusMm, where + ".radiusMm", "mm");
    if (!(c->halfAngleDeg > 0.0 && c->halfAngleDeg < 90.0)) {
      throw InputError(where + ".halfAngleDeg",
                       "must lie in (0, 90) degrees, got " + std::to_string(c->halfAngleDeg));
    }
  } else if (const auto* f = std::get_if<FocusedBeam>(&shape)) {
    requirePositive(f->radiusMm, where + ".radiusMm", "mm");
    requirePositive(f->focusDepthMm, where + ".focusDepthMm", "mm");
  } else if (const auto* n = std::get_if<NeedleBeam>(&shape)) {
    requireNonNegative(n->tipLengthMm, where + ".tipLengthMm", "mm");
  }
}

std::vector<Ray> castRays(const BeamSpec& spec, const ToolState& pose, double energyJ) {
  spec.validate();
  if (!(energyJ >= 0.0) || !std::isfinite(energyJ)) {
    throw InputError("energyJ",
                     "must be finite and >= 0 J (powerW · dtS), got " + std::to_string(energyJ));
  }
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(pose.tipMm[a])) {
      throw InputError("tipMm", "must be finite");
    }
  }
  const Frame f = frameOf(pose);
  const bool gauss = spec.profile == Profile::Gaussian;
  std::vector<Ray> rays;
  std::vector<double> w;

  auto fromAperture = [&](double radiusMm, ApertureShape shape, auto&& directionAt) {
    for (const glm::dvec2& p : aperturePoints(radiusMm, spec.raySpacingMm, shape)) {
      Ray r;
      r.originMm = pose.tipMm + p.x * f.u + p.y * f.v;
      r.direction = directionAt(p, r.originMm);
      rays.push_back(r);
      w.push_back(gauss ? gaussian(glm::dot(p, p), spec.sigmaMm) : 1.0);
    }
  };

  if (const auto* pb = std::get_if<ParallelBeam>(&spec.shape)) {
    fromAperture(pb->radiusMm, pb->aperture,
                 [&](const glm::dvec2&, const glm::dvec3&) { return f.d; });
  } else if (const auto* cb = std::get_if<ConeBeam>(&spec.shape)) {
    const double tanHalf = std::tan(cb->halfAngleDeg * kDegToRad);
    if (cb->radiusMm > 0.0) {
      fromAperture(cb->radiusMm, ApertureShape::Disk, [&](const glm::dvec2& p, const glm::dvec3&) {
        return glm::normalize(f.d + (p.x * f.u + p.y * f.v) * (tanHalf / cb->radiusMm));
      });
    } else {
      const double cosMax = std::cos(cb->halfAngleDeg * kDegToRad);
      for (int i = 0; i < spec.rays; ++i) {
        const glm::dvec3 l = fibonacciCap(i, spec.rays, cosMax);
        Ray r;
        r.originMm = pose.tipMm;
        r.direction = glm::normalize(l.x * f.u + l.y * f.v + l.z * f.d);
        rays.push_back(r);
        const double theta = std::acos(std::clamp(l.z, -1.0, 1.0)) / kDegToRad;
        w.push_back(gauss ? gaussian(theta * theta, spec.sigmaDeg) : 1.0);
      }
    }
  } else if (const auto* fb = std::get_if<FocusedBeam>(&spec.shape)) {
    const glm::dvec3 focus = pose.tipMm + fb->focusDepthMm * f.d;
    fromAperture(fb->radiusMm, ApertureShape::Disk,
                 [&](const glm::dvec2&, const glm::dvec3& o) { return glm::normalize(focus - o); });
  } else if (const auto* nb = std::get_if<NeedleBeam>(&spec.shape)) {
    const double goldenFrac = 0.5 * (std::sqrt(5.0) - 1.0);
    for (int i = 0; i < spec.rays; ++i) {
      const glm::dvec3 l = fibonacciCap(i, spec.rays, -1.0);
      // Origins spread along the active tip by a low-discrepancy (golden ratio) sequence.
      const double s = std::fmod(double(i) * goldenFrac + 0.5, 1.0);
      Ray r;
      r.originMm = pose.tipMm - (s * nb->tipLengthMm) * f.d;
      r.direction = glm::normalize(l.x * f.u + l.y * f.v + l.z * f.d);
      rays.push_back(r);
      const double elevationDeg = std::asin(std::clamp(l.z, -1.0, 1.0)) / kDegToRad;
      w.push_back(gauss ? gaussian(elevationDeg * elevationDeg, spec.sigmaDeg) : 1.0);
    }
  }
  normalizeEnergies(rays, w, energyJ);
  return rays;
}

}  // namespace ablate
