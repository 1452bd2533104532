// The radiologist's slice view: square millimetre pixels, contours, needle path, scale bar,
// orientation letters and legend (see slice_view.hpp).
#include "ablate/slice_view.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>

#include "ablate/error.hpp"

namespace ablate::render {
namespace {

// The view's in-plane axes (u to the right, v downwards) and the plane's normal, as index axes.
struct PlaneAxes {
  int u = 0;
  int v = 1;
  int normal = 2;
  bool flipV = false;  // v runs against its index axis (superior at the top)
};

PlaneAxes planeAxes(SliceAxis axis) {
  switch (axis) {
    case SliceAxis::Axial:
      return {0, 1, 2, false};
    case SliceAxis::Coronal:
      return {0, 2, 1, true};
    case SliceAxis::Sagittal:
      return {1, 2, 0, true};
  }
  return {};
}

// Maps pixel centres to continuous index coordinates in the plane and back.
struct PixelMap {
  PlaneAxes axes;
  glm::dvec3 spacingMm;
  double mmPerPx = 1.0;
  double extentVMm = 0.0;
  [[nodiscard]] double indexU(double xPx) const {
    return (xPx + 0.5) * mmPerPx / spacingMm[axes.u] - 0.5;
  }
  [[nodiscard]] double indexV(double yPx) const {
    const double mm = (yPx + 0.5) * mmPerPx;
    return (axes.flipV ? extentVMm - mm : mm) / spacingMm[axes.v] - 0.5;
  }
  // Pixel coordinates (continuous, pixel centres at integers) of an index-space point.
  [[nodiscard]] glm::dvec2 pixelOf(const glm::dvec3& idx) const {
    const double uMm = (idx[axes.u] + 0.5) * spacingMm[axes.u];
    const double vMmIdx = (idx[axes.v] + 0.5) * spacingMm[axes.v];
    const double vMm = axes.flipV ? extentVMm - vMmIdx : vMmIdx;
    return {uMm / mmPerPx - 0.5, vMm / mmPerPx - 0.5};
  }
};

// Bilinear interpolation of a per-voxel quantity over the plane at `slice`, clamped to the
// grid; `value(i, j, k)` reads a voxel.
template <class F>
double bilinear(const Grid& g, const PlaneAxes& a, int slice, double iu, double iv, F&& value) {
  const int nu = g.size[a.u];
  const int nv = g.size[a.v];
  iu = std::clamp(iu, 0.0, double(nu - 1));
  iv = std::clamp(iv, 0.0, double(nv - 1));
  const int u0 = std::min(int(iu), std::max(nu - 2, 0));
  const int v0 = std::min(int(iv), std::max(nv - 2, 0));
  const int u1 = std::min(u0 + 1, nu - 1);
  const int v1 = std::min(v0 + 1, nv - 1);
  const double fu = iu - double(u0);
  const double fv = iv - double(v0);
  const auto at = [&](int u, int v) {
    glm::ivec3 ijk(0);
    ijk[a.u] = u;
    ijk[a.v] = v;
    ijk[a.normal] = slice;
    return double(value(ijk.x, ijk.y, ijk.z));
  };
  return (1.0 - fv) * ((1.0 - fu) * at(u0, v0) + fu * at(u1, v0)) +
         fv * ((1.0 - fu) * at(u0, v1) + fu * at(u1, v1));
}

using PixelMask = std::vector<std::uint8_t>;

// A voxel mask resampled to the view: a pixel is inside where the bilinear interpolation of
// the 0/1 mask is at least 0.5 (smooth outlines, no voxel staircase at 2× magnification).
template <class F>
PixelMask resampleMask(const Grid& g, const PixelMap& pm, int slice, int w, int h, F&& inside) {
  PixelMask m(std::size_t(w) * std::size_t(h), 0);
  for (int y = 0; y < h; ++y) {
    const double iv = pm.indexV(y);
    for (int x = 0; x < w; ++x) {
      const double f = bilinear(g, pm.axes, slice, pm.indexU(x), iv,
                                [&](int i, int j, int k) { return inside(i, j, k) ? 1.0 : 0.0; });
      m[std::size_t(y) * std::size_t(w) + std::size_t(x)] = f >= 0.5 ? 1 : 0;
    }
  }
  return m;
}

// Paints the inner band of width `widthPx` of a pixel mask: pixels inside with a pixel outside
// (or the image edge) within a Chebyshev distance of widthPx.
void drawContour(Image& img, const PixelMask& m, int widthPx, const glm::vec3& color) {
  const int w = img.width;
  const int h = img.height;
  const auto in = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < w && y < h &&
           m[std::size_t(y) * std::size_t(w) + std::size_t(x)] != 0;
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!in(x, y)) {
        continue;
      }
      bool edge = false;
      for (int dy = -widthPx; dy <= widthPx && !edge; ++dy) {
        for (int dx = -widthPx; dx <= widthPx && !edge; ++dx) {
          edge = !in(x + dx, y + dy);
        }
      }
      if (edge) {
        img.at(x, y) = glm::vec4(color, 1.0F);
      }
    }
  }
}

void fillRect(Image& img, int x0, int y0, int x1, int y1, const glm::vec3& color) {
  for (int y = std::max(y0, 0); y < std::min(y1, img.height); ++y) {
    for (int x = std::max(x0, 0); x < std::min(x1, img.width); ++x) {
      img.at(x, y) = glm::vec4(color, 1.0F);
    }
  }
}

// A line of width `widthPx` between two pixel positions (clipped to the image), stamped as
// squares every half pixel along it.
void drawLine(Image& img, glm::dvec2 a, glm::dvec2 b, int widthPx, const glm::vec3& color) {
  const double len = glm::length(b - a);
  const int steps = std::max(1, int(std::ceil(len * 2.0)));
  if (!(len < 1e7)) {
    return;  // far outside the view (or non-finite): nothing to draw
  }
  const int r0 = (widthPx - 1) / 2;
  const int r1 = widthPx / 2;
  for (int s = 0; s <= steps; ++s) {
    const glm::dvec2 p = a + (b - a) * (double(s) / double(steps));
    const int cx = int(std::lround(p.x));
    const int cy = int(std::lround(p.y));
    fillRect(img, cx - r0, cy - r0, cx + r1 + 1, cy + r1 + 1, color);
  }
}

// Orientation letters at the middle of each edge: left, right, top, bottom.
std::array<const char*, 4> orientationLetters(SliceAxis axis) {
  switch (axis) {
    case SliceAxis::Axial:
      return {"R", "L", "A", "P"};
    case SliceAxis::Coronal:
      return {"R", "L", "S", "I"};
    case SliceAxis::Sagittal:
      return {"A", "P", "S", "I"};
  }
  return {"", "", "", ""};
}

// Typographic sizes of the annotation layer, in pixels.
struct AnnotationLayout {
  int marginPx = 6;      // distance of every annotation from the image edge
  int rowPx = 18;        // legend row height
  int swatchPx = 12;     // legend colour swatch
  int textPx = 14;       // text height the image layer draws labels at
  int barHeightPx = 3;   // scale bar thickness
  double charEm = 0.62;  // a generous average glyph width of DejaVu Sans, in text heights
  float backdrop = 0.45F;  // the legend's slots are darkened to this share, so text reads
  double keepClearMm = 20.0;  // the legend stays this far from the plane's point and the tip
};

// A rectangle of the annotation layer, [x0, x1) × [y0, y1) in pixels.
struct Box {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  [[nodiscard]] bool overlaps(const Box& o) const {
    return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1;
  }
};

// Places annotations without overlap and wholly inside the image: what does not fit (a short
// image's legend, the letters of a strip a few pixels high) is left out, never drawn across
// the edge or over another label.
class Placer {
 public:
  Placer(SliceView& view, const AnnotationLayout& lay) : view_(view), lay_(lay) {}
  [[nodiscard]] int textWidthPx(const std::string& text) const {
    return int(std::ceil(lay_.charEm * double(lay_.textPx) * double(text.size()))) + 2;
  }
  [[nodiscard]] bool isFree(const Box& b) const {
    if (b.x0 < 0 || b.y0 < 0 || b.x1 > view_.image.width || b.y1 > view_.image.height) {
      return false;
    }
    return std::none_of(taken_.begin(), taken_.end(), [&](const Box& t) { return t.overlaps(b); });
  }
  // Takes the box when free; returns whether it did.
  bool take(const Box& b) {
    if (!isFree(b)) {
      return false;
    }
    taken_.push_back(b);
    return true;
  }
  // Keeps a region clear of annotations (the anatomy being read), inside the image or not.
  void reserve(const Box& b) { taken_.push_back(b); }
  bool text(const std::string& t, int x, int y, const glm::vec3& color) {
    if (!take({x, y, x + textWidthPx(t), y + lay_.textPx})) {
      return false;
    }
    view_.labels.push_back({t, x, y, color});
    return true;
  }

 private:
  SliceView& view_;
  const AnnotationLayout& lay_;
  std::vector<Box> taken_;
};

// The orientation letters at the middle of each edge (top first: on a strip too short for
// both, the top one stays) and the scale bar, bottom left, with its length above it.
void placeLettersAndScaleBar(SliceView& view, const SliceViewSettings& s, Placer& place,
                             const AnnotationLayout& lay) {
  Image& img = view.image;
  const int w = img.width;
  const int h = img.height;
  const auto letters = orientationLetters(s.slice.axis);
  const int midY = std::clamp(h / 2 - lay.textPx / 2, 0, std::max(0, h - lay.textPx));
  (void)place.text(letters[2], w / 2 - lay.textPx / 4, lay.marginPx, glm::vec3(1.0F));
  (void)place.text(letters[3], w / 2 - lay.textPx / 4, h - lay.marginPx - lay.textPx,
                   glm::vec3(1.0F));
  (void)place.text(letters[0], lay.marginPx, midY, glm::vec3(1.0F));
  (void)place.text(letters[1], w - lay.marginPx - lay.textPx / 2, midY, glm::vec3(1.0F));

  const int barPx = int(std::lround(s.scaleBarMm / view.mmPerPx));
  const int by = h - lay.marginPx - lay.barHeightPx;
  char bar[32];
  std::snprintf(bar, sizeof bar, "%g mm", s.scaleBarMm);
  const int labelY = by - lay.textPx - 2;
  // The bar only with its length written above it: a bar without a number misleads.
  const Box barBox{lay.marginPx, by, lay.marginPx + barPx, by + lay.barHeightPx};
  if (place.isFree(barBox) && place.text(bar, lay.marginPx, labelY, glm::vec3(1.0F))) {
    (void)place.take(barBox);
    fillRect(img, barBox.x0, barBox.y0, barBox.x1, barBox.y1, glm::vec3(1.0F));
  }
}

// The legend: one row per drawn contour, in columns below the top letter's row: the first
// column at the left edge, the next at the right edge, then inwards, each row in the next
// free slot of its column (on a short image letters, the scale bar and the reserved centre
// take some); rows with no free slot left are left out.
void placeLegend(SliceView& view, const std::vector<std::pair<std::string, glm::vec3>>& rows,
                 Placer& place, const AnnotationLayout& lay) {
  Image& img = view.image;
  int columnPx = 0;
  for (const auto& row : rows) {
    columnPx = std::max(columnPx, lay.swatchPx + 6 + place.textWidthPx(row.first) + 8);
  }
  const int top = lay.marginPx + lay.textPx + 4;
  const int slotsPerColumn = std::max(1, (img.height - top) / lay.rowPx);
  std::size_t next = 0;
  for (int slot = 0; next < rows.size(); ++slot) {
    const int column = slot / slotsPerColumn;
    const int pair = column / 2;
    const int left = lay.marginPx + pair * columnPx;
    const int right = img.width - lay.marginPx - (pair + 1) * columnPx + 8;
    if (left + columnPx > right + 8 && column > 0) {
      break;  // the columns from both edges have met: no room left
    }
    const int x = column % 2 == 0 ? left : right;
    const int y = top + (slot % slotsPerColumn) * lay.rowPx;
    const auto& [name, color] = rows[next];
    const Box box{x, y, x + lay.swatchPx + 6 + place.textWidthPx(name), y + lay.textPx};
    if (!place.take(box)) {
      continue;  // taken or outside: try the next slot
    }
    // The swatch's part of the row is darkened here; the text's part by the image layer,
    // which measures the text (the slot's width is only an upper estimate).
    const int textX = x + lay.swatchPx + 6;
    for (int py = box.y0; py < box.y1; ++py) {
      for (int px = box.x0; px < textX; ++px) {
        img.at(px, py) = glm::vec4(glm::vec3(img.at(px, py)) * lay.backdrop, 1.0F);
      }
    }
    fillRect(img, x, y + 2, x + lay.swatchPx, y + 2 + lay.swatchPx, color);
    view.labels.push_back({name, textX, y, color, lay.backdrop});
    ++next;
  }
}

// `clearPx`: pixel positions (the plane's point, the tool's tip) the legend keeps
// keepClearMm away from, so it never covers what the slice was taken to show.
void annotate(SliceView& view, const SliceViewSettings& s, bool withMargin,
              const std::vector<glm::dvec2>& clearPx) {
  const AnnotationLayout lay;
  Placer place(view, lay);
  placeLettersAndScaleBar(view, s, place, lay);
  const int r = int(std::lround(lay.keepClearMm / view.mmPerPx));
  for (const glm::dvec2& p : clearPx) {
    const int x = int(std::lround(std::clamp(p.x, -1e6, 1e6)));
    const int y = int(std::lround(std::clamp(p.y, -1e6, 1e6)));
    place.reserve({x - r, y - r, x + r + 1, y + r + 1});
  }
  std::vector<std::pair<std::string, glm::vec3>> rows;
  if (s.slice.tumourClass >= 0) {
    rows.emplace_back("tumour", s.slice.tumourColor);
  }
  if (s.slice.ablationContour) {
    rows.emplace_back("ablation zone", s.slice.ablationColor);
  }
  if (withMargin) {
    rows.emplace_back("margin shell", s.slice.marginColor);
  }
  for (const SliceStructure& st : s.structures) {
    rows.emplace_back(st.name, st.color);
  }
  if (s.needleTipMm) {
    rows.emplace_back(s.toolName, s.needleColor);
  }
  placeLegend(view, rows, place, lay);
}

}  // namespace

void SliceViewSettings::validate(const std::string& where) const {
  slice.validate(where);
  if (sizePx < 16 || sizePx > 8192) {
    throw InputError(where + ".sizePx", "must be in [16, 8192] pixels, got " +
                                            std::to_string(sizePx));
  }
  if (contourPx < 1 || contourPx > 16) {
    throw InputError(where + ".contourPx", "must be in [1, 16] pixels");
  }
  if (!(scaleBarMm > 0.0) || !std::isfinite(scaleBarMm)) {
    throw InputError(where + ".scaleBarMm", "must be finite and > 0 mm");
  }
  for (const auto& p : {needleBackMm, needleTipMm}) {
    if (p && !std::isfinite(p->x + p->y + p->z)) {
      throw InputError(where + ".needle", "must be finite points");
    }
  }
}

SliceRaster sliceRaster(const Grid& g, SliceAxis axis, int sizePx) {
  const PlaneAxes a = planeAxes(axis);
  const double extentU = double(g.size[a.u]) * g.spacingMm[a.u];
  const double extentV = double(g.size[a.v]) * g.spacingMm[a.v];
  const double finest = std::min({g.spacingMm.x, g.spacingMm.y, g.spacingMm.z});
  SliceRaster r;
  r.mmPerPx = std::min(finest, std::max(extentU, extentV) / double(std::max(sizePx, 1)));
  r.widthPx = std::max(1, int(std::lround(extentU / r.mmPerPx)));
  r.heightPx = std::max(1, int(std::lround(extentV / r.mmPerPx)));
  return r;
}

SliceView renderSliceView(const HuVolume& ct, const AblationState& state,
                          const SliceViewSettings& s, const std::vector<std::uint8_t>* margin) {
  s.validate("slice");
  checkSliceInputs(ct, state, margin);
  const Grid& g = ct.grid();
  for (const SliceStructure& st : s.structures) {
    if (st.mask.size() != ct.size()) {
      throw InputError("slice.structures." + st.name, "mask does not match the CT grid");
    }
  }
  const SliceRaster r = sliceRaster(g, s.slice.axis, s.sizePx);
  SliceView view;
  view.mmPerPx = r.mmPerPx;
  view.sliceIndex = sliceIndex(g, s.slice);
  view.image = Image(r.widthPx, r.heightPx);
  const PlaneAxes axes = planeAxes(s.slice.axis);
  const PixelMap pm{axes, g.spacingMm, r.mmPerPx, double(g.size[axes.v]) * g.spacingMm[axes.v]};
  const int slice = view.sliceIndex;
  const double lo = s.slice.levelHu - 0.5 * s.slice.windowHu;
  for (int y = 0; y < r.heightPx; ++y) {
    const double iv = pm.indexV(y);
    for (int x = 0; x < r.widthPx; ++x) {
      const double hu = bilinear(g, axes, slice, pm.indexU(x), iv,
                                 [&](int i, int j, int k) { return ct.at(i, j, k); });
      const auto v = float(std::clamp((hu - lo) / s.slice.windowHu, 0.0, 1.0));
      view.image.at(x, y) = glm::vec4(v, v, v, 1.0F);
    }
  }
  const auto contour = [&](auto&& inside, const glm::vec3& color) {
    drawContour(view.image, resampleMask(g, pm, slice, r.widthPx, r.heightPx, inside),
                s.contourPx, color);
  };
  const auto voxel = [&](int i, int j, int k) { return g.linear(i, j, k); };
  if (margin != nullptr) {
    contour([&](int i, int j, int k) { return (*margin)[voxel(i, j, k)] != 0; },
            s.slice.marginColor);
  }
  for (const SliceStructure& st : s.structures) {
    contour([&](int i, int j, int k) { return st.mask[voxel(i, j, k)] != 0; }, st.color);
  }
  if (s.slice.ablationContour) {
    contour([&](int i, int j, int k) { return state.ablated(voxel(i, j, k)); },
            s.slice.ablationColor);
  }
  if (s.slice.tumourClass >= 0) {
    contour(
        [&](int i, int j, int k) {
          return int(state.tissueClass().at(i, j, k)) == s.slice.tumourClass;
        },
        s.slice.tumourColor);
  }
  if (s.needleTipMm) {
    const glm::dvec2 tip = pm.pixelOf(g.worldToIndex(*s.needleTipMm));
    const glm::dvec2 back = s.needleBackMm ? pm.pixelOf(g.worldToIndex(*s.needleBackMm)) : tip;
    drawLine(view.image, back, tip, s.contourPx, s.needleColor);
    drawLine(view.image, tip - glm::dvec2(3.0, 0.0), tip + glm::dvec2(3.0, 0.0), s.contourPx,
             s.needleColor);  // a cross at the tip, seen even when the shaft is end-on
    drawLine(view.image, tip - glm::dvec2(0.0, 3.0), tip + glm::dvec2(0.0, 3.0), s.contourPx,
             s.needleColor);
  }
  std::vector<glm::dvec2> clear = {pm.pixelOf(g.worldToIndex(s.slice.throughMm))};
  if (s.needleTipMm) {
    clear.push_back(pm.pixelOf(g.worldToIndex(*s.needleTipMm)));
  }
  annotate(view, s, margin != nullptr, clear);
  return view;
}

}  // namespace ablate::render
