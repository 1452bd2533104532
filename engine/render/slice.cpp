// Slice views with window/level and mask contours.
#include "ablate/slice.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "ablate/error.hpp"

namespace ablate::render {

void SliceSettings::validate(const std::string& where) const {
  if (!(windowHu > 0.0) || !std::isfinite(windowHu)) {
    throw InputError(where + ".windowHu",
                     "must be finite and > 0 HU, got " + std::to_string(windowHu));
  }
  if (!std::isfinite(levelHu)) {
    throw InputError(where + ".levelHu", "must be finite");
  }
  if (!std::isfinite(throughMm.x + throughMm.y + throughMm.z)) {
    throw InputError(where + ".throughMm", "must be a finite point");
  }
}

std::vector<std::uint8_t> marginMask(const ClassVolume& classes, int tumourClass, double marginMm) {
  if (!(marginMm >= 0.0) || !std::isfinite(marginMm)) {
    throw InputError("margin.marginMm", "must be finite and >= 0 mm");
  }
  const Grid& g = classes.grid();
  const glm::ivec3 n = g.size;
  std::vector<std::uint8_t> mask(classes.size(), 0);
  const glm::ivec3 r(int(std::floor(marginMm / g.spacingMm.x)),
                     int(std::floor(marginMm / g.spacingMm.y)),
                     int(std::floor(marginMm / g.spacingMm.z)));
  // The ball of offsets within marginMm, stamped around each tumour voxel on the tumour's
  // surface (interior voxels add nothing their surface neighbours do not).
  std::vector<glm::ivec3> ball;
  for (int dz = -r.z; dz <= r.z; ++dz) {
    for (int dy = -r.y; dy <= r.y; ++dy) {
      for (int dx = -r.x; dx <= r.x; ++dx) {
        const glm::dvec3 d = glm::dvec3(dx, dy, dz) * g.spacingMm;
        if (d.x * d.x + d.y * d.y + d.z * d.z <= marginMm * marginMm + 1e-9) {
          ball.emplace_back(dx, dy, dz);
        }
      }
    }
  }
  const auto isTumour = [&](int i, int j, int k) {
    return g.contains(i, j, k) && int(classes.at(i, j, k)) == tumourClass;
  };
  for (int k = 0; k < n.z; ++k) {
    for (int j = 0; j < n.y; ++j) {
      for (int i = 0; i < n.x; ++i) {
        if (!isTumour(i, j, k)) {
          continue;
        }
        mask[g.linear(i, j, k)] = 1;
        const bool surface = !isTumour(i - 1, j, k) || !isTumour(i + 1, j, k) ||
                             !isTumour(i, j - 1, k) || !isTumour(i, j + 1, k) ||
                             !isTumour(i, j, k - 1) || !isTumour(i, j, k + 1);
        if (!surface) {
          continue;
        }
        for (const glm::ivec3& o : ball) {
          const glm::ivec3 q(i + o.x, j + o.y, k + o.z);
          if (g.contains(q.x, q.y, q.z)) {
            mask[g.linear(q.x, q.y, q.z)] = 1;
          }
        }
      }
    }
  }
  return mask;
}

int sliceIndex(const Grid& grid, const SliceSettings& s) {
  const glm::dvec3 idx = grid.worldToIndex(s.throughMm);
  const int axis = s.axis == SliceAxis::Axial ? 2 : (s.axis == SliceAxis::Coronal ? 1 : 0);
  return std::clamp(int(std::lround(idx[axis])), 0, grid.size[axis] - 1);
}

void checkSliceInputs(const HuVolume& ct, const AblationState& state,
                      const std::vector<std::uint8_t>* margin) {
  if (!(ct.grid() == state.grid())) {
    throw InputError("slice", "the CT volume and the ablation state must share one grid");
  }
  if (margin != nullptr && margin->size() != ct.size()) {
    throw InputError("slice.margin", "mask has " + std::to_string(margin->size()) +
                                         " voxels, the grid " + std::to_string(ct.size()));
  }
}

Image renderSlice(const HuVolume& ct, const AblationState& state, const SliceSettings& s,
                  const std::vector<std::uint8_t>* margin) {
  s.validate("slice");
  checkSliceInputs(ct, state, margin);
  const Grid& g = ct.grid();
  const int sIdx = sliceIndex(g, s);
  const glm::ivec3 n = g.size;
  int w = 0, h = 0;
  switch (s.axis) {
    case SliceAxis::Axial:
      w = n.x;
      h = n.y;
      break;
    case SliceAxis::Coronal:
      w = n.x;
      h = n.z;
      break;
    case SliceAxis::Sagittal:
      w = n.y;
      h = n.z;
      break;
  }
  const auto voxel = [&](int x, int y) -> std::size_t {
    switch (s.axis) {
      case SliceAxis::Axial:
        return g.linear(x, y, sIdx);
      case SliceAxis::Coronal:
        return g.linear(x, sIdx, n.z - 1 - y);
      case SliceAxis::Sagittal:
        return g.linear(sIdx, x, n.z - 1 - y);
    }
    return 0;
  };
  Image img(w, h);
  const double lo = s.levelHu - 0.5 * s.windowHu;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const auto v = float(std::clamp((double(ct[voxel(x, y)]) - lo) / s.windowHu, 0.0, 1.0));
      img.at(x, y) = glm::vec4(v, v, v, 1.0F);
    }
  }
  // Contour: a pixel of the mask with a 4-neighbour outside it (or at the image edge).
  const auto contour = [&](auto&& inMask, const glm::vec3& color) {
    std::vector<std::uint8_t> m(std::size_t(w) * std::size_t(h));
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        m[std::size_t(y) * std::size_t(w) + std::size_t(x)] = inMask(voxel(x, y)) ? 1 : 0;
      }
    }
    const auto at = [&](int x, int y) {
      return x >= 0 && y >= 0 && x < w && y < h &&
             m[std::size_t(y) * std::size_t(w) + std::size_t(x)] != 0;
    };
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        if (at(x, y) && (!at(x - 1, y) || !at(x + 1, y) || !at(x, y - 1) || !at(x, y + 1))) {
          img.at(x, y) = glm::vec4(color, 1.0F);
        }
      }
    }
  };
  if (margin != nullptr) {
    contour([&](std::size_t v) { return (*margin)[v] != 0; }, s.marginColor);
  }
  if (s.ablationContour) {
    contour([&](std::size_t v) { return state.ablated(v); }, s.ablationColor);
  }
  if (s.tumourClass >= 0) {
    contour([&](std::size_t v) { return int(state.tissueClass()[v]) == s.tumourClass; },
            s.tumourColor);
  }
  return img;
}

}  // namespace ablate::render
