// VolumeRenderer's tile loop: one ray per pixel, clipped to the volume (ray_box.hpp) and
// marched by ray_march.hpp.
#include "ray_march.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "ablate/cutaway.hpp"
#include "ablate/ray_box.hpp"
#include "ablate/render.hpp"
#include "lanes.hpp"
#include "view.hpp"

namespace ablate::render {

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

  detail::MarchVolume vol;
  vol.density = density_.data();
  vol.fill = fill_.data();
  vol.hu = ct_.data();
  vol.cls = state_.tissueClass().data();
  vol.brickMax = brickMax_.data();
  vol.brickAblated = brickAblated_.data();
  if (o.cutaway.kind != CutawayKind::None) {
    updateBrickTumour(o.tumourClass);
    vol.brickTumour = brickTumour_.data();
  }
  vol.px = p_.x;
  vol.pxy = std::ptrdiff_t(p_.x) * p_.y;
  vol.nx = n_.x;
  vol.nxy = std::ptrdiff_t(n_.x) * n_.y;
  vol.n = n_;
  vol.bricks = state_.brickCounts();
  vol.boxHi = glm::dvec3(n_ - 1) - 1e-4;  // keeps the +1 trilinear corner inside
  const detail::March m{vol, pr, s, o};
  // Rays are clipped to the box of voxel centres [0, n−1]; an axis with |d| < 1e-12 counts as
  // parallel, as in the brick walker.
  const double parallelEps = std::nextafter(1e-12, 0.0);
  std::uint64_t samplesTotal = 0;
  std::uint64_t pixelsTotal = 0;

  // One tile's pixels; compiled twice (below): for any x86-64 and, where the CPU has them,
  // with AVX2 and FMA (≈ 15 % fewer instructions per sample). Their colours may differ in the
  // last bits (the compiler's instruction choices), never in which samples are taken.
  const auto tile = [&](const PixelRect& rect, std::uint64_t& samples, std::uint64_t& rendered) {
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
          if (o.cutaway.kind != CutawayKind::None) {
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
