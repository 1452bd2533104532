// The renderer's derived bytes (density and fill per voxel, brick maxima), kept up to date
// brick by brick from the state's brick versions; the classification is classification.hpp's.
#include <algorithm>
#include <bit>
#include <cstring>
#include <type_traits>

#include "ablate/classification.hpp"
#include "ablate/render.hpp"

namespace ablate::render {
namespace {

constexpr int kBrick = 1 << AblationState::kBrickLog2;
constexpr int kBrickVoxels = kBrick * kBrick * kBrick;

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

// Adds to `list` (once, by `mark`) the bricks whose maximum covers a voxel of [lo, hi]: brick
// b's range [8b − 1, 8b + 9] holds voxel i when (i − 2) / 8 < b + 1 and b <= (i + 1) / 8
// (arithmetic shifts round towards −∞).
void listBricksCovering(const glm::ivec3& lo, const glm::ivec3& hi, const glm::ivec3& nb,
                        std::vector<std::uint8_t>& mark, std::vector<std::uint32_t>& list) {
  const glm::ivec3 b0 = glm::max(glm::ivec3(0), (lo - 2) >> AblationState::kBrickLog2);
  const glm::ivec3 b1 = glm::min(nb - 1, (hi + 1) >> AblationState::kBrickLog2);
  for (int z = b0.z; z <= b1.z; ++z) {
    for (int y = b0.y; y <= b1.y; ++y) {
      for (int x = b0.x; x <= b1.x; ++x) {
        const std::uint32_t q =
            std::uint32_t(x) +
            std::uint32_t(nb.x) * (std::uint32_t(y) + std::uint32_t(nb.y) * std::uint32_t(z));
        if (mark[q] == 0) {
          mark[q] = 1;
          list.push_back(q);
        }
      }
    }
  }
}

}  // namespace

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
        const std::uint8_t base = baselineByte(lut, hu[v]);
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
      listBricksCovering(box.lo, box.hi, nb, mark, maxList);
    }
  }
  // A few microseconds a brick: after a local step (a few hundred bricks) a thread team's
  // start and join cost more than they save.
#pragma omp parallel for schedule(dynamic, 8) num_threads(threads) if (maxList.size() > 2048)
  for (std::ptrdiff_t c = 0; c < std::ptrdiff_t(maxList.size()); ++c) {
    const glm::ivec3 b = decode(maxList[std::size_t(c)]);
    updateBrickMax(b.x, b.y, b.z);
  }
  if (!maxList.empty()) {
    focusStale_ = true;  // brickAblated_ may have changed: the focus box is found again
  }
  derivedValid_ = true;
  stats_.bricksChanged = all ? changed.size() : kept.size();
  seenVersion_ = state_.version();
  if (changedBoxes != nullptr) {
    *changedBoxes = std::move(kept);
  }
}

void VolumeRenderer::updateBrickTumour(int tumourClass) {
  if (tumourClass == brickTumourClass_) {
    return;
  }
  brickTumourClass_ = tumourClass;
  focusStale_ = true;
  brickTumour_.assign(brickMax_.size(), 0);
  if (tumourClass < 0) {
    return;
  }
  // Brick b covers voxels [8b − 1, 8b + 9] on each axis (the halo of updateBrickMax), so
  // voxel x marks bricks ceil((x − 9) / 8) .. floor((x + 1) / 8).
  const glm::ivec3 nb = state_.brickCounts();
  const auto range = [&](int x, int a) {
    return std::pair{std::max(0, (x - 9 + kBrick - 1 + 8 * kBrick) / kBrick - 8),
                     std::min(nb[a] - 1, (x + 1) / kBrick)};
  };
  const ClassVolume& cls = state_.tissueClass();
  for (int k = 0; k < n_.z; ++k) {
    for (int j = 0; j < n_.y; ++j) {
      for (int i = 0; i < n_.x; ++i) {
        if (cls[state_.grid().linear(i, j, k)] != tumourClass) {
          continue;
        }
        const auto [x0, x1] = range(i, 0);
        const auto [y0, y1] = range(j, 1);
        const auto [z0, z1] = range(k, 2);
        for (int bz = z0; bz <= z1; ++bz) {
          for (int by = y0; by <= y1; ++by) {
            for (int bx = x0; bx <= x1; ++bx) {
              const std::size_t b =
                  std::size_t(bx) +
                  std::size_t(nb.x) * (std::size_t(by) + std::size_t(nb.y) * std::size_t(bz));
              brickTumour_[b] = 1;
            }
          }
        }
      }
    }
  }
}

}  // namespace ablate::render
