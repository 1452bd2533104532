// The RF electrode's voxels: the point-source approximation along the active tip, or the
// electrode's voxels for the potential solve (bioheat_potential.cpp).
#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "ablate/error.hpp"
#include "bioheat_detail.hpp"

namespace ablate::detail {

namespace {

// Voxels nearest to points every half voxel from the tip along the active length, with
// repeats (a voxel hit twice takes twice the share).
std::vector<std::size_t> tipHits(const Grid& g, const RfElectrode& e) {
  const glm::dvec3 axis = glm::normalize(e.axis);
  const double stepMm = 0.5 * g.minSpacingMm();
  const int points = e.activeLengthMm > 0.0 ? 1 + int(std::ceil(e.activeLengthMm / stepMm)) : 1;
  std::vector<std::size_t> hits;
  for (int p = 0; p < points; ++p) {
    const double t = points > 1 ? e.activeLengthMm * double(p) / double(points - 1) : 0.0;
    const glm::ivec3 i(glm::round(g.worldToIndex(e.tipMm + axis * t)));
    if (g.contains(i.x, i.y, i.z)) {
      hits.push_back(g.linear(i.x, i.y, i.z));
    }
  }
  if (hits.empty()) {
    throw InputError("rf.tipMm", "the active tip lies outside the grid");
  }
  std::sort(hits.begin(), hits.end());
  return hits;
}

// The tip's voxels and every voxel whose centre lies within radiusMm of the active segment.
std::vector<std::size_t> electrodeBody(const Grid& g, const RfElectrode& e,
                                       std::vector<std::size_t> hits) {
  const glm::dvec3 a = e.tipMm;
  const glm::dvec3 b = e.tipMm + glm::normalize(e.axis) * e.activeLengthMm;
  const glm::dvec3 ia = g.worldToIndex(a);
  const glm::dvec3 ib = g.worldToIndex(b);
  const glm::dvec3 pad(e.radiusMm / g.minSpacingMm() + 1.0);
  const glm::ivec3 lo = glm::max(glm::ivec3(glm::floor(glm::min(ia, ib) - pad)), glm::ivec3(0));
  const glm::ivec3 hi = glm::min(glm::ivec3(glm::ceil(glm::max(ia, ib) + pad)), g.size - 1);
  const glm::dvec3 ab = b - a;
  const double len2 = glm::dot(ab, ab);
  for (int z = lo.z; z <= hi.z; ++z) {
    for (int y = lo.y; y <= hi.y; ++y) {
      for (int x = lo.x; x <= hi.x; ++x) {
        const glm::dvec3 p = g.indexToWorld(glm::dvec3(x, y, z));
        const double t = len2 > 0.0 ? glm::clamp(glm::dot(p - a, ab) / len2, 0.0, 1.0) : 0.0;
        if (glm::length(p - (a + t * ab)) <= e.radiusMm) {
          hits.push_back(g.linear(x, y, z));
        }
      }
    }
  }
  std::sort(hits.begin(), hits.end());
  hits.erase(std::unique(hits.begin(), hits.end()), hits.end());
  return hits;
}

}  // namespace

RfVoxels rfVoxels(const ClassVolume& classes, const std::vector<ThermalTissue>& tissues,
                  const RfElectrode& electrode, const BioheatPolicy& policy) {
  const Grid& g = classes.grid();
  const std::vector<std::size_t> hits = tipHits(g, electrode);
  RfVoxels out;
  if (electrode.source == RfSource::Potential) {
    out.held = electrodeBody(g, electrode, hits);
    potentialJoule(classes, tissues, policy, out);
    if (!electrode.cooled) {
      // Uncooled, the metal follows the tissue's temperature and is sensed with it.
      out.sensed.insert(out.sensed.end(), out.held.begin(), out.held.end());
      std::sort(out.sensed.begin(), out.sensed.end());
      out.held.clear();
    }
    return out;
  }
  if (!electrode.cooled) {
    for (std::size_t k = 0; k < hits.size();) {
      std::size_t e = k;
      while (e < hits.size() && hits[e] == hits[k]) {
        ++e;
      }
      out.heat.emplace_back(hits[k], double(e - k) / double(hits.size()));
      out.sensed.push_back(hits[k]);
      k = e;
    }
    return out;
  }
  // Cooled: the tip's voxels are held; their free face neighbours take the heat evenly.
  out.held = hits;
  out.held.erase(std::unique(out.held.begin(), out.held.end()), out.held.end());
  std::vector<std::size_t> ring;
  for (const std::size_t v : out.held) {
    const glm::ivec3 c = g.indexOf(v);
    for (int f = 0; f < 6; ++f) {
      glm::ivec3 q = c;
      q[f / 2] += f % 2 == 0 ? -1 : 1;
      if (!g.contains(q.x, q.y, q.z)) {
        continue;
      }
      const std::size_t w = g.linear(q.x, q.y, q.z);
      if (std::binary_search(out.held.begin(), out.held.end(), w)) {
        continue;
      }
      if (tissues[classes[w]].role != ThermalRole::Tissue) {
        continue;
      }
      ring.push_back(w);
    }
  }
  std::sort(ring.begin(), ring.end());
  ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
  if (ring.empty()) {
    throw InputError("rf", "no tissue voxel touches the cooled electrode");
  }
  for (const std::size_t w : ring) {
    out.heat.emplace_back(w, 1.0 / double(ring.size()));
  }
  out.sensed = ring;
  return out;
}

}  // namespace ablate::detail
