// Planted lesions. The surface is r(u) = s·(1 + L·f(u)) in the ellipsoid's normalised frame,
// f a seeded sum of smooth bumps on the sphere of directions and s chosen so the mean of r³
// over the sphere is 1: the volume then stays 4/3·π·a·b·c for any lobulation L.
#include "ablate/lesion.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <glm/geometric.hpp>

#include "ablate/error.hpp"

namespace ablate {
namespace {

constexpr int kBumps = 6;

struct Shape {
  std::array<glm::dvec3, kBumps> dirs{};
  std::array<double, kBumps> amps{};
  double lobulation = 0.0;
  double scale = 1.0;
  [[nodiscard]] double bumps(const glm::dvec3& u) const {
    double f = 0.0;
    for (int m = 0; m < kBumps; ++m) {
      f += amps[std::size_t(m)] * std::exp(4.0 * (glm::dot(u, dirs[std::size_t(m)]) - 1.0));
    }
    return f;
  }
  [[nodiscard]] double radius(const glm::dvec3& u) const {
    return scale * (1.0 + lobulation * (bumps(u) - 0.5));
  }
};

Shape makeShape(const LesionSpec& s) {
  Shape sh;
  sh.lobulation = s.lobulation;
  // std::mt19937_64 output is fixed by the standard; the distributions are not, so map bits by
  // hand.
  std::mt19937_64 rng(s.seed);
  auto uniform = [&] { return double(rng() >> 11) * 0x1.0p-53; };
  for (int m = 0; m < kBumps; ++m) {
    const double z = 2.0 * uniform() - 1.0;
    const double phi = 2.0 * std::numbers::pi * uniform();
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    sh.dirs[std::size_t(m)] = {rho * std::cos(phi), rho * std::sin(phi), z};
    sh.amps[std::size_t(m)] = 0.5 + 0.5 * uniform();
  }
  // Mean of (1 + L(f − ½))³ over a Fibonacci sphere: a deterministic quadrature.
  const int n = 4096;
  double mean = 0.0;
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / n;
    const double phi = double(i) * std::numbers::pi * (3.0 - std::sqrt(5.0));
    const double rho = std::sqrt(1.0 - z * z);
    const double r =
        1.0 + sh.lobulation * (sh.bumps({rho * std::cos(phi), rho * std::sin(phi), z}) - 0.5);
    mean += r * r * r;
  }
  sh.scale = std::cbrt(double(n) / mean);
  return sh;
}

}  // namespace

void LesionSpec::validate(const std::string& where) const {
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(centerMm[a])) {
      throw InputError(where + ".centerMm", "must be finite");
    }
  }
  for (int a = 0; a < 3; ++a) {
    if (!(radiiMm[a] > 0.0) || !std::isfinite(radiiMm[a])) {
      throw InputError(where + ".radiiMm",
                       "each radius must be > 0 mm, got " + std::to_string(radiiMm[a]));
    }
  }
  if (!(lobulation >= 0.0 && lobulation <= 0.5)) {
    throw InputError(where + ".lobulation", "must be in 0..0.5, got " + std::to_string(lobulation));
  }
  if (!(edgeMm >= 0.0) || !std::isfinite(edgeMm)) {
    throw InputError(where + ".edgeMm", "must be >= 0 mm, got " + std::to_string(edgeMm));
  }
  if (!std::isfinite(contrastHu) || std::abs(contrastHu) > 3000.0) {
    throw InputError(where + ".contrastHu",
                     "must be within ±3000 HU, got " + std::to_string(contrastHu));
  }
  if (label < 1 || label > 255) {
    throw InputError(where + ".label", "must be in 1..255, got " + std::to_string(label));
  }
  if (name.empty()) {
    throw InputError(where + ".name", "must not be empty");
  }
}

std::size_t plantLesion(HuVolume& hu, LabelVolume& labels, const LesionSpec& spec) {
  spec.validate("lesion");
  const Grid& g = hu.grid();
  if (!(labels.grid() == g)) {
    throw InputError("lesion", "label map must share the CT grid");
  }
  const Shape shape = makeShape(spec);

  const double shellMm =
      std::max(3.0, 2.0 * glm::length(g.spacingMm));  // surroundings sampled here
  const double halfEdge = 0.5 * spec.edgeMm;
  const double maxR = std::max(spec.radiiMm.x, std::max(spec.radiiMm.y, spec.radiiMm.z)) *
                      shape.scale * (1.0 + spec.lobulation * kBumps);
  const double reach = maxR + halfEdge + shellMm;
  // Index-space bounding box of the world-space box around the lesion.
  glm::dvec3 lo(1e300), hi(-1e300);
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 corner =
        spec.centerMm + reach * glm::dvec3((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1);
    const glm::dvec3 idx = g.worldToIndex(corner);
    lo = glm::min(lo, idx);
    hi = glm::max(hi, idx);
  }
  glm::ivec3 i0, i1;
  for (int a = 0; a < 3; ++a) {
    i0[a] = std::max(0, int(std::floor(lo[a])));
    i1[a] = std::min(g.size[a] - 1, int(std::ceil(hi[a])));
    if (i0[a] > i1[a]) {
      throw InputError("lesion.centerMm", "the lesion lies outside the CT grid");
    }
  }

  // Signed radial distance (mm) from the lesion surface: negative inside.
  auto signedDistance = [&](const glm::dvec3& p) {
    const glm::dvec3 d = p - spec.centerMm;
    const glm::dvec3 q = d / spec.radiiMm;
    const double rho = glm::length(q);
    if (rho < 1e-12) {
      return -shape.radius({0.0, 0.0, 1.0}) *
             std::min(spec.radiiMm.x, std::min(spec.radiiMm.y, spec.radiiMm.z));
    }
    const glm::dvec3 u = q / rho;
    const double mmPerUnit =
        glm::length(spec.radiiMm * u);  // mm along this direction per normalised unit
    return (rho - shape.radius(u)) * mmPerUnit;
  };

  struct Voxel {
    std::size_t index;
    double dist;
  };
  std::vector<Voxel> region;
  std::vector<std::int16_t> shell;
  for (int k = i0.z; k <= i1.z; ++k) {
    for (int j = i0.y; j <= i1.y; ++j) {
      for (int i = i0.x; i <= i1.x; ++i) {
        const double dist = signedDistance(g.indexToWorld(glm::dvec3(i, j, k)));
        const std::size_t v = g.linear(i, j, k);
        if (dist <= halfEdge) {
          region.push_back({v, dist});
        } else if (dist <= halfEdge + shellMm) {
          shell.push_back(hu[v]);
        }
      }
    }
  }
  if (shell.empty()) {
    throw InputError("lesion", "no CT voxels around the lesion to take its contrast from");
  }
  std::nth_element(shell.begin(), shell.begin() + std::ptrdiff_t(shell.size() / 2), shell.end());
  const double surroundHu = double(shell[shell.size() / 2]);
  const double targetHu = surroundHu + spec.contrastHu;

  std::size_t labelled = 0;
  for (const Voxel& vx : region) {
    // Smoothstep from 1 (at -edge/2) to 0 (at +edge/2); a hard step when edgeMm is 0.
    double w = 0.0;
    if (spec.edgeMm <= 0.0) {
      w = vx.dist <= 0.0 ? 1.0 : 0.0;
    } else {
      const double t = std::clamp(0.5 - vx.dist / spec.edgeMm, 0.0, 1.0);
      w = t * t * (3.0 - 2.0 * t);
    }
    if (w > 0.0) {
      const double old = double(hu[vx.index]);
      const double lesionHu = targetHu + 0.5 * (old - surroundHu);
      hu[vx.index] =
          std::int16_t(std::clamp(std::nearbyint(old + w * (lesionHu - old)), -32768.0, 32767.0));
    }
    if (vx.dist <= 0.0) {
      labels[vx.index] = std::uint8_t(spec.label);
      ++labelled;
    }
  }
  return labelled;
}

}  // namespace ablate
