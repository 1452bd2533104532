// VolumeRenderer's tile loop: one ray per pixel, clipped to the volume (ray_box.hpp) and
// marched by ray_march.hpp.
#include "ray_march.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "ablate/cutaway.hpp"
#include "ablate/ray_box.hpp"
#include "ablate/render.hpp"
#include "lanes.hpp"
#include "view.hpp"

namespace ablate::render {

namespace {

// Voxels the focus box grows beyond the box of the tumour and ablated voxels: a position
// whose nearest voxel is one lies within half a voxel of it, and rounding of a ray's entry
// into the box, and of sample positions, stays far below the rest.
constexpr double kFocusMarginVoxels = 1.0;

// A pixel rectangle [x0, x1) × [y0, y1).
struct ScreenRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  [[nodiscard]] bool contains(int x, int y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
  // Whether it shares a pixel with [xa, xb) × [ya, yb).
  [[nodiscard]] bool meets(int xa, int ya, int xb, int yb) const {
    return xa < x1 && x0 < xb && ya < y1 && y0 < yb;
  }
};

// The pixels whose rays can meet a cut-away box: a ray meets it only where its pixel centre
// lies in the hull of the box's projected corners (grown by two pixels for rounding), when
// the whole box lies in front of the eye; every pixel otherwise, and for a plane.
ScreenRect cutawayPixels(const Cutaway& c, const Grid& g, const detail::View& view) {
  const ScreenRect all{0, 0, view.width, view.height};
  if (c.kind != CutawayKind::Box) {
    return all;
  }
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (int corner = 0; corner < 8; ++corner) {
    const glm::dvec3 idx((corner & 1) != 0 ? c.boxHi.x : c.boxLo.x,
                         (corner & 2) != 0 ? c.boxHi.y : c.boxLo.y,
                         (corner & 4) != 0 ? c.boxHi.z : c.boxLo.z);
    double px = 0.0, py = 0.0, dist = 0.0;
    if (!view.project(g.indexToWorld(idx), px, py, dist)) {
      return all;
    }
    x0 = std::min(x0, px);
    x1 = std::max(x1, px);
    y0 = std::min(y0, py);
    y1 = std::max(y1, py);
  }
  // Clamped before the conversion: a corner close to the eye's plane projects far out.
  const auto pix = [](double v) { return int(std::floor(std::clamp(v, -1e6, 1e6))); };
  return {std::max(0, pix(x0 - 2.0)), std::max(0, pix(y0 - 2.0)),
          std::min(view.width, pix(x1 + 2.0) + 1), std::min(view.height, pix(y1 + 2.0) + 1)};
}

}  // namespace

detail::MarchVolume VolumeRenderer::marchVolume(const Overlays& o) {
  detail::MarchVolume vol;
  vol.density = density_.data();
  vol.fill = fill_.data();
  vol.hu = ct_.data();
  vol.cls = state_.tissueClass().data();
  vol.brickMax = brickMax_.data();
  vol.brickAblated = brickAblated_.data();
  vol.px = p_.x;
  vol.pxy = std::ptrdiff_t(p_.x) * p_.y;
  vol.nx = n_.x;
  vol.nxy = std::ptrdiff_t(n_.x) * n_.y;
  vol.n = n_;
  vol.bricks = state_.brickCounts();
  vol.boxHi = glm::dvec3(n_ - 1) - 1e-4;  // keeps the +1 trilinear corner inside
  if (o.cutaway.kind == CutawayKind::None) {
    return vol;
  }
  updateBrickTumour(o.tumourClass);
  if (focusStale_) {
    // The bricks marked as holding tumour or ablated voxels hold every such voxel; a
    // position whose nearest voxel is one lies within half a voxel of its brick.
    const glm::ivec3 nb = vol.bricks;
    glm::ivec3 lo(nb), hi(-1);
    for (int bz = 0; bz < nb.z; ++bz) {
      for (int by = 0; by < nb.y; ++by) {
        for (int bx = 0; bx < nb.x; ++bx) {
          const std::size_t b =
              std::size_t(bx) +
              std::size_t(nb.x) * (std::size_t(by) + std::size_t(nb.y) * std::size_t(bz));
          if (brickAblated_[b] != 0 || brickTumour_[b] != 0) {
            lo = glm::min(lo, glm::ivec3(bx, by, bz));
            hi = glm::max(hi, glm::ivec3(bx, by, bz));
          }
        }
      }
    }
    updateFocusCodes(vol, o.tumourClass, lo, hi);
    focusStale_ = false;
  }
  // Frames whose bricks did not change since (the camera moved, or nothing was deposited)
  // reuse the scan's result.
  if (focusVoxelLo_.x <= focusVoxelHi_.x) {
    vol.focusLo = glm::dvec3(focusVoxelLo_) - kFocusMarginVoxels;
    vol.focusHi = glm::dvec3(focusVoxelHi_) + kFocusMarginVoxels;
    vol.focusCode = focusCode_.data();
    vol.codeLo = focusCodeLo_;
    vol.codeDim = focusCodeDim_;
    vol.codeSentinel = std::int32_t(focusCode_.size() - 1);
    // A run's positions relative to the code box (and up to seven samples past its end, a
    // step at most 8 voxels: render.stepVoxels' bound) stay below 2^(30 − frac) voxels. The
    // run restarts every `segment` samples, so its error bound (a unit a step) stays below
    // 2⁻⁸ voxel; were the bound as large as a voxel (a grid of more than 2¹⁸ voxels an axis),
    // every lane would be classified exactly.
    const int reach = std::max({focusCodeDim_.x, focusCodeDim_.y, focusCodeDim_.z}) + 68;
    vol.codeFrac = std::clamp(30 - int(std::bit_width(std::uint32_t(reach))), 1, 20);
    vol.codeSegment =
        std::clamp<std::int64_t>(std::int64_t(1) << std::max(0, vol.codeFrac - 8), 8, 1024);
  }
  return vol;
}

void VolumeRenderer::updateFocusCodes(const detail::MarchVolume& vol, int tumourClass,
                                      const glm::ivec3& brickLo, const glm::ivec3& brickHi) {
  focusCode_.clear();
  focusVoxelLo_ = glm::ivec3(1 << 30);
  focusVoxelHi_ = glm::ivec3(-1);
  if (brickLo.x > brickHi.x) {
    return;
  }
  // The bricks' box grown by the focus box's margin and two voxels more, within the grid,
  // holds the nearest voxels of the focus box's positions in the grid, with a border of
  // voxels that are neither tumour nor zone on every side away from the grid's faces.
  const int grow = int(std::ceil(kFocusMarginVoxels)) + 2;
  const int brick = detail::BrickWalker::kBrick;
  focusCodeLo_ = glm::max(glm::ivec3(0), brickLo * brick - grow);
  const glm::ivec3 hi = glm::min(n_ - 1, (brickHi + 1) * brick + grow);
  focusCodeDim_ = hi - focusCodeLo_ + 1;
  const std::size_t voxels =
      std::size_t(focusCodeDim_.x) * std::size_t(focusCodeDim_.y) * std::size_t(focusCodeDim_.z);
  focusCode_.assign(voxels + 1, 0);
  focusCode_[voxels] = detail::kFocusSentinel;
  const std::ptrdiff_t px = p_.x, pxy = std::ptrdiff_t(p_.x) * p_.y;
  const std::uint8_t* cls = state_.tissueClass().data();
  std::size_t q = 0;
  for (int k = focusCodeLo_.z; k <= hi.z; ++k) {
    for (int j = focusCodeLo_.y; j <= hi.y; ++j) {
      const std::uint8_t* f = fill_.data() + ((focusCodeLo_.x + 1) + px * (j + 1) + pxy * (k + 1));
      const std::uint8_t* c =
          cls + (focusCodeLo_.x + std::ptrdiff_t(n_.x) * (j + std::ptrdiff_t(n_.y) * k));
      for (int i = 0; i < focusCodeDim_.x; ++i, ++q) {
        if (f[i] != 255 && (tumourClass < 0 || c[i] != tumourClass)) {
          continue;
        }
        const glm::ivec3 at(focusCodeLo_.x + i, j, k);
        focusCode_[q] = detail::encodeFocus(detail::focusVoxel(vol, tumourClass, at.x, j, k));
        focusVoxelLo_ = glm::min(focusVoxelLo_, at);
        focusVoxelHi_ = glm::max(focusVoxelHi_, at);
      }
    }
  }
}

void VolumeRenderer::renderTiles(const Camera& camera, const RenderSettings& s, const Overlays& o,
                                 const std::vector<PixelRect>& tileRects,
                                 const std::vector<std::uint8_t>* pixelMask) {
  const detail::MarchTables& pr = prepare(s);
  const detail::View view(camera, s.widthPx, s.heightPx);
  std::vector<int> todo;
  for (int t = 0; t < int(tileRects.size()); ++t) {
    if (!tileRects[std::size_t(t)].empty()) {
      todo.push_back(t);
    }
  }
  stats_.tilesTotal = tileRects.size();
  stats_.tilesRendered = todo.size();

  const detail::MarchVolume vol = marchVolume(o);
  // Only rays through these pixels can meet a cut-away box (all for a plane, or without
  // empty-space skipping: the march that takes every sample checks every ray; none without a
  // cut-away).
  const ScreenRect cutPixels =
      o.cutaway.kind == CutawayKind::None
          ? ScreenRect{}
          : (s.emptySpaceSkipping ? cutawayPixels(o.cutaway, state_.grid(), view)
                                  : ScreenRect{0, 0, s.widthPx, s.heightPx});
  const std::array<detail::FocusLook, 256> looks = o.cutaway.kind != CutawayKind::None
                                                       ? detail::focusLooks(o.cutaway, pr)
                                                       : std::array<detail::FocusLook, 256>{};
  const detail::March m{vol, pr, s, o, looks.data()};
  // Rays are clipped to the box of voxel centres [0, n−1]; an axis with |d| < 1e-12 counts as
  // parallel, as in the brick walker.
  const double parallelEps = std::nextafter(1e-12, 0.0);
  std::uint64_t samplesTotal = 0;
  std::uint64_t pixelsTotal = 0;

  // One tile's pixels; compiled twice (below): for any x86-64 and, where the CPU has them,
  // with AVX2 and FMA (≈ 15 % fewer instructions per sample). Their colours may differ in the
  // last bits (the compiler's instruction choices), never in which samples are taken.
  const auto tile = [&](const PixelRect& rect, std::uint64_t& samples, std::uint64_t& rendered) {
    // Whether any of the tile's rays can meet the cut-away: most tiles are tested once here,
    // not once a ray.
    const bool tileCut = cutPixels.meets(rect.x0, rect.y0, rect.x1, rect.y1);
    for (int y = rect.y0; y < rect.y1; ++y) {
      for (int x = rect.x0; x < rect.x1; ++x) {
        const std::size_t pi = std::size_t(y) * std::size_t(s.widthPx) + std::size_t(x);
        if (pixelMask != nullptr && (*pixelMask)[pi] == 0) {
          continue;
        }
        ++rendered;
        glm::dvec3 ow, dw;
        view.ray(x, y, ow, dw);
        detail::Ray ray{pr.w2i * (ow - pr.origin), pr.w2i * dw};  // index units per mm
        detail::RayState r;
        std::int64_t lastK = -1;  // the last sample the result depends on; -1: none
        if (const std::optional<RayInterval> clip =
                clipRayToBox(ray.origin, ray.dir, glm::dvec3(0.0), vol.boxHi, parallelEps)) {
          ray.t0 = clip->tEnterMm;
          ray.t1 = clip->tExitMm;
          ray.lightDir = glm::vec3(-dw);  // headlight: towards the eye
          if (s.jitter) {
            ray.jitter = double(rayJitter(std::uint32_t(x), std::uint32_t(y), s.jitterSeed));
          }
          if (tileCut && cutPixels.contains(x, y)) {
            ray.tCut = cutEndMm(o.cutaway, ray.origin, ray.dir, ow, dw);
          }
          lastK = detail::marchRay(m, ray, r, samples);
        }
        raw_.pixels[pi] = glm::vec4(r.C + (1.0F - r.A) * s.background, r.A);
        lastSample_[pi] = std::int32_t(
            std::clamp<std::int64_t>(lastK, -1, std::numeric_limits<std::int32_t>::max()));
        depth_[pi] = r.depth;
        normals_[pi] = r.normal;
        ablatedMask_[pi] = r.crossedAblated ? 1 : 0;
      }
    }
  };
  const bool avx2 = s.simd && detail::hasAvx2Fma();

#pragma omp parallel for schedule(dynamic, 1) num_threads(s.threads) \
    reduction(+ : samplesTotal, pixelsTotal)
  for (std::ptrdiff_t ti = 0; ti < std::ptrdiff_t(todo.size()); ++ti) {
    const PixelRect& rect = tileRects[std::size_t(todo[std::size_t(ti)])];
    std::uint64_t samples = 0;
    std::uint64_t rendered = 0;
    if (avx2) {
      detail::runAvx2Fma(tile, rect, samples, rendered);
    } else {
      tile(rect, samples, rendered);
    }
    samplesTotal += samples;
    pixelsTotal += rendered;
  }
  stats_.samples = samplesTotal;
  stats_.pixelsRendered = std::size_t(pixelsTotal);
}

}  // namespace ablate::render
