// The margin map: the tumour's surface coloured by its local margin (see margin_map.hpp).
#include "ablate/margin_map.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include <glm/geometric.hpp>

#include "ablate/error.hpp"

namespace ablate::render {
namespace {

// Layout of the map, in pixels.
struct MapLayout {
  int barPx = 60;         // height of the colour bar strip under the views
  int marginPx = 8;       // space around every element
  int swatchPx = 14;      // colour swatch in the bar
  int textPx = 14;        // label height the image layer draws at
  double fill = 0.85;     // the surface's projected extent fills this much of a view
  double splatScale = 0.8;  // disc radius per voxel size, in projected pixels
};

MarginMap::View makeView(const glm::dvec3& forward, const glm::dvec3& up, glm::dvec2 centrePx) {
  MarginMap::View v;
  v.forward = glm::normalize(forward);
  v.right = glm::normalize(glm::cross(v.forward, up));
  v.up = glm::cross(v.right, v.forward);
  v.centrePx = centrePx;
  return v;
}

// Every surface voxel's disc, drawn nearest first per pixel by a depth buffer.
void splatView(MarginMap& map, int view, const Grid& grid,
               const std::vector<SurfaceMargin>& surface, const MarginMapSettings& s,
               int x0, int x1, int y1) {
  const MapLayout lay;
  const MarginMap::View& v = map.views[view];
  const double voxelMm = std::max({grid.spacingMm.x, grid.spacingMm.y, grid.spacingMm.z});
  const int r = std::max(1, int(std::ceil(lay.splatScale * voxelMm * map.scalePxPerMm)));
  const int w = map.image.width;
  std::vector<double> depth(std::size_t(w) * std::size_t(y1),
                            std::numeric_limits<double>::infinity());
  const glm::dmat3 dir = grid.direction;
  for (const SurfaceMargin& sm : surface) {
    const glm::dvec3 p = grid.indexToWorld(glm::dvec3(sm.voxel));
    const glm::dvec3 n = dir * sm.normal;  // index axes to world axes (direction is orthonormal)
    const double facing = -glm::dot(n, v.forward);
    if (facing <= 0.0) {
      continue;  // faces away: its disc would only cover the front surface's edge
    }
    const glm::dvec2 c = map.pixelOf(view, p);
    const double z = glm::dot(p - map.centreMm, v.forward);
    const glm::vec3 color = marginColor(sm.marginMm, s) * float(0.35 + 0.65 * facing);
    const int cx = int(std::lround(c.x));
    const int cy = int(std::lround(c.y));
    for (int y = std::max(cy - r, 0); y <= std::min(cy + r, y1 - 1); ++y) {
      for (int x = std::max(cx - r, x0); x <= std::min(cx + r, x1 - 1); ++x) {
        const double dx = double(x) - c.x;
        const double dy = double(y) - c.y;
        double& d = depth[std::size_t(y) * std::size_t(w) + std::size_t(x)];
        if (dx * dx + dy * dy <= double(r * r) && z < d) {
          d = z;
          map.image.at(x, y) = glm::vec4(color, 1.0F);
        }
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
  splatView(map, 0, grid, surface, s, 0, viewW, viewH);
  splatView(map, 1, grid, surface, s, viewW, 2 * viewW, viewH);
  colourBar(map, surface, s);
  return map;
}

}  // namespace ablate::render
