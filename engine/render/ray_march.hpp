#pragma once
// One ray of VolumeRenderer's lock-step march (render.hpp has the model): sampling,
// classification, shading and compositing as named functions. All are inline: the tile loop
// (ray_march.cpp) is compiled into one body for the portable and the AVX2+FMA code.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <optional>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include "ablate/classification.hpp"
#include "ablate/ray_box.hpp"
#include "ablate/render.hpp"
#include "brick_walker.hpp"
#include "lanes.hpp"

namespace ablate::render::detail {

// Everything a frame's ray march reads besides the volumes, built once per frame.
struct MarchTables {
  OpacityTable opacity;
  ColorTable color{};
  SpecularTable spec{};
  MixWeights mixWeight{};
  glm::dmat3 w2i{1.0};
  glm::dvec3 origin{0.0};
  glm::mat3 gradToWorld{1.0F};  // index-space gradient -> world-space gradient
  double stepMm = 1.0;
  double perStepMm = 1.0;  // 1 / stepMm, where a rounded sample index is only a bound
};

// The volumes a ray reads: derived bytes padded by one voxel (strides px, pxy), V_O and the
// classes unpadded (nx, nxy), the brick maxima for empty-space skipping.
struct MarchVolume {
  const std::uint8_t* density = nullptr;
  const std::uint8_t* fill = nullptr;
  const std::int16_t* hu = nullptr;
  const std::uint8_t* cls = nullptr;
  const std::uint8_t* brickMax = nullptr;
  const std::uint8_t* brickAblated = nullptr;
  std::ptrdiff_t px = 0, pxy = 0;
  std::ptrdiff_t nx = 0, nxy = 0;
  glm::ivec3 n{0};
  glm::ivec3 bricks{0};
  glm::dvec3 boxHi{0.0};  // sample positions stay in [0, boxHi], the +1 corner inside
  // With a cut-away: an index box holding every position whose nearest voxel is tumour or
  // ablated (a focus sample draws nothing outside it); empty (lo > hi): there is none.
  glm::dvec3 focusLo{1.0};
  glm::dvec3 focusHi{0.0};
  // With a cut-away and a focus box: per voxel of the index box [codeLo, codeLo + codeDim)
  // (x fastest, within the grid), its FocusVoxel as encodeFocus writes it; the box holds the
  // nearest voxels of the focus box's positions in the grid and a border of voxels that are
  // neither tumour nor zone.
  const std::uint8_t* focusCode = nullptr;
  glm::ivec3 codeLo{0};
  glm::ivec3 codeDim{0};
  std::int32_t codeSentinel = 0;  // the entry after the box's voxels: kFocusSentinel
  // The focus run's fixed point (marchFocusRun): fraction bits, and the samples after which
  // it restarts from the exact position.
  int codeFrac = 20;
  std::int64_t codeSegment = 1024;
};

// What a ray march reads: the volumes, the tables, the settings and the in-march overlays.
struct FocusLook;
struct March {
  const MarchVolume& vol;
  const MarchTables& tab;
  const RenderSettings& s;
  const Overlays& o;
  const FocusLook* focus = nullptr;  // with a cut-away: what each focus code draws (256)
};

// A ray in index space with its clip [t0, t1] (mm of travel) and its headlight.
struct Ray {
  glm::dvec3 origin;
  glm::dvec3 dir;  // index units per mm
  double t0 = 0.0, t1 = 0.0;
  glm::vec3 lightDir{0.0F};  // towards the eye
  double tCut = -1.0;        // samples at t <= tCut are inside the cut-away (cutaway.hpp)
  double jitter = 0.0;       // sample k lies at t = (k + jitter) · step
};

// The front-to-back compositing state of a ray.
struct RayState {
  glm::vec3 C{0.0F};
  float A = 0.0F;
  float depth = -1.0F;  // ray mm where A first reached 0.5
  glm::vec3 normal{0.0F};
  bool crossedAblated = false;
};

// A sample's cell: the voxel below the position, the fractions within it and the trilinear
// density. Lanes are the four x-lines of the cell, (y, z) = (0,0) (1,0) (0,1) (1,1); each
// line's word holds its voxels at x − 1, x, x + 1, x + 2. Interpolating along x first and then
// over the lanes with wYZ is trilinear interpolation.
struct Cell {
  int ix = 0, iy = 0, iz = 0;
  float fx = 0.0F, fy = 0.0F, fz = 0.0F;
  std::ptrdiff_t q = 0;  // padded index of voxel (ix, iy, iz)
  F4 wYZ{};
  I4 core{};
  F4 c0{}, c1{}, lineW{};               // x and x + 1 of each line, and the value on each x-line
  float density = 0.0F;                 // bytes
  int nearX = 0, nearY = 0, nearZ = 0;  // the voxel nearest to the position
};

// The sample's cell and the voxel nearest to it (all a focus sample in a cut-away reads).
inline Cell locate(const glm::dvec3& pc) {
  Cell c;
  c.ix = int(pc.x);
  c.iy = int(pc.y);
  c.iz = int(pc.z);
  c.fx = float(pc.x - c.ix);
  c.fy = float(pc.y - c.iy);
  c.fz = float(pc.z - c.iz);
  c.nearX = c.ix + (c.fx >= 0.5F ? 1 : 0);
  c.nearY = c.iy + (c.fy >= 0.5F ? 1 : 0);
  c.nearZ = c.iz + (c.fz >= 0.5F ? 1 : 0);
  return c;
}

// Sampling: trilinear density at pc (index space, inside the box).
inline Cell sampleDensity(const MarchVolume& v, const glm::dvec3& pc) {
  Cell c = locate(pc);
  const float fx = c.fx, fy = c.fy, fz = c.fz;
  c.q = (c.ix + 1) + v.px * (c.iy + 1) + v.pxy * (c.iz + 1);
  const std::uint8_t* d0 = v.density + c.q;
  c.wYZ = F4{(1 - fy) * (1 - fz), fy * (1 - fz), (1 - fy) * fz, fy * fz};
  c.core = words(d0 - 1, d0 - 1 + v.px, d0 - 1 + v.pxy, d0 - 1 + v.px + v.pxy);
  c.c0 = byteLane(c.core, 1);
  c.c1 = byteLane(c.core, 2);
  c.lineW = (1 - fx) * c.c0 + fx * c.c1;
  c.density = hsum(c.lineW * c.wYZ);
  return c;
}

// V_O in the same cell: its x-line pairs (x, x + 1) and the trilinear HU.
struct HuCell {
  const std::int16_t* h0 = nullptr;
  I4 pairs{};
  float hu = 0.0F;
};
inline HuCell sampleHu(const MarchVolume& v, const Cell& c) {
  HuCell h;
  h.h0 = v.hu + (c.ix + v.nx * c.iy + v.nxy * c.iz);
  h.pairs = words(h.h0, h.h0 + v.nx, h.h0 + v.nxy, h.h0 + v.nx + v.nxy);
  h.hu = hsum(((1 - c.fx) * shortLane(h.pairs, 0) + c.fx * shortLane(h.pairs, 1)) * c.wYZ);
  return h;
}

// Classification: the sample's opacity and its colour (post-classified HU, tumour tint).
inline float classifyAlpha(const MarchTables& t, const Cell& c) {
  return t.opacity.alpha[std::size_t(opacityIndex(c.density))];
}
inline glm::vec3 classifyColor(const March& m, const HuCell& h, std::uint8_t cNear) {
  glm::vec3 col = m.tab.color[std::size_t(colorIndex(h.hu))];
  if (m.o.tumourClass >= 0 && cNear == m.o.tumourClass) {
    col += (m.o.tumourTint - col) * m.o.tumourTintStrength;
  }
  return col;
}

// Charring: darkens towards the threshold by the fill interpolated over the tissue corners
// only (air beside a heated surface must not dilute it).
inline void applyCharring(const March& m, const Cell& c, glm::vec3& col) {
  const std::ptrdiff_t px = m.vol.px, pxy = m.vol.pxy;
  const float fx = c.fx;
  const std::uint8_t* f0 = m.vol.fill + c.q;
  const std::array<std::ptrdiff_t, 8> off = {0,   1,       px,       px + 1,
                                             pxy, pxy + 1, pxy + px, pxy + px + 1};
  const std::array<float, 8> w = {(1 - fx) * c.wYZ[0], fx * c.wYZ[0],       (1 - fx) * c.wYZ[1],
                                  fx * c.wYZ[1],       (1 - fx) * c.wYZ[2], fx * c.wYZ[2],
                                  (1 - fx) * c.wYZ[3], fx * c.wYZ[3]};
  float fsum = 0.0F, wsum = 0.0F;
  for (int k = 0; k < 8; ++k) {
    const std::uint8_t b8 = f0[off[std::size_t(k)]];
    if (b8 == 0) {
      continue;
    }
    fsum += w[std::size_t(k)] * float(b8 == 255 ? 253 : b8 - 1);
    wsum += w[std::size_t(k)];
  }
  if (wsum > 0.0F) {
    const float fl = fsum / (wsum * 253.0F);
    const float dark =
        std::clamp((fl - m.s.charStartFill) / (1.0F - m.s.charStartFill), 0.0F, 1.0F);
    col *= 1.0F - m.s.charDarkness * dark;
  }
}

// Shading input: central differences per corner, weighted like the value (the gradient of
// the trilinearly interpolated central-difference field). Per x-line, the interpolated
// x-difference is (1 − fx)(v[x+1] − v[x−1]) + fx(v[x+2] − v[x]); the y- and z-differences come
// from the values of the x-lines beside the cell's (lanes y = −1, 2 and z = −1, 2), in the
// same lane order as wYZ.
inline glm::vec3 densityGradient(const MarchVolume& v, const Cell& c) {
  const std::ptrdiff_t px = v.px, pxy = v.pxy;
  const float fx = c.fx;
  const std::uint8_t* d0 = v.density + c.q;
  const I4 ys = words(d0 - 1 - px, d0 - 1 + 2 * px, d0 - 1 - px + pxy,
                      d0 - 1 + 2 * px + pxy);  // (−1,0) (2,0) (−1,1) (2,1)
  const I4 zs = words(d0 - 1 - pxy, d0 - 1 + px - pxy, d0 - 1 + 2 * pxy,
                      d0 - 1 + px + 2 * pxy);  // (0,−1) (1,−1) (0,2) (1,2)
  const F4 lineDx = (1 - fx) * (c.c1 - byteLane(c.core, 0)) + fx * (byteLane(c.core, 3) - c.c0);
  const F4 ysW = (1 - fx) * byteLane(ys, 1) + fx * byteLane(ys, 2);
  const F4 zsW = (1 - fx) * byteLane(zs, 1) + fx * byteLane(zs, 2);
  const F4 gs = lineGradient(c.lineW, lineDx, ysW, zsW, c.wYZ);
  return {gs[0], gs[1], gs[2]};
}

// Gradient of V_O (central differences per corner, trilinearly weighted) in density units:
// 1000 HU count as the full density range. Neighbours are clamped to the grid.
inline glm::vec3 huGradientClamped(const MarchVolume& v, const Cell& c) {
  const glm::ivec3 n = v.n;
  const auto at = [&](int i, int j, int k) {
    i = std::clamp(i, 0, n.x - 1);
    j = std::clamp(j, 0, n.y - 1);
    k = std::clamp(k, 0, n.z - 1);
    return float(v.hu[std::size_t(i) +
                      std::size_t(n.x) * (std::size_t(j) + std::size_t(n.y) * std::size_t(k))]);
  };
  glm::vec3 g(0.0F);
  for (int e = 0; e < 8; ++e) {
    const int dx = e & 1, dy = (e >> 1) & 1, dz = (e >> 2) & 1;
    const float w = (dx != 0 ? c.fx : 1.0F - c.fx) * (dy != 0 ? c.fy : 1.0F - c.fy) *
                    (dz != 0 ? c.fz : 1.0F - c.fz);
    const int i = c.ix + dx, j = c.iy + dy, k = c.iz + dz;
    g += w * glm::vec3(at(i + 1, j, k) - at(i - 1, j, k), at(i, j + 1, k) - at(i, j - 1, k),
                       at(i, j, k + 1) - at(i, j, k - 1));
  }
  return g * (255.0F / 1000.0F);
}

// The same gradient of V_O, away from the border from the x-lines as pairs of int16
// (x − 1, x) and (x + 1, x + 2) beside the pair (x, x + 1) the colour read.
inline glm::vec3 huGradient(const MarchVolume& v, const Cell& c, const HuCell& h) {
  if (!(c.ix >= 1 && c.iy >= 1 && c.iz >= 1 && c.ix + 2 < v.n.x && c.iy + 2 < v.n.y &&
        c.iz + 2 < v.n.z)) {
    return huGradientClamped(v, c);
  }
  const std::ptrdiff_t nx = v.nx, nxy = v.nxy;
  const float fx = c.fx;
  const std::int16_t* h0 = h.h0;
  const I4 hl = words(h0 - 1, h0 - 1 + nx, h0 - 1 + nxy, h0 - 1 + nx + nxy);
  const I4 hr = words(h0 + 1, h0 + 1 + nx, h0 + 1 + nxy, h0 + 1 + nx + nxy);
  const I4 hy = words(h0 - nx, h0 + 2 * nx, h0 - nx + nxy, h0 + 2 * nx + nxy);
  const I4 hz = words(h0 - nxy, h0 + nx - nxy, h0 + 2 * nxy, h0 + nx + 2 * nxy);
  const F4 hx0 = shortLane(h.pairs, 0), hx1 = shortLane(h.pairs, 1);
  const F4 hDx = (1 - fx) * (hx1 - shortLane(hl, 0)) + fx * (shortLane(hr, 1) - hx0);
  const F4 hg = lineGradient((1 - fx) * hx0 + fx * hx1, hDx,
                             (1 - fx) * shortLane(hy, 0) + fx * shortLane(hy, 1),
                             (1 - fx) * shortLane(hz, 0) + fx * shortLane(hz, 1), c.wYZ);
  return glm::vec3(hg[0], hg[1], hg[2]) * (255.0F / 1000.0F);
}

// Phong with a headlight on the world-space gradient gw of inverse length inv.
inline void phongLit(const March& m, const glm::vec3& gw, float inv, const glm::vec3& lightDir,
                     glm::vec3& col) {
  const float ndl = std::min(std::abs(glm::dot(gw, lightDir)) * inv, 1.0F);
  const float spec = m.tab.spec[std::size_t(specularIndex(ndl))];
  col = col * (m.s.phong.ambient + m.s.phong.diffuse * ndl) + glm::vec3(spec);
}

// Shading: Phong with a headlight on the world-space gradient gw (the normal's sign does not
// matter: |n·l|). Returns the outward unit normal, or nothing where the gradient vanishes.
inline std::optional<glm::vec3> shadePhong(const March& m, const glm::vec3& gw,
                                           const glm::vec3& lightDir, glm::vec3& col) {
  const float glen = glm::length(gw);
  if (!(glen > 1e-3F)) {
    return std::nullopt;
  }
  const float inv = 1.0F / glen;
  phongLit(m, gw, inv, lightDir, col);
  return -gw * inv;  // density rises inwards: the normal points out
}

// Compositing, front to back; true when the ray is opaque enough to stop. The surface normal
// and depth are those of the sample that takes A to 0.5.
inline bool composite(const March& m, RayState& r, float alpha, const glm::vec3& col,
                      const std::optional<glm::vec3>& normal, double tk) {
  if (normal && r.depth < 0.0F && r.A + (1.0F - r.A) * alpha >= 0.5F) {
    r.normal = *normal;
  }
  r.C += (1.0F - r.A) * alpha * col;
  r.A += (1.0F - r.A) * alpha;
  if (r.depth < 0.0F && r.A >= 0.5F) {
    r.depth = float(tk);
  }
  return r.A >= m.s.earlyTerminationAlpha;
}

// Focus and context (render.hpp's Cutaway): a sample inside the cut is classified by its
// nearest voxel: viable tumour solid, ablated tumour and the ablated zone translucent (denser
// where a face neighbour leaves the voxel's set: the tumour's surface, the zone's shell),
// anything else removed. The shading gradient is the central difference of the set's
// indicator, which rises inwards like the density.
struct FocusVoxel {
  bool tumour = false;
  bool zone = false;
  bool boundary = false;  // a face neighbour lies outside the voxel's set (tumour, else zone)
  glm::vec3 gi{0.0F};     // the set indicator's central difference, each axis −1, 0 or 1
};

// The focus class of voxel (x, y, z). The derived fill bytes carry a zero ring, so a zone
// neighbour needs no clamp; tumour neighbours are clamped to the grid.
inline FocusVoxel focusVoxel(const MarchVolume& v, int tumourClass, int x, int y, int z) {
  const auto tumourAt = [&](int i, int j, int k) {
    i = std::clamp(i, 0, v.n.x - 1);
    j = std::clamp(j, 0, v.n.y - 1);
    k = std::clamp(k, 0, v.n.z - 1);
    return v.cls[i + v.nx * j + v.nxy * k] == tumourClass ? 1.0F : 0.0F;
  };
  const std::uint8_t* f = v.fill + ((x + 1) + v.px * (y + 1) + v.pxy * (z + 1));
  const auto zoneAt = [&](std::ptrdiff_t d) { return f[d] == 255 ? 1.0F : 0.0F; };
  FocusVoxel fv;
  fv.tumour = tumourClass >= 0 && tumourAt(x, y, z) > 0.0F;
  fv.zone = zoneAt(0) > 0.0F;
  if (!fv.tumour && !fv.zone) {
    return fv;
  }
  const std::array<float, 6> nb =
      fv.tumour ? std::array<float, 6>{tumourAt(x - 1, y, z), tumourAt(x + 1, y, z),
                                       tumourAt(x, y - 1, z), tumourAt(x, y + 1, z),
                                       tumourAt(x, y, z - 1), tumourAt(x, y, z + 1)}
                : std::array<float, 6>{zoneAt(-1),   zoneAt(1),      zoneAt(-v.px),
                                       zoneAt(v.px), zoneAt(-v.pxy), zoneAt(v.pxy)};
  fv.boundary = std::min({nb[0], nb[1], nb[2], nb[3], nb[4], nb[5]}) == 0.0F;
  fv.gi = glm::vec3(nb[1] - nb[0], nb[3] - nb[2], nb[5] - nb[4]);
  return fv;
}

// A FocusVoxel in one byte (VolumeRenderer's focus codes): bit 0 tumour, bit 1 zone, bit 2
// boundary, bits 3..7 the gradient as (gx + 1) + 3 (gy + 1) + 9 (gz + 1). 0: neither tumour
// nor zone, nothing to draw.
// A code no voxel has (encodeFocus writes at most 7 + 8 · 26): "classify exactly".
constexpr std::uint8_t kFocusSentinel = 255;
inline std::uint8_t encodeFocus(const FocusVoxel& f) {
  if (!f.tumour && !f.zone) {
    return 0;
  }
  const int g = int(f.gi.x + 1.0F) + 3 * int(f.gi.y + 1.0F) + 9 * int(f.gi.z + 1.0F);
  return std::uint8_t((f.tumour ? 1 : 0) | (f.zone ? 2 : 0) | (f.boundary ? 4 : 0) | (g << 3));
}
inline FocusVoxel decodeFocus(std::uint8_t code) {
  FocusVoxel f;
  f.tumour = (code & 1U) != 0;
  f.zone = (code & 2U) != 0;
  f.boundary = (code & 4U) != 0;
  const int g = code >> 3U;
  const int gx = g % 3 - 1, gy = (g / 3) % 3 - 1, gz = g / 9 - 1;
  f.gi = glm::vec3(float(gx), float(gy), float(gz));
  return f;
}

// What a focus code draws, made once a frame (focusLooks): opacity, colour and the shading
// gradient with its inverse length, so every ray and both compilations of the march shade a
// focus voxel from the same numbers.
struct FocusLook {
  float alpha = 0.0F;
  glm::vec3 color{0.0F};
  bool shaded = false;  // the gradient does not vanish
  glm::vec3 gw{0.0F};   // world-space gradient
  float inv = 0.0F;     // 1 / |gw|
};

// The looks of all 256 codes for a frame's cut-away and tables.
inline std::array<FocusLook, 256> focusLooks(const Cutaway& cut, const MarchTables& tab) {
  std::array<FocusLook, 256> looks{};
  for (int code = 1; code < 256; ++code) {
    const FocusVoxel f = decodeFocus(std::uint8_t(code));
    if (!f.tumour && !f.zone) {
      continue;
    }
    FocusLook& l = looks[std::size_t(code)];
    l.alpha =
        f.tumour && !f.zone ? cut.tumourAlpha : (f.boundary ? cut.zoneShellAlpha : cut.zoneAlpha);
    l.color = !f.tumour ? cut.zoneColor : (f.zone ? cut.ablatedTumourColor : cut.tumourColor);
    l.gw = tab.gradToWorld * f.gi;
    const float glen = glm::length(l.gw);
    l.shaded = glen > 1e-3F;
    l.inv = l.shaded ? 1.0F / glen : 0.0F;
  }
  return looks;
}

// Draws a focus sample of code `code` (tumour or zone) at ray mm tk, as shadePhong shades.
inline bool drawFocus(const March& m, const Ray& ray, std::uint8_t code, double tk, RayState& r) {
  const FocusLook& l = m.focus[code];
  glm::vec3 col = l.color;
  std::optional<glm::vec3> normal;
  if (m.s.shading && l.shaded) {
    phongLit(m, l.gw, l.inv, ray.lightDir, col);
    normal = -l.gw * l.inv;
  }
  return composite(m, r, l.alpha, col, normal, tk);
}

// A focus sample classified from the volumes (the every-sample march).
inline bool focusSample(const March& m, const Ray& ray, const Cell& c, double tk, RayState& r) {
  const std::uint8_t code =
      encodeFocus(focusVoxel(m.vol, m.o.tumourClass, c.nearX, c.nearY, c.nearZ));
  if (code == 0) {
    return false;
  }
  return drawFocus(m, ray, code, tk, r);
}

// One sample at t = (k + jitter)·dt (the same positions with or without skipping): sampling,
// classification, shading, compositing. True when the ray is opaque enough to stop.
inline bool sampleAt(const March& m, const Ray& ray, std::int64_t k, RayState& r,
                     std::uint64_t& samples) {
  const double tk = (double(k) + ray.jitter) * m.tab.stepMm;
  const glm::dvec3 pc = glm::clamp(ray.origin + tk * ray.dir, glm::dvec3(0.0), m.vol.boxHi);
  ++samples;
  const bool inCut = tk <= ray.tCut;
  const Cell c = inCut ? locate(pc) : sampleDensity(m.vol, pc);
  const MarchVolume& v = m.vol;
  if (m.o.ablationOutline &&
      v.fill[(c.nearX + 1) + v.px * (c.nearY + 1) + v.pxy * (c.nearZ + 1)] == 255) {
    r.crossedAblated = true;
  }
  if (inCut) {
    return focusSample(m, ray, c, tk, r);
  }
  const float alpha = classifyAlpha(m.tab, c);
  if (alpha <= 0.0F) {
    return false;
  }
  const HuCell h = sampleHu(v, c);
  const std::uint8_t cNear = v.cls[c.nearX + v.nx * c.nearY + v.nxy * c.nearZ];
  glm::vec3 col = classifyColor(m, h, cNear);
  if (m.s.charring) {
    applyCharring(m, c, col);
  }
  std::optional<glm::vec3> normal;
  if (m.s.shading) {
    glm::vec3 gi = densityGradient(v, c);
    if (m.s.gradientMix) {
      const float wo = m.tab.mixWeight[cNear];
      if (wo > 0.0F) {
        gi = (1.0F - wo) * gi + wo * huGradient(v, c, h);
      }
    }
    normal = shadePhong(m, m.tab.gradToWorld * gi, ray.lightDir, col);
  }
  return composite(m, r, alpha, col, normal, tk);
}

// Whether a brick's samples outside the cut can change a ray: it has opacity or (with the
// outline) an ablated voxel.
inline bool contextVisible(const March& m, std::size_t brick) {
  return m.tab.opacity.brickVisible[m.vol.brickMax[brick]] != 0 ||
         (m.o.ablationOutline && m.vol.brickAblated[brick] != 0);
}

// The samples of a brick segment from k on, all of them (visible) or none; leaves k at the
// first sample behind the segment, or, returning true, where the ray turned opaque.
inline bool marchSegment(const March& m, const Ray& ray, const BrickSegment& seg, bool visible,
                         std::int64_t& k, std::int64_t kEnd, RayState& r, std::uint64_t& samples) {
  const double dt = m.tab.stepMm;
  const double j = ray.jitter;
  if (visible) {
    for (; k <= kEnd && (double(k) + j) * dt < seg.tExit; ++k) {
      if (sampleAt(m, ray, k, r, samples)) {
        return true;
      }
    }
  } else {
    while (k <= kEnd && (double(k) + j) * dt < seg.tExit) {
      k = std::max(k + 1, std::int64_t(seg.tExit / dt - j));
    }
  }
  return false;
}

// Eight int32 lanes (two SSE2 registers, or one AVX2 register), for the focus classification.
using I8 = std::int32_t __attribute__((vector_size(32)));

// The focus code of voxel (x, y, z), a voxel outside the code box counting as its nearest
// border voxel (the box's border holds no focus voxel but at the grid's faces, where the
// sample positions are clamped as the box is).
inline std::uint8_t focusCodeAt(const MarchVolume& v, int x, int y, int z) {
  const int rx = std::clamp(x - v.codeLo.x, 0, v.codeDim.x - 1);
  const int ry = std::clamp(y - v.codeLo.y, 0, v.codeDim.y - 1);
  const int rz = std::clamp(z - v.codeLo.z, 0, v.codeDim.z - 1);
  return v.focusCode[std::size_t(rx) +
                     std::size_t(v.codeDim.x) *
                         (std::size_t(ry) + std::size_t(v.codeDim.y) * std::size_t(rz))];
}

// A sample inside the cut at ray mm tk whose nearest voxel has code `code`, as sampleAt
// counts, marks and draws it.
inline bool focusSampleOfCode(const March& m, const Ray& ray, std::uint8_t code, double tk,
                              RayState& r, std::uint64_t& samples) {
  ++samples;
  if (code == 0) {
    return false;
  }
  if (m.o.ablationOutline && (code & 2U) != 0) {
    r.crossedAblated = true;
  }
  return drawFocus(m, ray, code, tk, r);
}

// Sample k inside the cut, classified by the focus codes: the same position, nearest voxel
// and draw as sampleAt's.
inline bool focusSampleCoded(const March& m, const Ray& ray, std::int64_t k, RayState& r,
                             std::uint64_t& samples) {
  const double tk = (double(k) + ray.jitter) * m.tab.stepMm;
  const glm::dvec3 pc = glm::clamp(ray.origin + tk * ray.dir, glm::dvec3(0.0), m.vol.boxHi);
  const Cell c = locate(pc);
  return focusSampleOfCode(m, ray, focusCodeAt(m.vol, c.nearX, c.nearY, c.nearZ), tk, r,
                           samples);
}

// The samples [kA, kB] of a ray inside the cut, eight at a time: their positions, relative to
// the code box and offset by half a voxel (so that the nearest voxel is the floor), step
// along the ray in fixed point with `frac` fraction bits from kA's. The fixed-point position
// of sample kA + i is off by at most i + 1 units (truncation of the start and of each step),
// so a lane whose fraction lies within `margin` units of a whole voxel on some axis, where
// sampleAt's nearest voxel could differ, reads the code box's sentinel and is classified
// again exactly (focusSampleCoded); every other lane reads the code of sampleAt's nearest
// voxel (the samples of the clipped ray lie in the grid's box of voxel centres, but for
// rounding, so sampleAt's clamp does not move their nearest voxel). Returns true, with k at
// the sample, where the ray turned opaque.
inline bool marchFocusRun(const March& m, const Ray& ray, std::int64_t kA, std::int64_t kB,
                          int frac, std::int32_t margin, std::int64_t& k, RayState& r,
                          std::uint64_t& samples) {
  const MarchVolume& v = m.vol;
  const double dt = m.tab.stepMm;
  const double scale = double(std::int64_t(1) << frac);
  const std::int32_t fracMask = (std::int32_t(1) << frac) - 1;
  const I8 lane = {0, 1, 2, 3, 4, 5, 6, 7};
  const double t0 = (double(kA) + ray.jitter) * dt;
  // One variable an axis (an array indexed by the axis stays in memory).
  const auto start = [&](int a) {
    // Offset by the margin too: a fraction within the margin of a whole voxel is then one
    // below 2 · margin.
    const double p0 = ray.origin[a] + t0 * ray.dir[a] + 0.5 - double(v.codeLo[a]);
    const auto step = std::int32_t(dt * ray.dir[a] * scale);
    return std::pair{std::int32_t(p0 * scale) + margin + lane * step, I8{} + 8 * step};
  };
  auto [px, sx] = start(0);
  auto [py, sy] = start(1);
  auto [pz, sz] = start(2);
  const I8 mask = I8{} + fracMask;
  const I8 twoMargin = I8{} + 2 * margin;
  const I8 dimX = I8{} + v.codeDim.x;
  const I8 dimY = I8{} + v.codeDim.y;
  const I8 last = I8{} + v.codeSentinel;
  for (std::int64_t kg = kA; kg <= kB; kg += 8) {
    const I8 border =
        ((px & mask) < twoMargin) | ((py & mask) < twoMargin) | ((pz & mask) < twoMargin);
    // The floor (an arithmetic shift) of each position: the nearest voxel.
    I8 idx =
        ((px - margin) >> frac) + dimX * (((py - margin) >> frac) + dimY * ((pz - margin) >> frac));
    px += sx;
    py += sy;
    pz += sz;
    idx = (idx & ~border) | (last & border);
    idx &= ~(idx < 0);  // lanes past kB (ignored) may leave the box: keep their reads inside
    const I8 over = idx > last;
    idx = (idx & ~over) | (last & over);
    std::array<std::int32_t, 8> at{};
    std::memcpy(at.data(), &idx, sizeof(at));
    const std::uint8_t* fc = v.focusCode;
    const std::uint64_t codes03 = std::uint64_t(fc[at[0]]) | std::uint64_t(fc[at[1]]) << 8U |
                                  std::uint64_t(fc[at[2]]) << 16U | std::uint64_t(fc[at[3]]) << 24U;
    const std::uint64_t codes47 = std::uint64_t(fc[at[4]]) | std::uint64_t(fc[at[5]]) << 8U |
                                  std::uint64_t(fc[at[6]]) << 16U | std::uint64_t(fc[at[7]]) << 24U;
    std::uint64_t codes = codes03 | codes47 << 32U;
    if (kB - kg < 7) {
      codes &= ~std::uint64_t(0) >> unsigned(8 * (7 - (kB - kg)));
    }
    while (codes != 0) {
      const int l = std::countr_zero(codes) / 8;
      const auto code = std::uint8_t(codes >> unsigned(8 * l));
      codes &= ~(std::uint64_t(0xFF) << unsigned(8 * l));
      const std::int64_t ks = kg + l;
      const bool opaque =
          code == kFocusSentinel
              ? focusSampleCoded(m, ray, ks, r, samples)
              : focusSampleOfCode(m, ray, code, (double(ks) + ray.jitter) * dt, r, samples);
      if (opaque) {
        k = ks;
        return true;
      }
    }
  }
  return false;
}

// The samples of a ray inside the cut, from k on (the first sample of the clipped ray). Only
// tumour and ablated voxels are drawn there, and every position whose nearest voxel is one
// lies in the focus box, so only the samples there are classified (marchFocusRun). Leaves k
// at the first sample behind the cut or, returning true, at the sample where the ray turned
// opaque.
inline bool marchFocus(const March& m, const Ray& ray, std::int64_t& k, std::int64_t kEnd,
                       RayState& r, std::uint64_t& samples) {
  const MarchVolume& v = m.vol;
  const double dt = m.tab.stepMm;
  const double j = ray.jitter;
  const auto tOf = [&](std::int64_t i) { return (double(i) + j) * dt; };
  // The first sample behind the cut's end, by sampleAt's comparison (a cut that never ends
  // within the ray holds all its samples). A product with 1/dt is off from the quotient by
  // under one sample, so the search starts one sample earlier.
  const double perDt = m.tab.perStepMm;
  std::int64_t kCut = kEnd + 1;
  if (ray.tCut < ray.t1 + dt) {
    kCut = std::max(k, std::int64_t(std::floor(ray.tCut * perDt - j)) - 1);
    while (tOf(kCut) <= ray.tCut) {
      ++kCut;
    }
  }
  if (v.focusCode != nullptr) {
    if (const std::optional<RayInterval> hit =
            clipRayToBox(ray.origin, ray.dir, v.focusLo, v.focusHi)) {
      // The samples in the box's interval. One just outside it (its t or its index rounded)
      // lies within rounding of the box's face, which is half a voxel beyond any position
      // whose nearest voxel is tumour or zone: it draws nothing.
      const std::int64_t kA = std::max(k, std::int64_t(std::ceil(hit->tEnterMm * perDt - j)));
      const std::int64_t kB =
          std::min({kEnd, kCut - 1, std::int64_t(std::floor(hit->tExitMm * perDt - j))});
      if (kA <= kB) {
        const std::int64_t segment = v.codeSegment;
        for (std::int64_t ka = kA; ka <= kB; ka += segment) {
          const std::int64_t kb = std::min(kB, ka + segment - 1);
          const auto margin = std::int32_t(kb - ka + 9);  // steps to the last lane, and one
          if (marchFocusRun(m, ray, ka, kb, v.codeFrac, margin, k, r, samples)) {
            return true;
          }
        }
      }
    }
  }
  k = std::max(k, kCut);
  return false;
}

// Marches a clipped ray; returns the index k of the last sample the result depends on (where
// the ray turned opaque, or its last one in the volume). With empty-space skipping, the
// samples inside a cut-away are marchFocus's, and behind it the samples of bricks with no
// opacity (and, with the outline, nothing ablated) are skipped: a brick's maximum covers a
// one-voxel halo, so a sample that rounding puts in a neighbouring brick is still covered.
inline std::int64_t marchRay(const March& m, const Ray& ray, RayState& r, std::uint64_t& samples) {
  const double dt = m.tab.stepMm;
  const double j = ray.jitter;
  auto k = std::int64_t(std::ceil(ray.t0 / dt - j));
  const auto kEnd = std::int64_t(std::floor(ray.t1 / dt - j));
  if (!m.s.emptySpaceSkipping) {
    for (; k <= kEnd; ++k) {
      if (sampleAt(m, ray, k, r, samples)) {
        return k;
      }
    }
    return kEnd;
  }
  double tWalk = ray.t0;
  if (ray.t0 <= ray.tCut) {
    if (marchFocus(m, ray, k, kEnd, r, samples)) {
      return k;
    }
    if (k > kEnd) {
      return kEnd;
    }
    // The first sample behind the cut, taken before the brick walk is set up: the cut's walls
    // are mostly tissue, where a ray ends on it. Were its brick one the walk skips, the sample
    // would draw nothing (its opacity is zero and, with the outline, nothing there is ablated).
    if (sampleAt(m, ray, k, r, samples)) {
      return k;
    }
    if (++k > kEnd) {
      return kEnd;
    }
    tWalk = std::max(ray.t0, (double(k) + j) * dt);
  }
  BrickWalker walker(ray.origin, ray.dir, tWalk, ray.t1 + dt, m.vol.bricks, m.vol.boxHi);
  while (k <= kEnd) {
    const std::optional<BrickSegment> seg = walker.next();
    if (!seg) {
      break;
    }
    if (marchSegment(m, ray, *seg, contextVisible(m, seg->brick), k, kEnd, r, samples)) {
      return k;
    }
  }
  return kEnd;
}

}  // namespace ablate::render::detail
