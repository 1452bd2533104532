// The lock-step ray caster. See render.hpp for the model; the comments here say why.
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include "ablate/error.hpp"
#include "ablate/render.hpp"

namespace ablate::render {
namespace {

constexpr int kBrick = 1 << AblationState::kBrickLog2;
constexpr int kBrickVoxels = kBrick * kBrick * kBrick;
constexpr int kOpacityScale = 8;  // opacity LUT entries per density byte step
constexpr int kOpacityLut = 255 * kOpacityScale + 2;
constexpr int kColorLo = -1024;
constexpr int kColorLut = 4096;
constexpr int kSpecLut = 1024;

// Four lanes, in GCC/Clang vector extensions (SSE2 on x86-64, NEON on arm64, scalar code
// elsewhere): one lane per line of voxels through a sample's cell.
using F4 = float __attribute__((vector_size(16)));
using I4 = std::int32_t __attribute__((vector_size(16)));

float hsum(F4 v) {
  return (v[0] + v[1]) + (v[2] + v[3]);
}

// The sums of three vectors' lanes, in lanes 0..2, each added as hsum adds.
F4 hsum3(F4 a, F4 b, F4 c) {
  const F4 ab =
      __builtin_shufflevector(a, b, 0, 4, 2, 6) + __builtin_shufflevector(a, b, 1, 5, 3, 7);
  const F4 cc =
      __builtin_shufflevector(c, c, 0, 2, 0, 2) + __builtin_shufflevector(c, c, 1, 3, 1, 3);
  // ab = (a0+a1, b0+b1, a2+a3, b2+b3), cc = (c0+c1, c2+c3, ..)
  return __builtin_shufflevector(ab, cc, 0, 1, 4, 4) + __builtin_shufflevector(ab, cc, 2, 3, 5, 5);
}

// Four unaligned 32-bit words, one per lane: the four bytes (or two int16) a line holds.
template <class T>
I4 words(const T* a, const T* b, const T* c, const T* d) {
  std::array<std::int32_t, 4> w{};
  std::memcpy(&w[0], a, 4);
  std::memcpy(&w[1], b, 4);
  std::memcpy(&w[2], c, 4);
  std::memcpy(&w[3], d, 4);
  return I4{w[0], w[1], w[2], w[3]};
}

// Byte t (in memory order) of each lane's word, as float.
F4 byteLane(I4 w, int t) {
  const int shift = std::endian::native == std::endian::little ? 8 * t : 8 * (3 - t);
  return __builtin_convertvector((w >> shift) & 0xFF, F4);
}

// int16 t (0 or 1, in memory order) of each lane's word, as float.
F4 shortLane(I4 w, int t) {
  const bool low = (std::endian::native == std::endian::little) == (t == 0);
  return __builtin_convertvector(low ? (w << 16) >> 16 : w >> 16, F4);
}

// The gradient (lanes x, y, z) of the trilinearly interpolated central-difference field, from
// the x-lines of a cell in wYZ's lane order, (y, z) = (0,0) (1,0) (0,1) (1,1): each core line's
// value and interpolated x-difference, and the values of the lines beside the cell, ys at
// (−1,0) (2,0) (−1,1) (2,1) and zs at (0,−1) (1,−1) (0,2) (1,2).
F4 lineGradient(F4 lineW, F4 lineDx, F4 ysW, F4 zsW, F4 wYZ) {
  // Lane (j, k) of wYZ pairs with y-line j ± 1 and z-line k ± 1 of the core; the sign turns
  // "core − outer" into "outer − core" where the outer line lies above.
  const F4 signY = {1.0F, -1.0F, 1.0F, -1.0F};
  const F4 signZ = {1.0F, 1.0F, -1.0F, -1.0F};
  const F4 swapY = __builtin_shufflevector(lineW, lineW, 1, 0, 3, 2);
  const F4 swapZ = __builtin_shufflevector(lineW, lineW, 2, 3, 0, 1);
  return hsum3(lineDx * wYZ, (swapY - ysW) * signY * wYZ, (swapZ - zsW) * signZ * wYZ);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
bool hasAvx2Fma() {
  static const bool yes = __builtin_cpu_supports("avx2") != 0 && __builtin_cpu_supports("fma") != 0;
  return yes;
}
// Calls f with everything it calls inlined and compiled for AVX2 and FMA.
template <class F, class... Args>
[[gnu::target("avx2,fma"), gnu::flatten]] void runAvx2Fma(const F& f, Args&... args) {
  f(args...);
}
#else
bool hasAvx2Fma() {
  return false;
}
template <class F, class... Args>
void runAvx2Fma(const F& f, Args&... args) {
  f(args...);
}
#endif

// The bits of an energy: equal bits, equal derived bytes (whatever the value compares as).
template <class T>
auto bitsOf(T v) {
  using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>;
  static_assert(sizeof(T) == sizeof(U));
  return std::bit_cast<U>(v);
}

// Whether n values (at most a brick's row) have the same bits; a full row as 64-bit words.
template <class T>
bool sameBits(const T* a, const T* b, int n) {
  if (n != kBrick) {
    bool same = true;
    for (int i = 0; i < n; ++i) {
      same = same && bitsOf(a[i]) == bitsOf(b[i]);
    }
    return same;
  }
  constexpr std::size_t kWords = std::size_t(kBrick) * sizeof(T) / sizeof(std::uint64_t);
  std::uint64_t diff = 0;
  for (std::size_t i = 0; i < kWords; ++i) {
    std::uint64_t x = 0, y = 0;
    std::memcpy(&x, reinterpret_cast<const unsigned char*>(a) + i * sizeof(x), sizeof(x));
    std::memcpy(&y, reinterpret_cast<const unsigned char*>(b) + i * sizeof(y), sizeof(y));
    diff |= x ^ y;
  }
  return diff == 0;
}

// A camera reduced to what ray generation needs.
struct View {
  glm::dvec3 eye, forward, right, upv;
  double halfW = 0.0, halfH = 0.0;  // tan-scaled (perspective) or mm (orthographic)
  bool ortho = false;
  int width = 0, height = 0;

  View(const Camera& c, int w, int h) : width(w), height(h) {
    eye = c.eyeMm;
    forward = glm::normalize(c.targetMm - c.eyeMm);
    right = glm::normalize(glm::cross(forward, c.up));
    upv = glm::cross(right, forward);
    ortho = c.projection == Projection::Orthographic;
    const double aspect = double(w) / double(h);
    halfH = ortho ? 0.5 * c.heightMm : std::tan(0.5 * c.fovDeg * 3.14159265358979323846 / 180.0);
    halfW = halfH * aspect;
  }
  // World-space origin and unit direction of pixel (x, y)'s ray.
  void ray(int x, int y, glm::dvec3& origin, glm::dvec3& dir) const {
    const double u = ((double(x) + 0.5) / double(width) * 2.0 - 1.0) * halfW;
    const double v = (1.0 - (double(y) + 0.5) / double(height) * 2.0) * halfH;
    if (ortho) {
      origin = eye + u * right + v * upv;
      dir = forward;
    } else {
      origin = eye;
      dir = glm::normalize(forward + u * right + v * upv);
    }
  }
  // Continuous pixel coordinates of a world point; false when it lies behind the eye.
  bool project(const glm::dvec3& p, double& px, double& py, double& distMm) const {
    const glm::dvec3 v = p - eye;
    const double z = glm::dot(v, forward);
    double u = glm::dot(v, right);
    double w = glm::dot(v, upv);
    if (ortho) {
      distMm = z;
    } else {
      if (z <= 1e-6) {
        return false;
      }
      u /= z;
      w /= z;
      distMm = glm::length(v);
    }
    px = (u / halfW + 1.0) * 0.5 * double(width) - 0.5;
    py = (1.0 - w / halfH) * 0.5 * double(height) - 0.5;
    return true;
  }
};

// Gradient of V_O (central differences per corner, trilinearly weighted) in density units:
// 1000 HU count as the full density range. Neighbours are clamped to the grid.
glm::vec3 huGradient(const std::int16_t* hu, const glm::ivec3& n, int ix, int iy, int iz, float fx,
                     float fy, float fz) {
  const auto at = [&](int i, int j, int k) {
    i = std::clamp(i, 0, n.x - 1);
    j = std::clamp(j, 0, n.y - 1);
    k = std::clamp(k, 0, n.z - 1);
    return float(hu[std::size_t(i) +
                    std::size_t(n.x) * (std::size_t(j) + std::size_t(n.y) * std::size_t(k))]);
  };
  glm::vec3 g(0.0F);
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
    const float w =
        (dx != 0 ? fx : 1.0F - fx) * (dy != 0 ? fy : 1.0F - fy) * (dz != 0 ? fz : 1.0F - fz);
    const int i = ix + dx, j = iy + dy, k = iz + dz;
    g += w * glm::vec3(at(i + 1, j, k) - at(i - 1, j, k), at(i, j + 1, k) - at(i, j - 1, k),
                       at(i, j, k + 1) - at(i, j, k - 1));
  }
  return g * (255.0F / 1000.0F);
}

}  // namespace

// Everything a frame's ray march reads, built once per frame.
struct VolumeRenderer::Prepared {
  std::array<float, kOpacityLut> alpha{};        // per-sample alpha over density·kOpacityScale
  std::array<std::uint8_t, 256> brickVisible{};  // some density <= this byte value has alpha > 0
  std::array<glm::vec3, kColorLut> color{};
  std::array<float, kSpecLut + 1> spec{};
  std::array<float, 256> mixWeight{};  // weight of V_O's gradient per tissue class
  glm::dmat3 w2i{1.0};
  glm::dvec3 origin{0.0};
  glm::mat3 gradToWorld{1.0F};  // index-space gradient -> world-space gradient
  double stepMm = 1.0;
};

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
         baseLut_.size() + snapshotSlot_.size() * sizeof(std::uint32_t) +
         snapshotF_.size() * sizeof(float) + snapshotD_.size() * sizeof(double);
}

std::vector<std::uint8_t> baselineLut(const TransferFunction& tf) {
  std::vector<std::uint8_t> lut(65536);
  for (int h = 0; h < 65536; ++h) {
    lut[std::size_t(h)] = std::uint8_t(std::lround(255.0 * tf.baseline(double(h - 32768))));
  }
  return lut;
}

VolumeRenderer::ChangedBox VolumeRenderer::updateBrick(std::uint32_t b, bool incremental,
                                                       std::uint64_t& voxelsDerived) {
  const glm::ivec3 nb = state_.brickCounts();
  const glm::ivec3 c(int(b % std::uint32_t(nb.x)),
                     int((b / std::uint32_t(nb.x)) % std::uint32_t(nb.y)),
                     int(b / (std::uint32_t(nb.x) * std::uint32_t(nb.y))));
  const glm::ivec3 lo = c * kBrick;
  const glm::ivec3 hi = glm::min(n_, lo + kBrick);  // exclusive
  const std::uint32_t slot = snapshotSlot_[b];
  const bool has = slot != kNoSnapshot;
  const std::size_t at = has ? std::size_t(slot) * std::size_t(kBrickVoxels) : 0;
  if (state_.precision() == EnergyPrecision::Float) {
    return updateBrickVoxels(lo, hi, state_.energyFloat().data(),
                             has ? snapshotF_.data() + at : nullptr, incremental && has,
                             voxelsDerived);
  }
  return updateBrickVoxels(lo, hi, state_.energyDouble().data(),
                           has ? snapshotD_.data() + at : nullptr, incremental && has,
                           voxelsDerived);
}

template <class T>
VolumeRenderer::ChangedBox VolumeRenderer::updateBrickVoxels(glm::ivec3 lo, glm::ivec3 hi,
                                                             const T* energy, T* snapshot,
                                                             bool onlyChanged,
                                                             std::uint64_t& voxelsDerived) {
  ChangedBox box;
  const std::size_t px = std::size_t(p_.x);
  const std::size_t pxy = px * std::size_t(p_.y);
  const int w = hi.x - lo.x;
  const bool binary = derivedSource_ == OpacitySource::BinaryPeel;
  const Grid& g = state_.grid();
  const std::int16_t* hu = ct_.data();
  const std::uint8_t* lut = baseLut_.data();
  std::uint8_t* den = density_.data();
  std::uint8_t* fil = fill_.data();
  std::uint64_t derived = 0;
  for (int k = lo.z; k < hi.z; ++k) {
    for (int j = lo.y; j < hi.y; ++j) {
      // One row of the brick: voxels v0.., padded bytes q0.., snapshot s.. (contiguous in x).
      const std::size_t v0 = g.linear(lo.x, j, k);
      const std::size_t q0 =
          std::size_t(lo.x + 1) + px * std::size_t(j + 1) + pxy * std::size_t(k + 1);
      T* s = snapshot == nullptr
                 ? nullptr
                 : snapshot + std::size_t(kBrick) * (std::size_t(j - lo.y) +
                                                     std::size_t(kBrick) * std::size_t(k - lo.z));
      // Energies are compared bit for bit: equal bits, equal bytes.
      if (onlyChanged && sameBits(s, energy + v0, w)) {
        continue;
      }
      for (int i = 0; i < w; ++i) {
        const std::size_t v = v0 + std::size_t(i);
        if (s != nullptr) {
          if (onlyChanged && bitsOf(s[i]) == bitsOf(energy[v])) {
            continue;
          }
          s[i] = energy[v];
        }
        ++derived;
        const std::size_t q = q0 + std::size_t(i);
        // HU + 32768 as an unsigned 16-bit index (flipping the sign bit of the int16).
        const std::uint8_t base = lut[std::uint16_t(std::uint16_t(hu[v]) ^ 0x8000U)];
        const DerivedVoxel dv = deriveVoxel(state_, v, base);
        const std::uint8_t d = binary ? (dv.fill == 255 ? 0 : base) : dv.density;
        if (((d ^ den[q]) | (dv.fill ^ fil[q])) != 0) {
          den[q] = d;
          fil[q] = dv.fill;
          const glm::ivec3 p(lo.x + i, j, k);
          box.lo = glm::min(box.lo, p);
          box.hi = glm::max(box.hi, p);
        }
      }
    }
  }
  voxelsDerived += derived;
  return box;
}

void VolumeRenderer::updateBrickMax(int bx, int by, int bz) {
  const std::size_t px = std::size_t(p_.x);
  const std::size_t pxy = px * std::size_t(p_.y);
  // The brick walk may place a sample up to a voxel outside its brick, and trilinear reads one
  // voxel further: the maximum covers voxels [8b − 1, 8b + 9] on each axis.
  const int x0 = std::max(0, bx * kBrick - 1);
  const int x1 = std::min(n_.x, (bx + 1) * kBrick + 2);
  const int y1 = std::min(n_.y, (by + 1) * kBrick + 2);
  const int z1 = std::min(n_.z, (bz + 1) * kBrick + 2);
  std::uint8_t mx = 0;
  std::uint8_t abl = 0;
  for (int k = std::max(0, bz * kBrick - 1); k < z1; ++k) {
    for (int j = std::max(0, by * kBrick - 1); j < y1; ++j) {
      const std::size_t q0 =
          std::size_t(x0 + 1) + px * std::size_t(j + 1) + pxy * std::size_t(k + 1);
      const std::uint8_t* d = density_.data() + q0;
      const std::uint8_t* f = fill_.data() + q0;
      for (int i = 0; i < x1 - x0; ++i) {
        mx = std::max(mx, d[i]);
        abl = std::max(abl, std::uint8_t(f[i] == 255 ? 1 : 0));
      }
    }
  }
  const glm::ivec3 nb = state_.brickCounts();
  const std::size_t b =
      std::size_t(bx) + std::size_t(nb.x) * (std::size_t(by) + std::size_t(nb.y) * std::size_t(bz));
  brickMax_[b] = mx;
  brickAblated_[b] = abl;
}

void VolumeRenderer::syncDerived(bool all, int threads, std::vector<ChangedBox>* changedBoxes) {
  const glm::ivec3 nb = state_.brickCounts();
  const std::vector<std::uint32_t>& bv = state_.brickVersion();
  if (!derivedValid_) {
    all = true;
    baseLut_ = baselineLut(tf_);
  }
  std::vector<std::uint32_t> changed;
  for (std::uint32_t b = 0; b < bv.size(); ++b) {
    if (all || bv[b] > seenVersion_) {
      changed.push_back(b);
    }
  }
  if (!all) {
    // Bricks changed after the first frame get an energy snapshot, filled by the full
    // derivation below; from their next change on only voxels whose energy differs are
    // re-derived. Slots are assigned before the parallel loop, which must not grow the pools.
    for (std::uint32_t b : changed) {
      if (snapshotSlot_[b] == kNoSnapshot) {
        snapshotSlot_[b] = snapshotCount_++;
      }
    }
    const std::size_t need = std::size_t(snapshotCount_) * std::size_t(kBrickVoxels);
    if (state_.precision() == EnergyPrecision::Float) {
      snapshotF_.resize(need);
    } else {
      snapshotD_.resize(need);
    }
  }
  const auto decode = [&](std::uint32_t b) {
    return glm::ivec3(int(b % std::uint32_t(nb.x)),
                      int((b / std::uint32_t(nb.x)) % std::uint32_t(nb.y)),
                      int(b / (std::uint32_t(nb.x) * std::uint32_t(nb.y))));
  };
  // A brick is incremental when its snapshot held its energy before this sync: the slot
  // existed at the last sync. New slots were given out above, so remember the old ones.
  std::vector<std::uint8_t> incremental(changed.size(), 0);
  if (!all) {
    for (std::size_t c = 0; c < changed.size(); ++c) {
      incremental[c] = snapshotSlot_[changed[c]] < snapshotFilled_ ? 1 : 0;
    }
  }
  // Bricks are disjoint, so filling them in parallel gives the same bytes as in sequence.
  // Only bricks whose bytes changed count: energy far below a byte's step changes nothing seen.
  std::vector<ChangedBox> boxes(changed.size());
  std::uint64_t voxels = 0;
#pragma omp parallel for schedule(dynamic, 8) num_threads(threads) if (changed.size() > 64) \
    reduction(+ : voxels)
  for (std::ptrdiff_t c = 0; c < std::ptrdiff_t(changed.size()); ++c) {
    boxes[std::size_t(c)] =
        updateBrick(changed[std::size_t(c)], incremental[std::size_t(c)] != 0, voxels);
  }
  snapshotFilled_ = snapshotCount_;
  stats_.bricksUpdated = changed.size();
  stats_.voxelsDerived = voxels;
  // A brick's maximum covers its voxels and a halo one voxel below, two above: refresh the
  // bricks whose range holds a changed voxel (all of them after a full derivation).
  std::vector<std::uint32_t> maxList;
  std::vector<ChangedBox> kept;
  if (all) {
    maxList = changed;
  } else {
    std::vector<std::uint8_t> mark(brickMax_.size(), 0);
    for (std::size_t c = 0; c < changed.size(); ++c) {
      const ChangedBox& box = boxes[c];
      if (box.empty()) {
        continue;
      }
      kept.push_back(box);
      // Brick b's range [8b − 1, 8b + 9] holds voxel i when (i − 2) / 8 < b + 1 and
      // b <= (i + 1) / 8 (arithmetic shifts round towards −∞).
      const glm::ivec3 b0 = glm::max(glm::ivec3(0), (box.lo - 2) >> AblationState::kBrickLog2);
      const glm::ivec3 b1 = glm::min(nb - 1, (box.hi + 1) >> AblationState::kBrickLog2);
      for (int z = b0.z; z <= b1.z; ++z) {
        for (int y = b0.y; y <= b1.y; ++y) {
          for (int x = b0.x; x <= b1.x; ++x) {
            const std::uint32_t q =
                std::uint32_t(x) +
                std::uint32_t(nb.x) * (std::uint32_t(y) + std::uint32_t(nb.y) * std::uint32_t(z));
            if (mark[q] == 0) {
              mark[q] = 1;
              maxList.push_back(q);
            }
          }
        }
      }
    }
  }
  // A few microseconds a brick: after a local step (a few hundred bricks) a thread team's
  // start and join cost more than they save.
#pragma omp parallel for schedule(dynamic, 8) num_threads(threads) if (maxList.size() > 2048)
  for (std::ptrdiff_t c = 0; c < std::ptrdiff_t(maxList.size()); ++c) {
    const glm::ivec3 b = decode(maxList[std::size_t(c)]);
    updateBrickMax(b.x, b.y, b.z);
  }
  derivedValid_ = true;
  stats_.bricksChanged = all ? changed.size() : kept.size();
  seenVersion_ = state_.version();
  if (changedBoxes != nullptr) {
    *changedBoxes = std::move(kept);
  }
}

const Image& VolumeRenderer::render(const Camera& camera, const RenderSettings& settings,
                                    const Overlays& overlays) {
  camera.validate("camera");
  settings.validate("render");
  if (settings.opacitySource != derivedSource_) {
    derivedSource_ = settings.opacitySource;
    derivedValid_ = false;
  }
  stats_ = {};
  syncDerived(false, settings.threads, nullptr);
  const int tw = (settings.widthPx + settings.tilePx - 1) / settings.tilePx;
  const int th = (settings.heightPx + settings.tilePx - 1) / settings.tilePx;
  std::vector<PixelRect> tiles(std::size_t(tw) * std::size_t(th));
  for (int ty = 0; ty < th; ++ty) {
    for (int tx = 0; tx < tw; ++tx) {
      tiles[std::size_t(ty) * std::size_t(tw) + std::size_t(tx)] = {
          tx * settings.tilePx, ty * settings.tilePx,
          std::min(settings.widthPx, (tx + 1) * settings.tilePx),
          std::min(settings.heightPx, (ty + 1) * settings.tilePx)};
    }
  }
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
  composeOutput(camera, settings, overlays, nullptr);
  return out_;
}

const Image& VolumeRenderer::renderIncremental(const Camera& camera, const RenderSettings& settings,
                                               const Overlays& overlays) {
  const bool same = derivedValid_ && lastCamera_ && *lastCamera_ == camera && lastSettings_ &&
                    *lastSettings_ == settings && settings.opacitySource == derivedSource_ &&
                    lastTumourClass_ == overlays.tumourClass && lastTint_ == overlays.tumourTint &&
                    lastTintStrength_ == overlays.tumourTintStrength;
  if (!same) {
    render(camera, settings, overlays);
    return out_;
  }
  stats_ = {};
  std::vector<ChangedBox> changed;
  syncDerived(false, settings.threads, &changed);
  const int tp = settings.tilePx;
  const int tw = (settings.widthPx + tp - 1) / tp;
  const int th = (settings.heightPx + tp - 1) / tp;
  std::vector<PixelRect> tiles(std::size_t(tw) * std::size_t(th));
  const int w = settings.widthPx;
  const int h = settings.heightPx;
  const double dt = prepare(settings).stepMm;  // the sample spacing renderTiles uses
  const View view(camera, w, h);
  const Grid& g = state_.grid();
  bool all = false;
  for (const ChangedBox& box : changed) {
    // Samples up to two voxels away read a changed voxel (trilinear + central differences);
    // the box of the brick's changed voxels grown by 3 below and 4 above covers them with a
    // voxel to spare. A ray through pixel centre (x, y) meets the box only inside the hull of
    // its projected corners (one pixel more on each side), and not before ray parameter tMin.
    const glm::dvec3 lo = glm::dvec3(box.lo) - 3.0;
    const glm::dvec3 hi = glm::dvec3(box.hi) + 4.0;
    std::array<glm::dvec3, 8> cw{};
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (int corner = 0; corner < 8 && !all; ++corner) {
      const glm::dvec3 idx((corner & 1) != 0 ? hi.x : lo.x, (corner & 2) != 0 ? hi.y : lo.y,
                           (corner & 4) != 0 ? hi.z : lo.z);
      cw[std::size_t(corner)] = g.indexToWorld(idx);
      double px = 0.0, py = 0.0, dist = 0.0;
      all = !view.project(cw[std::size_t(corner)], px, py, dist);
      x0 = std::min(x0, px);
      x1 = std::max(x1, px);
      y0 = std::min(y0, py);
      y1 = std::max(y1, py);
    }
    if (all) {
      break;  // a corner behind the eye: every pixel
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
        if (dirty_[i] != 0 || lastSample_[i] < 0 || double(lastSample_[i]) * dt < tMin) {
          continue;
        }
        dirty_[i] = 1;
        PixelRect& r = tiles[std::size_t(y / tp) * std::size_t(tw) + std::size_t(x / tp)];
        r = r.empty() ? PixelRect{x, y, x + 1, y + 1}
                      : PixelRect{std::min(r.x0, x), std::min(r.y0, y), std::max(r.x1, x + 1),
                                  std::max(r.y1, y + 1)};
      }
    }
  }
  if (all) {
    for (int ty = 0; ty < th; ++ty) {
      for (int tx = 0; tx < tw; ++tx) {
        tiles[std::size_t(ty) * std::size_t(tw) + std::size_t(tx)] = {
            tx * tp, ty * tp, std::min(w, (tx + 1) * tp), std::min(h, (ty + 1) * tp)};
      }
    }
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

const VolumeRenderer::Prepared& VolumeRenderer::prepare(const RenderSettings& s) {
  // The tables depend on the transfer function and the settings only (the grid and tissues
  // are the renderer's): kept while those stay the same.
  if (prepared_ && preparedTf_ && *preparedTf_ == tf_ && preparedSettings_ &&
      *preparedSettings_ == s) {
    return *prepared_;
  }
  const Grid& g = state_.grid();
  auto pp = std::make_shared<Prepared>();
  Prepared& pr = *pp;
  pr.w2i = g.worldToIndexMatrix();
  pr.origin = g.originMm;
  pr.gradToWorld = glm::mat3(glm::transpose(pr.w2i));
  pr.stepMm = s.stepVoxels * g.minSpacingMm();
  for (int i = 0; i < kOpacityLut; ++i) {
    const double a1 = tf_.opacity(double(i) / (255.0 * kOpacityScale));
    pr.alpha[std::size_t(i)] = float(1.0 - std::pow(1.0 - a1, s.stepVoxels));
  }
  {
    int firstPositive = kOpacityLut;
    for (int i = 0; i < kOpacityLut && firstPositive == kOpacityLut; ++i) {
      if (pr.alpha[std::size_t(i)] > 0.0F) {
        firstPositive = i;
      }
    }
    // A brick whose corner maximum is d yields densities below d + 1 (rounding margin).
    for (int d = 0; d < 256; ++d) {
      pr.brickVisible[std::size_t(d)] = (d + 1) * kOpacityScale >= firstPositive ? 1 : 0;
    }
  }
  for (int i = 0; i < kColorLut; ++i) {
    pr.color[std::size_t(i)] = tf_.color(double(kColorLo + i));
  }
  for (int i = 0; i <= kSpecLut; ++i) {
    pr.spec[std::size_t(i)] =
        s.phong.specular * std::pow(float(i) / float(kSpecLut), s.phong.shininess);
  }
  const auto& tissues = state_.tissues().tissues;
  for (std::size_t c = 0; c < tissues.size() && c < 256; ++c) {
    pr.mixWeight[c] = float(std::exp(-tissues[c].attenuationPerMm * s.gradientMixLengthMm));
  }
  prepared_ = std::move(pp);
  preparedTf_ = tf_;
  preparedSettings_ = s;
  return *prepared_;
}

void VolumeRenderer::renderTiles(const Camera& camera, const RenderSettings& s, const Overlays& o,
                                 const std::vector<PixelRect>& tileRects,
                                 const std::vector<std::uint8_t>* pixelMask) {
  const Prepared& pr = prepare(s);
  const View view(camera, s.widthPx, s.heightPx);
  const int tp = s.tilePx;
  const int tw = (s.widthPx + tp - 1) / tp;
  const int th = (s.heightPx + tp - 1) / tp;
  std::vector<int> todo;
  for (int t = 0; t < tw * th; ++t) {
    if (!tileRects[std::size_t(t)].empty()) {
      todo.push_back(t);
    }
  }
  stats_.tilesTotal = std::size_t(tw) * std::size_t(th);
  stats_.tilesRendered = todo.size();

  const std::uint8_t* den = density_.data();
  const std::uint8_t* fil = fill_.data();
  const std::int16_t* hu = ct_.data();
  const std::uint8_t* cls = state_.tissueClass().data();
  const std::ptrdiff_t px = p_.x;
  const std::ptrdiff_t pxy = std::ptrdiff_t(p_.x) * p_.y;
  const std::ptrdiff_t nx = n_.x;
  const std::ptrdiff_t nxy = std::ptrdiff_t(n_.x) * n_.y;
  const glm::ivec3 nb = state_.brickCounts();
  const glm::dvec3 boxHi = glm::dvec3(n_ - 1) - 1e-4;  // keeps the +1 trilinear corner inside
  const bool outline = o.ablationOutline;
  const int tumour = o.tumourClass;
  std::uint64_t samplesTotal = 0;
  std::uint64_t pixelsTotal = 0;

  // One tile's pixels; compiled twice (below): for any x86-64 and, where the CPU has them,
  // with AVX2 and FMA (≈ 15 % fewer instructions per sample). Their colours may differ in the
  // last bits (the compiler's instruction choices), never in which samples are taken.
  const auto tile = [&](const PixelRect& rect, std::uint64_t& samples, std::uint64_t& rendered) {
    const int x0 = rect.x0, y0 = rect.y0, x1 = rect.x1, y1 = rect.y1;
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) {
        const std::size_t pi = std::size_t(y) * std::size_t(s.widthPx) + std::size_t(x);
        if (pixelMask != nullptr && (*pixelMask)[pi] == 0) {
          continue;
        }
        ++rendered;
        glm::dvec3 ow, dw;
        view.ray(x, y, ow, dw);
        const glm::dvec3 oi = pr.w2i * (ow - pr.origin);
        const glm::dvec3 di = pr.w2i * dw;  // index units per mm
        // Clip to the box of voxel centres [0, n−1].
        double t0 = 0.0, t1 = std::numeric_limits<double>::max();
        for (int a = 0; a < 3; ++a) {
          if (std::abs(di[a]) < 1e-12) {
            if (oi[a] < 0.0 || oi[a] > boxHi[a]) {
              t1 = -1.0;
            }
            continue;
          }
          double ta = (0.0 - oi[a]) / di[a];
          double tb = (boxHi[a] - oi[a]) / di[a];
          if (ta > tb) {
            std::swap(ta, tb);
          }
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
        }
        glm::vec3 C(0.0F);
        float A = 0.0F;
        bool crossedAblated = false;
        std::int64_t lastK = -1;  // the last sample the result depends on; -1: none
        float depth = -1.0F;
        glm::vec3 normal(0.0F);
        if (t1 > t0) {
          const double dt = pr.stepMm;
          const glm::vec3 lightDir = glm::vec3(-dw);  // headlight: towards the eye
          // One sample at t = k·dt (the same positions with or without skipping); true when
          // the ray is opaque enough to stop.
          const auto sampleAt = [&](std::int64_t k) -> bool {
            const double tk = double(k) * dt;
            const glm::dvec3 pc = glm::clamp(oi + tk * di, glm::dvec3(0.0), boxHi);
            const int ix = int(pc.x), iy = int(pc.y), iz = int(pc.z);
            ++samples;
            const auto fx = float(pc.x - ix), fy = float(pc.y - iy), fz = float(pc.z - iz);
            const std::ptrdiff_t q = (ix + 1) + px * (iy + 1) + pxy * (iz + 1);
            // Lanes are the four x-lines of the cell, (y, z) = (0,0) (1,0) (0,1) (1,1); each
            // line's word holds its voxels at x − 1, x, x + 1, x + 2. Interpolating along x
            // first and then over the lanes with wYZ is trilinear interpolation.
            const std::uint8_t* d0 = den + q;
            const F4 wYZ = {(1 - fy) * (1 - fz), fy * (1 - fz), (1 - fy) * fz, fy * fz};
            const I4 core = words(d0 - 1, d0 - 1 + px, d0 - 1 + pxy, d0 - 1 + px + pxy);
            const F4 c0 = byteLane(core, 1), c1 = byteLane(core, 2);
            const F4 lineW = (1 - fx) * c0 + fx * c1;  // the value on each x-line
            const float dens = hsum(lineW * wYZ);
            const int nxI = ix + (fx >= 0.5F ? 1 : 0), nyI = iy + (fy >= 0.5F ? 1 : 0),
                      nzI = iz + (fz >= 0.5F ? 1 : 0);
            if (outline && fil[(nxI + 1) + px * (nyI + 1) + pxy * (nzI + 1)] == 255) {
              crossedAblated = true;
            }
            const float alpha = pr.alpha[std::size_t(int(dens * float(kOpacityScale)))];
            if (alpha <= 0.0F) {
              return false;
            }
            // Colour: V_O interpolated in the same cell, then classified.
            const std::int16_t* h0 = hu + (ix + nx * iy + nxy * iz);
            const I4 hw = words(h0, h0 + nx, h0 + nxy, h0 + nx + nxy);
            const float huS = hsum(((1 - fx) * shortLane(hw, 0) + fx * shortLane(hw, 1)) * wYZ);
            // Rounded to the nearest HU: truncation of a positive value is its floor (huS is
            // an interpolation of int16 values, so the offset keeps it positive).
            const int ci =
                std::clamp(int(huS + (0.5F + 32768.0F)) - (32768 + kColorLo), 0, kColorLut - 1);
            glm::vec3 col = pr.color[std::size_t(ci)];
            const std::uint8_t cNear = cls[nxI + nx * nyI + nxy * nzI];
            if (tumour >= 0 && cNear == tumour) {
              col += (o.tumourTint - col) * o.tumourTintStrength;
            }
            if (s.charring) {
              // Fill interpolated over the tissue corners only: air beside a heated surface
              // must not dilute it.
              const std::uint8_t* f0 = fil + q;
              const std::array<std::ptrdiff_t, 8> off = {0,   1,       px,       px + 1,
                                                         pxy, pxy + 1, pxy + px, pxy + px + 1};
              const std::array<float, 8> w = {
                  (1 - fx) * wYZ[0], fx * wYZ[0], (1 - fx) * wYZ[1], fx * wYZ[1],
                  (1 - fx) * wYZ[2], fx * wYZ[2], (1 - fx) * wYZ[3], fx * wYZ[3]};
              float fsum = 0.0F, wsum = 0.0F;
              for (int c = 0; c < 8; ++c) {
                const std::uint8_t b8 = f0[off[std::size_t(c)]];
                if (b8 == 0) {
                  continue;
                }
                fsum += w[std::size_t(c)] * float(b8 == 255 ? 253 : b8 - 1);
                wsum += w[std::size_t(c)];
              }
              if (wsum > 0.0F) {
                const float fl = fsum / (wsum * 253.0F);
                const float c =
                    std::clamp((fl - s.charStartFill) / (1.0F - s.charStartFill), 0.0F, 1.0F);
                col *= 1.0F - s.charDarkness * c;
              }
            }
            if (s.shading) {
              // Central differences per corner, weighted like the value: the gradient of the
              // trilinearly interpolated central-difference field. Per x-line, the
              // interpolated x-difference is (1 − fx)(v[x+1] − v[x−1]) + fx(v[x+2] − v[x]);
              // the y- and z-differences come from the values of the x-lines beside the
              // cell's (lanes y = −1, 2 and z = −1, 2), in the same lane order as wYZ.
              const I4 ys = words(d0 - 1 - px, d0 - 1 + 2 * px, d0 - 1 - px + pxy,
                                  d0 - 1 + 2 * px + pxy);  // (−1,0) (2,0) (−1,1) (2,1)
              const I4 zs = words(d0 - 1 - pxy, d0 - 1 + px - pxy, d0 - 1 + 2 * pxy,
                                  d0 - 1 + px + 2 * pxy);  // (0,−1) (1,−1) (0,2) (1,2)
              const F4 lineDx = (1 - fx) * (c1 - byteLane(core, 0)) + fx * (byteLane(core, 3) - c0);
              const F4 ysW = (1 - fx) * byteLane(ys, 1) + fx * byteLane(ys, 2);
              const F4 zsW = (1 - fx) * byteLane(zs, 1) + fx * byteLane(zs, 2);
              const F4 gs = lineGradient(lineW, lineDx, ysW, zsW, wYZ);
              glm::vec3 gi(gs[0], gs[1], gs[2]);
              if (s.gradientMix) {
                const float wo = pr.mixWeight[cNear];
                if (wo > 0.0F) {
                  glm::vec3 gh;
                  if (ix >= 1 && iy >= 1 && iz >= 1 && ix + 2 < n_.x && iy + 2 < n_.y &&
                      iz + 2 < n_.z) {
                    // V_O is not padded: its x-lines as pairs of int16 (x − 1, x) and
                    // (x + 1, x + 2) beside the pair (x, x + 1) the colour read.
                    const I4 hl = words(h0 - 1, h0 - 1 + nx, h0 - 1 + nxy, h0 - 1 + nx + nxy);
                    const I4 hr = words(h0 + 1, h0 + 1 + nx, h0 + 1 + nxy, h0 + 1 + nx + nxy);
                    const I4 hy = words(h0 - nx, h0 + 2 * nx, h0 - nx + nxy, h0 + 2 * nx + nxy);
                    const I4 hz = words(h0 - nxy, h0 + nx - nxy, h0 + 2 * nxy, h0 + nx + 2 * nxy);
                    const F4 hx0 = shortLane(hw, 0), hx1 = shortLane(hw, 1);
                    const F4 hDx =
                        (1 - fx) * (hx1 - shortLane(hl, 0)) + fx * (shortLane(hr, 1) - hx0);
                    const F4 hg =
                        lineGradient((1 - fx) * hx0 + fx * hx1, hDx,
                                     (1 - fx) * shortLane(hy, 0) + fx * shortLane(hy, 1),
                                     (1 - fx) * shortLane(hz, 0) + fx * shortLane(hz, 1), wYZ);
                    gh = glm::vec3(hg[0], hg[1], hg[2]) * (255.0F / 1000.0F);
                  } else {  // at the border, with clamped neighbours
                    gh = huGradient(hu, n_, ix, iy, iz, fx, fy, fz);
                  }
                  gi = (1.0F - wo) * gi + wo * gh;
                }
              }
              const glm::vec3 gw = pr.gradToWorld * gi;
              const float glen = glm::length(gw);
              if (glen > 1e-3F) {
                const float inv = 1.0F / glen;
                const float ndl = std::min(std::abs(glm::dot(gw, lightDir)) * inv, 1.0F);
                const float spec = pr.spec[std::size_t(int(ndl * float(kSpecLut)))];
                col = col * (s.phong.ambient + s.phong.diffuse * ndl) + glm::vec3(spec);
                if (depth < 0.0F && A + (1.0F - A) * alpha >= 0.5F) {
                  normal = -gw * inv;  // density rises inwards: the normal points out
                }
              }
            }
            C += (1.0F - A) * alpha * col;
            A += (1.0F - A) * alpha;
            if (depth < 0.0F && A >= 0.5F) {
              depth = float(tk);
            }
            return A >= s.earlyTerminationAlpha;
          };
          auto k = std::int64_t(std::ceil(t0 / dt));
          const auto kEnd = std::int64_t(std::floor(t1 / dt));
          if (!s.emptySpaceSkipping) {
            for (; k <= kEnd; ++k) {
              if (sampleAt(k)) {
                break;
              }
            }
            lastK = std::min(k, kEnd);
          } else {
            // Brick walk (Amanatides–Woo) over the 8³ bricks: samples in bricks with no
            // opacity are skipped. A brick's maximum covers a one-voxel halo, so a sample
            // that rounding puts in a neighbouring brick is still covered.
            const glm::dvec3 pIn = glm::clamp(oi + t0 * di, glm::dvec3(0.0), boxHi);
            glm::ivec3 b(int(pIn.x) >> 3, int(pIn.y) >> 3, int(pIn.z) >> 3);
            glm::ivec3 stepB(0);
            glm::dvec3 tMax(std::numeric_limits<double>::max());
            glm::dvec3 tDelta(std::numeric_limits<double>::max());
            for (int a = 0; a < 3; ++a) {
              if (di[a] > 1e-12) {
                stepB[a] = 1;
                tMax[a] = (double((b[a] + 1) * kBrick) - oi[a]) / di[a];
                tDelta[a] = double(kBrick) / di[a];
              } else if (di[a] < -1e-12) {
                stepB[a] = -1;
                tMax[a] = (double(b[a] * kBrick) - oi[a]) / di[a];
                tDelta[a] = -double(kBrick) / di[a];
              }
            }
            bool stop = false;
            while (!stop && k <= kEnd) {
              const int axis =
                  tMax.x < tMax.y ? (tMax.x < tMax.z ? 0 : 2) : (tMax.y < tMax.z ? 1 : 2);
              const double tOut = std::min(tMax[axis], t1 + dt);
              const std::size_t bi =
                  std::size_t(b.x) +
                  std::size_t(nb.x) * (std::size_t(b.y) + std::size_t(nb.y) * std::size_t(b.z));
              const bool visible =
                  pr.brickVisible[brickMax_[bi]] != 0 || (outline && brickAblated_[bi] != 0);
              if (visible) {
                for (; k <= kEnd && double(k) * dt < tOut; ++k) {
                  if (sampleAt(k)) {
                    stop = true;
                    break;
                  }
                }
              } else {
                while (k <= kEnd && double(k) * dt < tOut) {
                  k = std::max(k + 1, std::int64_t(tOut / dt));
                }
              }
              b[axis] += stepB[axis];
              if (b[axis] < 0 || b[axis] >= nb[axis]) {
                break;
              }
              tMax[axis] += tDelta[axis];
            }
            lastK = stop ? k : kEnd;
          }
        }
        raw_.pixels[pi] = glm::vec4(C + (1.0F - A) * s.background, A);
        lastSample_[pi] = std::int32_t(
            std::clamp<std::int64_t>(lastK, -1, std::numeric_limits<std::int32_t>::max()));
        depth_[pi] = depth;
        normals_[pi] = normal;
        ablatedMask_[pi] = crossedAblated ? 1 : 0;
      }
    }
  };
  const bool avx2 = s.simd && hasAvx2Fma();

#pragma omp parallel for schedule(dynamic, 1) num_threads(s.threads) \
    reduction(+ : samplesTotal, pixelsTotal)
  for (std::ptrdiff_t ti = 0; ti < std::ptrdiff_t(todo.size()); ++ti) {
    const PixelRect& rect = tileRects[std::size_t(todo[std::size_t(ti)])];
    std::uint64_t samples = 0;
    std::uint64_t rendered = 0;
    if (avx2) {
      runAvx2Fma(tile, rect, samples, rendered);
    } else {
      tile(rect, samples, rendered);
    }
    samplesTotal += samples;
    pixelsTotal += rendered;
  }
  stats_.samples = samplesTotal;
  stats_.pixelsRendered = std::size_t(pixelsTotal);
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
    const View view(camera, w, h);
    const glm::dvec3 tip = o.tool->tipMm;
    const glm::dvec3 dir = glm::normalize(o.tool->direction());
    // Walks a world segment in half-pixel steps; hidden parts are drawn faint.
    const auto segment = [&](const glm::dvec3& a, const glm::dvec3& b, const glm::vec3& color) {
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
        const bool hidden = depth_[pi] >= 0.0F && double(depth_[pi]) < dist;
        glm::vec4& px = out_.pixels[pi];
        const float k = hidden ? 0.35F : 1.0F;
        px = glm::vec4(glm::vec3(px) * (1.0F - k) + color * k, 1.0F);
      }
    };
    segment(tip - dir * o.shaftLengthMm, tip, o.toolColor);
    segment(tip, tip + dir * o.beamLengthMm, o.beamColor);
  }
}

}  // namespace ablate::render
