// The margin map: the tumour's surface coloured by its local margin (see margin_map.hpp).
#include "ablate/margin_map.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <utility>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vector_relational.hpp>

#include "ablate/error.hpp"
#include "ablate/ray_box.hpp"

namespace ablate::render {
namespace {

// Layout of the map, in pixels.
struct MapLayout {
  int barPx = 60;         // height of the colour bar strip under the views
  int marginPx = 8;       // space around every element
  int swatchPx = 14;      // colour swatch in the bar
  int textPx = 14;        // label height the image layer draws at
  double fill = 0.85;     // the surface's projected extent fills this much of a view
};

// How the tumour's surface is made smooth and found along a ray.
struct SurfacePolicy {
  double sigmaVoxels = 0.8;    // Gaussian σ of the blur along each axis, in that axis's voxels
  int padVoxels = 5;           // the field's box beyond the surface voxels' box (> 3σ)
  double stepPerVoxel = 0.5;   // march step, per smallest voxel side
  int bisections = 6;          // refinement of a crossing between two steps
  int ownerRadiusVoxels = 3;   // a field voxel takes the nearest surface voxel this near
  double level = 0.5;          // the surface: half-way between outside (0) and inside (1)
  double coverVoxels = 1.5;    // a surface voxel's disc in the depth pass, in voxel sides
  double windowVoxels = 3.0;   // the march starts this far in front of that depth
};

MarginMap::View makeView(const glm::dvec3& forward, const glm::dvec3& up, glm::dvec2 centrePx) {
  MarginMap::View v;
  v.forward = glm::normalize(forward);
  v.right = glm::normalize(glm::cross(v.forward, up));
  v.up = glm::cross(v.right, v.forward);
  v.centrePx = centrePx;
  return v;
}

// The tumour as a smooth field over a box around its surface voxels: the solid tumour (the
// surface voxels and what they enclose) blurred by a Gaussian of under a voxel on each axis,
// so its 0.5 level is a smooth surface through the tumour's boundary instead of voxel steps.
// Each field voxel near the surface also names its nearest surface voxel, whose margin
// colours a hit there.
class TumourField {
 public:
  TumourField(const Grid& grid, const std::vector<SurfaceMargin>& surface) : grid_(grid) {
    const SurfacePolicy pol;
    glm::ivec3 lo(std::numeric_limits<int>::max()), hi(std::numeric_limits<int>::min());
    for (const SurfaceMargin& sm : surface) {
      lo = glm::min(lo, sm.voxel);
      hi = glm::max(hi, sm.voxel);
    }
    lo_ = lo - pol.padVoxels;
    n_ = hi - lo + 1 + 2 * pol.padVoxels;
    const std::size_t count = std::size_t(n_.x) * std::size_t(n_.y) * std::size_t(n_.z);
    // Solid: every box voxel that a 6-connected walk from the box's border cannot reach
    // without stepping on a surface voxel. An inside voxel's six neighbours are all tumour,
    // and a tumour voxel beside an outside one is a surface voxel, so the walk never leaks.
    std::vector<std::uint8_t> wall(count, 0), outside(count, 0);
    for (const SurfaceMargin& sm : surface) {
      wall[index(sm.voxel - lo_)] = 1;
    }
    std::vector<std::size_t> todo;
    for (int k = 0; k < n_.z; ++k) {
      for (int j = 0; j < n_.y; ++j) {
        for (int i = 0; i < n_.x; ++i) {
          const bool border = i == 0 || j == 0 || k == 0 || i == n_.x - 1 || j == n_.y - 1 ||
                              k == n_.z - 1;
          if (border) {
            outside[index({i, j, k})] = 1;
            todo.push_back(index({i, j, k}));
          }
        }
      }
    }
    const std::ptrdiff_t sx = 1, sy = n_.x, sz = std::ptrdiff_t(n_.x) * n_.y;
    while (!todo.empty()) {
      const std::size_t q = todo.back();
      todo.pop_back();
      const int i = int(q % std::size_t(n_.x));
      const int j = int(q / std::size_t(n_.x) % std::size_t(n_.y));
      const int k = int(q / std::size_t(sz));
      const std::array<std::pair<bool, std::ptrdiff_t>, 6> nb = {
          std::pair{i > 0, -sx},        std::pair{i + 1 < n_.x, sx}, std::pair{j > 0, -sy},
          std::pair{j + 1 < n_.y, sy},  std::pair{k > 0, -sz},       std::pair{k + 1 < n_.z, sz}};
      for (const auto& [ok, d] : nb) {
        const auto r = std::size_t(std::ptrdiff_t(q) + d);
        if (ok && outside[r] == 0 && wall[r] == 0) {
          outside[r] = 1;
          todo.push_back(r);
        }
      }
    }
    f_.assign(count, 0.0F);
    for (std::size_t q = 0; q < count; ++q) {
      f_[q] = outside[q] != 0 ? 0.0F : 1.0F;
    }
    // In each axis's own voxels: the steps are a voxel high along every axis, and a blur in
    // mm wide enough for the thick slices would round off what the fine axes resolve.
    for (int a = 0; a < 3; ++a) {
      blurAxis(a, pol.sigmaVoxels);
    }
    // Owners: the nearest surface voxel in mm (the first in the list on a tie).
    owner_.assign(count, -1);
    std::vector<double> best(count, std::numeric_limits<double>::infinity());
    const int r = pol.ownerRadiusVoxels;
    for (std::size_t s = 0; s < surface.size(); ++s) {
      const glm::ivec3 v = surface[s].voxel - lo_;
      for (int dk = -r; dk <= r; ++dk) {
        for (int dj = -r; dj <= r; ++dj) {
          for (int di = -r; di <= r; ++di) {
            const glm::ivec3 w = v + glm::ivec3(di, dj, dk);
            if (!inBox(w)) {
              continue;
            }
            const glm::dvec3 dm = glm::dvec3(di, dj, dk) * grid.spacingMm;
            const double d2 = glm::dot(dm, dm);
            const std::size_t q = index(w);
            if (d2 < best[q]) {
              best[q] = d2;
              owner_[q] = std::int32_t(s);
            }
          }
        }
      }
    }
  }

  // Trilinear value at index position p (grid index space), held to the box: its outer layer
  // lies padVoxels beyond the tumour, where the blurred value is ≈ 0 as beyond the box.
  [[nodiscard]] double sample(const glm::dvec3& p) const {
    const glm::dvec3 q = glm::clamp(p - glm::dvec3(lo_), glm::dvec3(0.0), glm::dvec3(n_ - 1));
    const glm::ivec3 b = glm::min(glm::ivec3(q), n_ - 2);
    const glm::dvec3 t = q - glm::dvec3(b);
    const float* f = f_.data() + index(b);
    const std::ptrdiff_t sy = n_.x, sz = std::ptrdiff_t(n_.x) * n_.y;
    const auto line = [&](std::ptrdiff_t o) {  // along x, at row offset o
      return double(f[o]) + t.x * (double(f[o + 1]) - double(f[o]));
    };
    const double x00 = line(0), x10 = line(sy), x01 = line(sz), x11 = line(sy + sz);
    const double y0 = x00 + t.y * (x10 - x00);
    const double y1 = x01 + t.y * (x11 - x01);
    return y0 + t.z * (y1 - y0);
  }
  // The outward unit normal in world space at index position p (the field falls outwards).
  [[nodiscard]] glm::dvec3 normal(const glm::dvec3& p) const {
    constexpr double h = 0.5;
    const glm::dvec3 gIndex(sample(p + glm::dvec3(h, 0, 0)) - sample(p - glm::dvec3(h, 0, 0)),
                            sample(p + glm::dvec3(0, h, 0)) - sample(p - glm::dvec3(0, h, 0)),
                            sample(p + glm::dvec3(0, 0, h)) - sample(p - glm::dvec3(0, 0, h)));
    // d/dworld = direction · diag(1/spacing) · d/dindex (direction is orthonormal).
    const glm::dvec3 g = grid_.direction * (gIndex / grid_.spacingMm);
    const double len = glm::length(g);
    return len > 0.0 ? -g / len : glm::dvec3(0.0);
  }
  // The surface voxel (its place in the list) nearest to index position p in mm, among the
  // nearest ones of the eight field voxels around p; −1 if none is near.
  [[nodiscard]] int owner(const glm::dvec3& p, const std::vector<SurfaceMargin>& surface) const {
    const glm::ivec3 b = glm::ivec3(glm::floor(p)) - lo_;
    int best = -1;
    double bestD2 = std::numeric_limits<double>::infinity();
    for (int c = 0; c < 8; ++c) {
      const glm::ivec3 w = b + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
      if (!inBox(w)) {
        continue;
      }
      const int o = owner_[index(w)];
      if (o < 0) {
        continue;
      }
      const glm::dvec3 dm = (glm::dvec3(surface[std::size_t(o)].voxel) - p) * grid_.spacingMm;
      const double d2 = glm::dot(dm, dm);
      if (d2 < bestD2 || (d2 == bestD2 && o < best)) {
        bestD2 = d2;
        best = o;
      }
    }
    return best;
  }
  // The box in grid index space, [lo, hi].
  [[nodiscard]] glm::dvec3 lo() const { return glm::dvec3(lo_); }
  [[nodiscard]] glm::dvec3 hi() const { return glm::dvec3(lo_ + n_ - 1); }

 private:
  [[nodiscard]] bool inBox(const glm::ivec3& v) const {  // v relative to lo_
    return !glm::any(glm::lessThan(v, glm::ivec3(0))) && !glm::any(glm::greaterThanEqual(v, n_));
  }
  [[nodiscard]] std::size_t index(const glm::ivec3& v) const {
    return std::size_t(v.x) +
           std::size_t(n_.x) * (std::size_t(v.y) + std::size_t(n_.y) * std::size_t(v.z));
  }
  // A normalised Gaussian of σ voxels along axis a (zero beyond the box).
  void blurAxis(int a, double sigmaVoxels) {
    const int r = std::max(1, int(std::ceil(3.0 * sigmaVoxels)));
    std::vector<double> w(2 * std::size_t(r) + 1);
    double sum = 0.0;
    for (int d = -r; d <= r; ++d) {
      const int at = d + r;
      w[std::size_t(at)] = std::exp(-0.5 * double(d) * double(d) / (sigmaVoxels * sigmaVoxels));
      sum += w[std::size_t(at)];
    }
    for (double& x : w) {
      x /= sum;
    }
    const std::vector<float> src = f_;
    for (int k = 0; k < n_.z; ++k) {
      for (int j = 0; j < n_.y; ++j) {
        for (int i = 0; i < n_.x; ++i) {
          const glm::ivec3 v(i, j, k);
          double acc = 0.0;
          for (int d = -r; d <= r; ++d) {
            glm::ivec3 u = v;
            u[a] += d;
            if (u[a] >= 0 && u[a] < n_[a]) {
              const int at = d + r;
              acc += w[std::size_t(at)] * double(src[index(u)]);
            }
          }
          f_[index(v)] = float(acc);
        }
      }
    }
  }

  const Grid& grid_;
  glm::ivec3 lo_{0};
  glm::ivec3 n_{0};
  std::vector<float> f_;
  std::vector<std::int32_t> owner_;
};

// One view: an orthographic ray per pixel through the field's box, the first crossing of the
// surface level found by steps and refined by bisection, coloured by its nearest surface
// voxel's margin and shaded by the field's normal against the view (the discs' old shading:
// 0.35 + 0.65·facing).
void castView(MarginMap& map, int view, const Grid& grid, const TumourField& field,
              const std::vector<SurfaceMargin>& surface, const MarginMapSettings& s, int x0,
              int x1, int y1) {
  const SurfacePolicy pol;
  const MarginMap::View& v = map.views[view];
  const glm::dvec3 dirIndex = grid.worldToIndexDirection(v.forward);
  const double stepMm =
      pol.stepPerVoxel * std::min({grid.spacingMm.x, grid.spacingMm.y, grid.spacingMm.z});
  // The pixels the box can cover: its corners' projections.
  double px0 = 1e300, px1 = -1e300, py0 = 1e300, py1 = -1e300;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 idx((c & 1) != 0 ? field.hi().x : field.lo().x,
                         (c & 2) != 0 ? field.hi().y : field.lo().y,
                         (c & 4) != 0 ? field.hi().z : field.lo().z);
    const glm::dvec2 p = map.pixelOf(view, grid.indexToWorld(idx));
    px0 = std::min(px0, p.x);
    px1 = std::max(px1, p.x);
    py0 = std::min(py0, p.y);
    py1 = std::max(py1, p.y);
  }
  const double backMm =
      glm::length(grid.indexToWorld(field.hi()) - grid.indexToWorld(field.lo())) + 1.0;
  const int xa = std::max(x0, int(std::floor(px0))), xb = std::min(x1 - 1, int(std::ceil(px1)));
  const int ya = std::max(0, int(std::floor(py0))), yb = std::min(y1 - 1, int(std::ceil(py1)));
  if (xa > xb || ya > yb) {
    return;
  }
  // Where to look along each ray: the depth of the nearest surface voxel whose disc (wide
  // enough to reach past the smooth surface's silhouette) covers the pixel. The surface lies
  // within about a voxel of the voxels' centres, so the march starts a little in front of it.
  const double voxelMm = std::max({grid.spacingMm.x, grid.spacingMm.y, grid.spacingMm.z});
  const int rPx = std::max(1, int(std::ceil(pol.coverVoxels * voxelMm * map.scalePxPerMm)));
  const int bw = xb - xa + 1;
  std::vector<double> zNear(std::size_t(bw) * std::size_t(yb - ya + 1),
                            std::numeric_limits<double>::infinity());
  for (const SurfaceMargin& sm : surface) {
    const glm::dvec3 p = grid.indexToWorld(glm::dvec3(sm.voxel));
    const glm::dvec2 c = map.pixelOf(view, p);
    const double z = glm::dot(p - map.centreMm, v.forward);
    const int cx = int(std::lround(c.x)), cy = int(std::lround(c.y));
    for (int y = std::max(cy - rPx, ya); y <= std::min(cy + rPx, yb); ++y) {
      for (int x = std::max(cx - rPx, xa); x <= std::min(cx + rPx, xb); ++x) {
        double& d = zNear[std::size_t(y - ya) * std::size_t(bw) + std::size_t(x - xa)];
        d = std::min(d, z);
      }
    }
  }
  const double windowMm = pol.windowVoxels * voxelMm;
  for (int y = ya; y <= yb; ++y) {
    for (int x = xa; x <= xb; ++x) {
      const double zn = zNear[std::size_t(y - ya) * std::size_t(bw) + std::size_t(x - xa)];
      if (!std::isfinite(zn)) {
        continue;  // no surface voxel near this pixel's ray
      }
      // The pixel's ray: centre + u·right + w·up + (t − back)·forward (mm), in index space,
      // starting behind the eye's side of the box.
      const double u = (double(x) - v.centrePx.x) / map.scalePxPerMm;
      const double w = -(double(y) - v.centrePx.y) / map.scalePxPerMm;
      const glm::dvec3 originIndex =
          grid.worldToIndex(map.centreMm + u * v.right + w * v.up - backMm * v.forward);
      const std::optional<RayInterval> clip =
          clipRayToBox(originIndex, dirIndex, field.lo(), field.hi());
      if (!clip) {
        continue;
      }
      const double tFrom = std::max(clip->tEnterMm, backMm + zn - windowMm);
      const double tTo = clip->tExitMm;  // a grazing ray meets it far behind that depth
      double tPrev = tFrom;
      double fPrev = field.sample(originIndex + tPrev * dirIndex);
      const auto steps = int(std::ceil((tTo - tFrom) / stepMm)) + 1;
      for (int i = 1; i <= steps; ++i) {
        const double t = tFrom + double(i) * stepMm;
        const double f = field.sample(originIndex + t * dirIndex);
        if (f >= pol.level && fPrev < pol.level) {
          double a = tPrev, b = t;
          for (int it = 0; it < pol.bisections; ++it) {
            const double mid = 0.5 * (a + b);
            (field.sample(originIndex + mid * dirIndex) >= pol.level ? b : a) = mid;
          }
          const glm::dvec3 hit = originIndex + b * dirIndex;
          const int own = field.owner(hit, surface);
          if (own >= 0) {
            const double facing = std::max(0.0, -glm::dot(field.normal(hit), v.forward));
            const glm::vec3 color =
                marginColor(surface[std::size_t(own)].marginMm, s) * float(0.35 + 0.65 * facing);
            map.image.at(x, y) = glm::vec4(color, 1.0F);
          }
          break;
        }
        tPrev = t;
        fPrev = f;
      }
    }
  }
}

void colourBar(MarginMap& map, const std::vector<SurfaceMargin>& surface,
               const MarginMapSettings& s) {
  const MapLayout lay;
  std::size_t counts[3] = {0, 0, 0};
  for (const SurfaceMargin& sm : surface) {
    counts[static_cast<int>(marginClass(sm.marginMm, s.marginMm))] += 1;
  }
  const double total = double(std::max<std::size_t>(surface.size(), 1));
  char edge[32];
  std::snprintf(edge, sizeof edge, "%g", s.marginMm);
  const std::string names[3] = {"m < 0 mm (residual tumour)",
                                "0 <= m < " + std::string(edge) + " mm (insufficient)",
                                "m >= " + std::string(edge) + " mm (complete)"};
  const glm::vec3 colors[3] = {s.belowZeroColor, s.belowMarginColor, s.atLeastMarginColor};
  const int y = map.image.height - lay.barPx + lay.marginPx;
  const int slot = map.image.width / 3;
  for (int i = 0; i < 3; ++i) {
    const int x = i * slot + lay.marginPx;
    for (int yy = y; yy < y + lay.swatchPx; ++yy) {
      for (int xx = x; xx < x + lay.swatchPx; ++xx) {
        map.image.at(xx, yy) = glm::vec4(colors[i], 1.0F);
      }
    }
    char share[32];
    std::snprintf(share, sizeof share, "%.1f %% of the surface", 100.0 * double(counts[i]) / total);
    map.labels.push_back({names[i], x + lay.swatchPx + 6, y - 1, colors[i]});
    map.labels.push_back({share, x + lay.swatchPx + 6, y + lay.textPx + 4, glm::vec3(0.85F)});
  }
}

}  // namespace

void MarginMapSettings::validate(const std::string& where) const {
  if (!(marginMm > 0.0) || !std::isfinite(marginMm)) {
    throw InputError(where + ".marginMm", "must be finite and > 0 mm");
  }
  if (widthPx < 128 || widthPx > 8192 || heightPx < 128 || heightPx > 8192) {
    throw InputError(where + ".sizePx", "width and height must be in [128, 8192] pixels");
  }
  const glm::dvec3 c = glm::cross(viewDir, up);
  if (!std::isfinite(glm::dot(c, c)) || !(glm::length(c) > 1e-9)) {
    throw InputError(where + ".viewDir", "must be finite and not parallel to the up vector");
  }
}

glm::vec3 marginColor(double marginMm, const MarginMapSettings& s) {
  switch (marginClass(marginMm, s.marginMm)) {
    case MarginClass::BelowZero:
      return s.belowZeroColor;
    case MarginClass::BelowMargin:
      return s.belowMarginColor;
    case MarginClass::AtLeastMargin:
      return s.atLeastMarginColor;
  }
  return s.belowZeroColor;
}

glm::dvec2 MarginMap::pixelOf(int view, const glm::dvec3& worldMm) const {
  const View& v = views[view];
  const glm::dvec3 d = worldMm - centreMm;
  return v.centrePx + scalePxPerMm * glm::dvec2(glm::dot(d, v.right), -glm::dot(d, v.up));
}

MarginMap renderMarginMap(const Grid& grid, const std::vector<SurfaceMargin>& surface,
                          const MarginMapSettings& s) {
  s.validate("marginMap");
  const MapLayout lay;
  MarginMap map;
  map.image = Image(s.widthPx, s.heightPx, glm::vec4(s.backgroundColor, 1.0F));
  const int viewH = s.heightPx - lay.barPx;
  const int viewW = s.widthPx / 2;
  map.views[0] = makeView(s.viewDir, s.up, {0.5 * viewW - 0.5, 0.5 * viewH - 0.5});
  map.views[1] = makeView(-s.viewDir, s.up, {1.5 * viewW - 0.5, 0.5 * viewH - 0.5});
  map.labels.push_back({"camera side", lay.marginPx, lay.marginPx, glm::vec3(0.9F)});
  map.labels.push_back({"opposite side", viewW + lay.marginPx, lay.marginPx, glm::vec3(0.9F)});
  if (surface.empty()) {
    map.labels.push_back({"no tumour", viewW / 2, viewH / 2, glm::vec3(0.9F)});
    return map;
  }
  glm::dvec3 lo(std::numeric_limits<double>::infinity());
  glm::dvec3 hi(-std::numeric_limits<double>::infinity());
  for (const SurfaceMargin& sm : surface) {
    const glm::dvec3 p = grid.indexToWorld(glm::dvec3(sm.voxel));
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  map.centreMm = 0.5 * (lo + hi);
  const double radiusMm = 0.5 * glm::length(hi - lo) + grid.spacingMm.x;
  map.scalePxPerMm = lay.fill * 0.5 * double(std::min(viewW, viewH)) / radiusMm;
  const TumourField field(grid, surface);
  castView(map, 0, grid, field, surface, s, 0, viewW, viewH);
  castView(map, 1, grid, field, surface, s, viewW, 2 * viewW, viewH);
  colourBar(map, surface, s);
  return map;
}

}  // namespace ablate::render
