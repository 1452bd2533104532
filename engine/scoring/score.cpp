// Scoring without ITK types: counts, surfaces, bounding boxes and the use of distance maps.
//
// Why the bounding boxes change no value: a distance map's sites (the voxels of the mask, its
// surface voxels for inside points) all lie in its box, and an exact Euclidean transform
// gives every box voxel its distance to the nearest site in the box, hence to the nearest
// site anywhere. Voxels we read outside such a box only occur for critical structures; see
// structureMinDistanceMm.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <glm/glm.hpp>

#include "ablate/deposition.hpp"
#include "ablate/error.hpp"
#include "ablate/scoring.hpp"
#include "distance_map.hpp"

namespace ablate {
namespace {

using scoring_detail::DistanceMap;
using scoring_detail::IndexBox;
using scoring_detail::signedDistanceMm;

constexpr double kEdgeTolMm = 1e-4;  // float rounding of the distance map at bin edges

void checkGrid(const Grid& grid, const std::string& where) {
  grid.validate(where.c_str());
  // Distances are computed from the spacing alone, which needs an orthonormal direction.
  const glm::dmat3 dtd = glm::transpose(grid.direction) * grid.direction;
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      if (std::abs(dtd[a][b] - (a == b ? 1.0 : 0.0)) > 1e-4) {
        throw InputError(where + ".direction",
                         "must be orthonormal (a rotation or reflection) to measure distances");
      }
    }
  }
}

void checkSameGrid(const Mask& mask, const Grid& reference, const std::string& where) {
  if (!(mask.grid() == reference)) {
    throw InputError(where,
                     "mask grid (size, spacing, origin, direction) differs from the "
                     "tumour mask's grid");
  }
}

struct MaskStats {
  std::size_t count = 0;
  IndexBox bbox;  // empty when count == 0
};

void include(IndexBox& box, const glm::ivec3& p) {
  if (box.empty()) {
    box.lo = p;
    box.hi = p;
  } else {
    box.lo = glm::min(box.lo, p);
    box.hi = glm::max(box.hi, p);
  }
}

IndexBox unite(const IndexBox& a, const IndexBox& b) {
  if (a.empty()) {
    return b;
  }
  if (b.empty()) {
    return a;
  }
  return {glm::min(a.lo, b.lo), glm::max(a.hi, b.hi)};
}

// Grows a box by `by` voxels per axis, staying within one voxel beyond the grid.
IndexBox expand(const IndexBox& box, const glm::ivec3& by, const Grid& grid) {
  return {glm::max(box.lo - by, glm::ivec3(-1)), glm::min(box.hi + by, grid.size)};
}

MaskStats stats(const Mask& mask) {
  MaskStats s;
  const Grid& g = mask.grid();
  std::size_t v = 0;
  for (int k = 0; k < g.size.z; ++k) {
    for (int j = 0; j < g.size.y; ++j) {
      for (int i = 0; i < g.size.x; ++i, ++v) {
        if (mask[v] != 0) {
          ++s.count;
          include(s.bbox, {i, j, k});
        }
      }
    }
  }
  return s;
}

std::size_t countBoth(const Mask& a, const Mask& b) {
  std::size_t n = 0;
  for (std::size_t v = 0; v < a.size(); ++v) {
    n += (a[v] != 0 && b[v] != 0) ? 1 : 0;
  }
  return n;
}

bool inside(const Mask& m, int i, int j, int k) {
  return m.grid().contains(i, j, k) && m.at(i, j, k) != 0;
}

// A mask voxel with a face neighbour outside the mask: the same one-voxel layer the distance
// map uses as the zone's surface.
bool onSurface(const Mask& m, int i, int j, int k) {
  return !inside(m, i - 1, j, k) || !inside(m, i + 1, j, k) || !inside(m, i, j - 1, k) ||
         !inside(m, i, j + 1, k) || !inside(m, i, j, k - 1) || !inside(m, i, j, k + 1);
}

// The minimum of φ_A over a structure S. A's map covers a box holding all of A with one voxel
// of padding. A structure voxel outside that box lies outside A, at least L away from A's
// bounding box (L: the smallest gap, in mm, from A's bounding box across the box's faces);
// so when some voxel inside the box already reaches a value <= L, it is the minimum.
// Otherwise the map is recomputed on a box holding A and S, which is exact by construction.
// The outward normal of a surface voxel: the face directions towards neighbours outside.
glm::dvec3 outwardNormal(const Mask& m, int i, int j, int k) {
  glm::dvec3 n(0.0);
  n.x = double(!inside(m, i + 1, j, k)) - double(!inside(m, i - 1, j, k));
  n.y = double(!inside(m, i, j + 1, k)) - double(!inside(m, i, j - 1, k));
  n.z = double(!inside(m, i, j, k + 1)) - double(!inside(m, i, j, k - 1));
  const double len = glm::length(n);
  return len > 0.0 ? n / len : n;
}

double structureMinDistanceMm(const Mask& s, const MaskStats& sStats, const Mask& ablated,
                              const MaskStats& aStats, const DistanceMap& phiA, int threads) {
  const Grid& g = s.grid();
  auto minOver = [&s](const DistanceMap& phi, const IndexBox& region) {
    double best = std::numeric_limits<double>::infinity();
    for (int k = region.lo.z; k <= region.hi.z; ++k) {
      for (int j = region.lo.y; j <= region.hi.y; ++j) {
        for (int i = region.lo.x; i <= region.hi.x; ++i) {
          if (s.at(i, j, k) != 0) {
            best = std::min(best, double(phi.at({i, j, k})));
          }
        }
      }
    }
    return best;
  };
  const IndexBox& box = phiA.box;
  const IndexBox inBox{glm::max(sStats.bbox.lo, box.lo), glm::min(sStats.bbox.hi, box.hi)};
  const double best =
      inBox.empty() ? std::numeric_limits<double>::infinity() : minOver(phiA, inBox);
  const bool allInside = box.contains(sStats.bbox.lo) && box.contains(sStats.bbox.hi);
  if (allInside) {
    return best;
  }

  double lowerBoundMm = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (box.hi[a] < g.size[a] - 1) {
      lowerBoundMm = std::min(lowerBoundMm, g.spacingMm[a] * (box.hi[a] + 1 - aStats.bbox.hi[a]));
    }
    if (box.lo[a] > 0) {
      lowerBoundMm = std::min(lowerBoundMm, g.spacingMm[a] * (aStats.bbox.lo[a] - (box.lo[a] - 1)));
    }
  }
  if (best <= lowerBoundMm) {
    return best;
  }

  const DistanceMap wide =
      signedDistanceMm(ablated, expand(unite(aStats.bbox, sStats.bbox), glm::ivec3(1), g), threads);
  return minOver(wide, sStats.bbox);
}

}  // namespace

MarginClass marginClass(double marginMm, double targetMarginMm) {
  if (marginMm < 0.0) {
    return MarginClass::BelowZero;
  }
  return marginMm >= targetMarginMm - kEdgeTolMm ? MarginClass::AtLeastMargin
                                                 : MarginClass::BelowMargin;
}

Score scoreAblation(const Mask& tumour, const Mask& ablated,
                    const std::map<std::string, Mask>& critical, const ScoreOptions& options) {
  const Grid& g = tumour.grid();
  checkGrid(g, "score.tumour");
  checkSameGrid(ablated, g, "score.ablated");
  for (const auto& [name, mask] : critical) {
    checkSameGrid(mask, g, "score.critical." + name);
  }
  if (options.planned != nullptr) {
    checkSameGrid(*options.planned, g, "score.planned");
  }
  if (!std::isfinite(options.marginMm) || !(options.marginMm > 0.0)) {
    throw InputError("score.marginMm",
                     "must be a finite distance > 0 mm, got " + std::to_string(options.marginMm));
  }
  if (options.threads < 0) {
    throw InputError("score.threads", "must be >= 0, got " + std::to_string(options.threads));
  }

  const double voxelMl = g.voxelVolumeMl();
  const MaskStats t = stats(tumour);
  const MaskStats a = stats(ablated);
  const std::size_t tumourAblated = countBoth(tumour, ablated);

  Score score;
  score.ablatedMl = double(a.count) * voxelMl;
  score.tumourMl = double(t.count) * voxelMl;
  score.tumourAblatedMl = double(tumourAblated) * voxelMl;
  score.residualTumourMl = double(t.count - tumourAblated) * voxelMl;
  score.healthyAblatedMl = double(a.count - tumourAblated) * voxelMl;
  score.coverage = t.count > 0 ? double(tumourAblated) / double(t.count) : 0.0;
  score.marginHistogram.upperEdgeMm = options.marginMm;

  std::optional<DistanceMap> phiA;
  if (a.count > 0) {
    phiA =
        signedDistanceMm(ablated, expand(unite(a.bbox, t.bbox), glm::ivec3(1), g), options.threads);
  }

  std::size_t surface = 0;
  std::size_t below = 0;
  std::size_t insufficient = 0;
  std::size_t complete = 0;
  double minMarginMm = std::numeric_limits<double>::infinity();
  for (int k = t.bbox.lo.z; k <= t.bbox.hi.z; ++k) {
    for (int j = t.bbox.lo.y; j <= t.bbox.hi.y; ++j) {
      for (int i = t.bbox.lo.x; i <= t.bbox.hi.x; ++i) {
        if (tumour.at(i, j, k) == 0 || !onSurface(tumour, i, j, k)) {
          continue;
        }
        ++surface;
        SurfaceMargin sm{{i, j, k},
                         -std::numeric_limits<double>::infinity(),
                         outwardNormal(tumour, i, j, k)};
        if (!phiA) {
          score.surfaceMargins.push_back(sm);
          ++below;
          continue;
        }
        const double m = -double(phiA->at({i, j, k}));
        sm.marginMm = m;
        score.surfaceMargins.push_back(sm);
        minMarginMm = std::min(minMarginMm, m);
        switch (marginClass(m, options.marginMm)) {
          case MarginClass::BelowZero:
            ++below;
            break;
          case MarginClass::BelowMargin:
            ++insufficient;
            break;
          case MarginClass::AtLeastMargin:
            ++complete;
            break;
        }
      }
    }
  }
  if (surface > 0) {
    score.marginHistogram.belowZero = double(below) / double(surface);
    score.marginHistogram.belowMargin = double(insufficient) / double(surface);
    score.marginHistogram.atLeastMargin = double(complete) / double(surface);
    if (phiA) {
      score.minMarginMm = minMarginMm;
    }
  }

  for (const auto& [name, mask] : critical) {
    StructureScore& s = score.structures[name];
    const MaskStats st = stats(mask);
    s.ablatedMl = double(countBoth(mask, ablated)) * voxelMl;
    if (st.count > 0 && phiA) {
      s.minDistanceMm = structureMinDistanceMm(mask, st, ablated, a, *phiA, options.threads);
    }
  }

  if (options.planned != nullptr) {
    const std::size_t planned = stats(*options.planned).count;
    const std::size_t both = countBoth(*options.planned, ablated);
    score.dice = planned + a.count == 0 ? 1.0 : 2.0 * double(both) / double(planned + a.count);
  }
  return score;
}

Mask marginShell(const Mask& tumour, double marginMm, int threads) {
  const Grid& g = tumour.grid();
  checkGrid(g, "marginShell.tumour");
  if (!std::isfinite(marginMm) || !(marginMm > 0.0)) {
    throw InputError("marginShell.marginMm",
                     "must be a finite distance > 0 mm, got " + std::to_string(marginMm));
  }
  if (threads < 0) {
    throw InputError("marginShell.threads", "must be >= 0, got " + std::to_string(threads));
  }
  Mask shell(g, 0);
  const MaskStats t = stats(tumour);
  if (t.count == 0) {
    return shell;
  }
  // Every voxel within marginMm of a tumour voxel is at most floor(marginMm / h) steps from
  // it along each axis; one more voxel pads the tumour's surface.
  glm::ivec3 reach;
  for (int a = 0; a < 3; ++a) {
    reach[a] = int(std::floor(marginMm / g.spacingMm[a])) + 1;
  }
  const IndexBox box = expand(t.bbox, reach, g);
  const DistanceMap phi = signedDistanceMm(tumour, box, threads);
  const glm::ivec3 lo = glm::max(box.lo, glm::ivec3(0));
  const glm::ivec3 hi = glm::min(box.hi, g.size - 1);
  for (int k = lo.z; k <= hi.z; ++k) {
    for (int j = lo.y; j <= hi.y; ++j) {
      for (int i = lo.x; i <= hi.x; ++i) {
        if (tumour.at(i, j, k) == 0 && double(phi.at({i, j, k})) <= marginMm + kEdgeTolMm) {
          shell.at(i, j, k) = 1;
        }
      }
    }
  }
  return shell;
}

Mask ablatedMask(const AblationState& state) {
  Mask m(state.grid(), 0);
  for (std::size_t v = 0; v < m.size(); ++v) {
    m[v] = state.ablated(v) ? 1 : 0;
  }
  return m;
}

Mask labelMask(const Volume<std::uint8_t>& labels, std::uint8_t value) {
  Mask m(labels.grid(), 0);
  for (std::size_t v = 0; v < m.size(); ++v) {
    m[v] = labels[v] == value ? 1 : 0;
  }
  return m;
}

}  // namespace ablate
