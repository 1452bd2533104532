// The lock-step ray caster: frames, incremental frames and the screen-space overlays. See
// render.hpp for the model; derived.cpp keeps the derived bytes, ray_march.cpp marches the
// rays; the comments here say why.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include "ablate/error.hpp"
#include "ablate/render.hpp"
#include "ray_march.hpp"
#include "view.hpp"

namespace ablate::render {

VolumeRenderer::VolumeRenderer(const HuVolume& ct, const AblationState& state, TransferFunction tf)
    : ct_(ct), state_(state), tf_(std::move(tf)) {
  if (!(ct.grid() == state.grid())) {
    throw InputError("renderer", "the CT volume and the ablation state must share one grid");
  }
  tf_.validate("transfer");
  n_ = state.grid().size;
  p_ = n_ + 2;
  const std::size_t padded = std::size_t(p_.x) * std::size_t(p_.y) * std::size_t(p_.z);
  density_.assign(padded, 0);
  fill_.assign(padded, 0);
  const glm::ivec3 nb = state.brickCounts();
  brickMax_.assign(std::size_t(nb.x) * std::size_t(nb.y) * std::size_t(nb.z), 0);
  brickAblated_.assign(brickMax_.size(), 0);
  focusStale_ = true;
  snapshotSlot_.assign(brickMax_.size(), kNoSnapshot);
}

void VolumeRenderer::setTransferFunction(TransferFunction tf) {
  tf.validate("transfer");
  if (tf.baselineOverHu != tf_.baselineOverHu) {
    derivedValid_ = false;
  }
  if (!(tf == tf_)) {
    lastCamera_.reset();  // the next incremental frame must be a full one
  }
  tf_ = std::move(tf);
}

std::size_t VolumeRenderer::derivedBytes() const {
  return density_.size() + fill_.size() + brickMax_.size() + brickAblated_.size() +
         brickTumour_.size() + focusCode_.size() +
         baseLut_.size() + snapshotSlot_.size() * sizeof(std::uint32_t) +
         snapshotF_.size() * sizeof(float) + snapshotD_.size() * sizeof(double);
}

std::vector<VolumeRenderer::PixelRect> VolumeRenderer::tileGrid(const RenderSettings& s) {
  const int tp = s.tilePx;
  const int tw = (s.widthPx + tp - 1) / tp;
  const int th = (s.heightPx + tp - 1) / tp;
  std::vector<PixelRect> tiles(std::size_t(tw) * std::size_t(th));
  for (int ty = 0; ty < th; ++ty) {
    for (int tx = 0; tx < tw; ++tx) {
      tiles[std::size_t(ty) * std::size_t(tw) + std::size_t(tx)] = {
          tx * tp, ty * tp, std::min(s.widthPx, (tx + 1) * tp),
          std::min(s.heightPx, (ty + 1) * tp)};
    }
  }
  return tiles;
}

const Image& VolumeRenderer::render(const Camera& camera, const RenderSettings& settings,
                                    const Overlays& overlays) {
  camera.validate("camera");
  settings.validate("render");
  overlays.cutaway.validate("cutaway");
  if (settings.opacitySource != derivedSource_) {
    derivedSource_ = settings.opacitySource;
    derivedValid_ = false;
  }
  stats_ = {};
  syncDerived(false, settings.threads, nullptr);
  const std::vector<PixelRect> tiles = tileGrid(settings);
  // Every pixel is written by a full frame: resize only, no clearing.
  raw_.width = settings.widthPx;
  raw_.height = settings.heightPx;
  const std::size_t np = std::size_t(settings.widthPx) * std::size_t(settings.heightPx);
  raw_.pixels.resize(np);
  normals_.resize(np);
  depth_.resize(np);
  ablatedMask_.resize(np);
  lastSample_.resize(np);
  dirty_.assign(np, 0);
  renderTiles(camera, settings, overlays, tiles, nullptr);
  lastCamera_ = camera;
  lastSettings_ = settings;
  lastTumourClass_ = overlays.tumourClass;
  lastTint_ = overlays.tumourTint;
  lastTintStrength_ = overlays.tumourTintStrength;
  lastCutaway_ = overlays.cutaway;
  composeOutput(camera, settings, overlays, nullptr);
  return out_;
}

bool VolumeRenderer::markChangedPixels(const ChangedBox& box, const detail::View& view, double dt,
                                       int tilePx, std::vector<PixelRect>& tiles) {
  const Grid& g = state_.grid();
  const int w = view.width;
  const int h = view.height;
  const int tp = tilePx;
  const int tw = (w + tp - 1) / tp;
  // Samples up to two voxels away read a changed voxel (trilinear + central differences);
  // the box of the brick's changed voxels grown by 3 below and 4 above covers them with a
  // voxel to spare. A ray through pixel centre (x, y) meets the box only inside the hull of
  // its projected corners (one pixel more on each side), and not before ray parameter tMin.
  const glm::dvec3 lo = glm::dvec3(box.lo) - 3.0;
  const glm::dvec3 hi = glm::dvec3(box.hi) + 4.0;
  std::array<glm::dvec3, 8> cw{};
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (int corner = 0; corner < 8; ++corner) {
    const glm::dvec3 idx((corner & 1) != 0 ? hi.x : lo.x, (corner & 2) != 0 ? hi.y : lo.y,
                         (corner & 4) != 0 ? hi.z : lo.z);
    cw[std::size_t(corner)] = g.indexToWorld(idx);
    double px = 0.0, py = 0.0, dist = 0.0;
    if (!view.project(cw[std::size_t(corner)], px, py, dist)) {
      return false;  // a corner behind the eye: every pixel
    }
    x0 = std::min(x0, px);
    x1 = std::max(x1, px);
    y0 = std::min(y0, py);
    y1 = std::max(y1, py);
  }
  // Orthographic rays start on the eye's plane, so t is the depth along the view direction
  // (least at a corner); perspective rays start at the eye, so t is the distance from it,
  // at least the centre's less the box's radius.
  double tMin = 0.0;
  if (view.ortho) {
    tMin = std::numeric_limits<double>::max();
    for (const glm::dvec3& c : cw) {
      tMin = std::min(tMin, glm::dot(c - view.eye, view.forward));
    }
  } else {
    glm::dvec3 centre(0.0);
    for (const glm::dvec3& c : cw) {
      centre += c / 8.0;
    }
    double radius = 0.0;
    for (const glm::dvec3& c : cw) {
      radius = std::max(radius, glm::length(c - centre));
    }
    tMin = glm::length(centre - view.eye) - radius;
  }
  tMin -= 1e-6 * (1.0 + std::abs(tMin));
  // Clamped before the conversion: a corner close to the eye's plane projects far out.
  const auto pix = [](double v) { return int(std::floor(std::clamp(v, -1e6, 1e6))); };
  const int xa = std::max(0, pix(x0 - 1.0)), xb = std::min(w - 1, pix(x1 + 1.0));
  const int ya = std::max(0, pix(y0 - 1.0)), yb = std::min(h - 1, pix(y1 + 1.0));
  for (int y = ya; y <= yb; ++y) {
    for (int x = xa; x <= xb; ++x) {
      const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
      // A ray whose last sample (where it turned opaque, or its last in the volume) comes
      // before tMin read no changed voxel: its pixel stays. So do rays missing the volume.
      // Sample k lies at most at (k + 1)·dt (its jitter is below one step).
      if (dirty_[i] != 0 || lastSample_[i] < 0 || (double(lastSample_[i]) + 1.0) * dt < tMin) {
        continue;
      }
      dirty_[i] = 1;
      PixelRect& r = tiles[std::size_t(y / tp) * std::size_t(tw) + std::size_t(x / tp)];
      r = r.empty() ? PixelRect{x, y, x + 1, y + 1}
                    : PixelRect{std::min(r.x0, x), std::min(r.y0, y), std::max(r.x1, x + 1),
                                std::max(r.y1, y + 1)};
    }
  }
  return true;
}

const Image& VolumeRenderer::renderIncremental(const Camera& camera, const RenderSettings& settings,
                                               const Overlays& overlays) {
  const bool same = derivedValid_ && lastCamera_ && *lastCamera_ == camera && lastSettings_ &&
                    *lastSettings_ == settings && settings.opacitySource == derivedSource_ &&
                    lastTumourClass_ == overlays.tumourClass && lastTint_ == overlays.tumourTint &&
                    lastTintStrength_ == overlays.tumourTintStrength &&
                    lastCutaway_ == overlays.cutaway;
  if (!same) {
    render(camera, settings, overlays);
    return out_;
  }
  stats_ = {};
  std::vector<ChangedBox> changed;
  syncDerived(false, settings.threads, &changed);
  const std::vector<PixelRect> grid = tileGrid(settings);
  std::vector<PixelRect> tiles(grid.size());
  const int w = settings.widthPx;
  const double dt = prepare(settings).stepMm;  // the sample spacing renderTiles uses
  const detail::View view(camera, w, settings.heightPx);
  bool all = false;
  for (const ChangedBox& box : changed) {
    if (!markChangedPixels(box, view, dt, settings.tilePx, tiles)) {
      all = true;
      break;
    }
  }
  if (all) {
    tiles = grid;
  }
  stats_.incremental = true;
  renderTiles(camera, settings, overlays, tiles, all ? nullptr : &dirty_);
  composeOutput(camera, settings, overlays, &tiles);
  for (const PixelRect& r : tiles) {  // dirty_ is all zero between frames
    for (int y = r.y0; y < r.y1; ++y) {
      std::fill_n(
          dirty_.begin() + std::ptrdiff_t(std::size_t(y) * std::size_t(w) + std::size_t(r.x0)),
          r.x1 - r.x0, std::uint8_t{0});
    }
  }
  return out_;
}

const detail::MarchTables& VolumeRenderer::prepare(const RenderSettings& s) {
  // The tables depend on the transfer function and the settings only (the grid and tissues
  // are the renderer's): kept while those stay the same.
  if (prepared_ && preparedTf_ && *preparedTf_ == tf_ && preparedSettings_ &&
      *preparedSettings_ == s) {
    return *prepared_;
  }
  const Grid& g = state_.grid();
  auto pp = std::make_shared<detail::MarchTables>();
  detail::MarchTables& pr = *pp;
  pr.w2i = g.worldToIndexMatrix();
  pr.origin = g.originMm;
  pr.gradToWorld = glm::mat3(glm::transpose(pr.w2i));
  pr.stepMm = s.stepVoxels * g.minSpacingMm();
  pr.perStepMm = 1.0 / pr.stepMm;
  pr.opacity = opacityTable(tf_, s.stepVoxels);
  pr.color = colorTable(tf_);
  pr.spec = specularTable(s.phong);
  pr.mixWeight = gradientMixWeights(state_.tissues(), s.gradientMixLengthMm);
  prepared_ = std::move(pp);
  preparedTf_ = tf_;
  preparedSettings_ = s;
  return *prepared_;
}

void VolumeRenderer::composeOutput(const Camera& camera, const RenderSettings& s, const Overlays& o,
                                   const std::vector<PixelRect>* tileRects) {
  const int w = s.widthPx;
  const int h = s.heightPx;
  // A pixel before the tool: the volume image, or the outline colour on the edge of the
  // screen region whose rays crossed ablated voxels.
  const auto base = [&](int x, int y) {
    const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
    if (o.ablationOutline && ablatedMask_[i] != 0) {
      const bool edge = x == 0 || y == 0 || x == w - 1 || y == h - 1 || ablatedMask_[i - 1] == 0 ||
                        ablatedMask_[i + 1] == 0 || ablatedMask_[i - std::size_t(w)] == 0 ||
                        ablatedMask_[i + std::size_t(w)] == 0;
      if (edge) {
        return glm::vec4(o.outlineColor, 1.0F);
      }
    }
    return raw_.pixels[i];
  };
  const bool incremental = tileRects != nullptr && composedValid_ && out_.width == w &&
                           out_.height == h && composedOutline_ == o.ablationOutline &&
                           composedOutlineColor_ == o.outlineColor;
  if (incremental) {
    // Only re-rendered pixels changed in raw_ and the mask; the outline of a pixel reads its
    // four neighbours, so a pixel around each rectangle is composed again too. Then the last
    // frame's tool pixels go back to what lies under them before the tool is drawn anew.
    for (const PixelRect& r : *tileRects) {
      if (r.empty()) {
        continue;
      }
      const int xa = std::max(0, r.x0 - 1), xb = std::min(w, r.x1 + 1);
      const int ya = std::max(0, r.y0 - 1), yb = std::min(h, r.y1 + 1);
      for (int y = ya; y < yb; ++y) {
        for (int x = xa; x < xb; ++x) {
          out_.pixels[std::size_t(y) * std::size_t(w) + std::size_t(x)] = base(x, y);
        }
      }
    }
    for (std::uint32_t i : toolPixels_) {
      out_.pixels[i] = base(int(i % std::uint32_t(w)), int(i / std::uint32_t(w)));
    }
  } else {
    out_ = raw_;
    if (o.ablationOutline) {
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const std::size_t i = std::size_t(y) * std::size_t(w) + std::size_t(x);
          if (ablatedMask_[i] != 0) {
            out_.pixels[i] = base(x, y);
          }
        }
      }
    }
  }
  composedValid_ = true;
  composedOutline_ = o.ablationOutline;
  composedOutlineColor_ = o.outlineColor;
  toolPixels_.clear();
  if (o.tool) {
    const detail::View view(camera, w, h);
    const glm::dvec3 tip = o.tool->tipMm;
    const glm::dvec3 dir = glm::normalize(o.tool->direction());
    // Walks a world segment in half-pixel steps; hidden parts are drawn faint unless `always`.
    const auto segment = [&](const glm::dvec3& a, const glm::dvec3& b, const glm::vec3& color,
                             bool always) {
      double ax = 0, ay = 0, ad = 0, bx = 0, by = 0, bd = 0;
      const bool va = view.project(a, ax, ay, ad);
      const bool vb = view.project(b, bx, by, bd);
      if (!va || !vb) {
        return;
      }
      const int steps = std::clamp(int(2.0 * std::hypot(bx - ax, by - ay)) + 1, 1, 1 << 16);
      for (int i = 0; i <= steps; ++i) {
        const double f = double(i) / double(steps);
        double x = 0, y = 0, dist = 0;
        if (!view.project(a + (b - a) * f, x, y, dist)) {
          continue;
        }
        const int ix = int(std::lround(x));
        const int iy = int(std::lround(y));
        if (ix < 0 || iy < 0 || ix >= w || iy >= h) {
          continue;
        }
        const std::size_t pi = std::size_t(iy) * std::size_t(w) + std::size_t(ix);
        toolPixels_.push_back(std::uint32_t(pi));
        const bool hidden = !always && depth_[pi] >= 0.0F && double(depth_[pi]) < dist;
        glm::vec4& px = out_.pixels[pi];
        const float k = hidden ? 0.35F : 1.0F;
        px = glm::vec4(glm::vec3(px) * (1.0F - k) + color * k, 1.0F);
      }
    };
    segment(tip - dir * o.shaftLengthMm, tip, o.toolColor, false);
    if (o.activeTipMm > 0.0) {  // the focus of the picture: drawn over what lies in front
      segment(tip - dir * o.activeTipMm, tip, o.activeTipColor, true);
    }
    if (o.beamLengthMm > 0.0) {
      segment(tip, tip + dir * o.beamLengthMm, o.beamColor, false);
    }
  }
}

}  // namespace ablate::render
