// The energy state: V_E (float or double J per voxel) beside the tissue classes, the per-class
// tables the march reads (μ, thresholds in J per voxel), the queries on them, live tissue
// edits, and the change tracking (versions per brick) consumers re-derive from.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "ablate/deposition.hpp"
#include "ablate/error.hpp"

namespace ablate {

namespace {

// A tissue's threshold in J per voxel; InputError naming `where`.thresholdJPerMl when it
// exceeds the float range the energies are kept in.
double thresholdPerVoxelJ(const Tissue& t, double voxelMl, const std::string& where) {
  const double thrJ = t.thresholdJPerMl * voxelMl;
  if (thrJ > double(std::numeric_limits<float>::max())) {
    throw InputError(where + ".thresholdJPerMl", "threshold per voxel exceeds the float range");
  }
  return thrJ;
}

// Per brick, its one tissue class over its voxels and the next layer on +x, +y, +z (every
// trilinear cell whose lower corner lies in the brick), or -1 where they differ: the march
// reads a cell's classes from it instead of from the voxels.
std::vector<std::int16_t> uniformBrickClasses(const ClassVolume& classes, glm::ivec3 bricks) {
  const glm::ivec3 n = classes.grid().size;
  std::vector<std::int16_t> out(
      std::size_t(bricks.x) * std::size_t(bricks.y) * std::size_t(bricks.z), -1);
  const int side = 1 << AblationState::kBrickLog2;
  for (int bz = 0; bz < bricks.z; ++bz) {
    for (int by = 0; by < bricks.y; ++by) {
      for (int bx = 0; bx < bricks.x; ++bx) {
        const glm::ivec3 lo = glm::ivec3(bx, by, bz) * side;
        const glm::ivec3 hi = glm::min(lo + side, n - 1);
        const std::uint8_t c0 = classes.at(lo.x, lo.y, lo.z);
        bool one = true;
        for (int z = lo.z; z <= hi.z && one; ++z) {
          for (int y = lo.y; y <= hi.y && one; ++y) {
            const std::uint8_t* row = &classes.at(0, y, z);
            for (int x = lo.x; x <= hi.x; ++x) {
              one = one && row[x] == c0;
            }
          }
        }
        if (one) {
          out[std::size_t(bx) +
              std::size_t(bricks.x) * (std::size_t(by) + std::size_t(bricks.y) * std::size_t(bz))] =
              std::int16_t(c0);
        }
      }
    }
  }
  return out;
}

// Calls f(row, brickRow) for every x-row of an n-voxel grid: the linear index of the row's
// first voxel and of its first brick (the brick of voxel x is brickRow + (x >> kBrickLog2)).
template <class F>
void forEachRow(glm::ivec3 n, glm::ivec3 bricks, F&& f) {
  constexpr int kLog2 = AblationState::kBrickLog2;
  for (int z = 0; z < n.z; ++z) {
    for (int y = 0; y < n.y; ++y) {
      f(std::size_t(n.x) * (std::size_t(y) + std::size_t(n.y) * std::size_t(z)),
        std::size_t(bricks.x) *
            (std::size_t(y >> kLog2) + std::size_t(bricks.y) * std::size_t(z >> kLog2)));
    }
  }
}

}  // namespace

AblationState::AblationState(ClassVolume tissueClass, TissueTable table, EnergyPrecision precision)
    : classes_(std::move(tissueClass)), table_(std::move(table)), precision_(precision) {
  classes_.grid().validate("grid");
  table_.validate("tissues");
  const double voxelMl = classes_.grid().voxelVolumeMl();
  muPerMm_.assign(256, 0.0);
  thresholdJ_.assign(256, 0.0F);
  ablatable_.assign(256, false);
  for (std::size_t c = 0; c < table_.tissues.size(); ++c) {
    const Tissue& t = table_.tissues[c];
    muPerMm_[c] = t.attenuationPerMm;
    const double thrJ = thresholdPerVoxelJ(t, voxelMl, "tissues[" + std::to_string(c) + "]");
    thresholdJ_[c] = float(thrJ);
    ablatable_[c] = thrJ > 0.0 && !t.heatSink;
  }
  for (std::uint8_t c : classes_.values()) {
    if (std::size_t(c) >= table_.tissues.size()) {
      throw InputError("tissueClass", "voxel refers to tissue class " + std::to_string(c) +
                                          " but only " + std::to_string(table_.tissues.size()) +
                                          " tissues are defined");
    }
  }
  if (precision_ == EnergyPrecision::Float) {
    energyF_.assign(classes_.size(), 0.0F);
  } else {
    energyD_.assign(classes_.size(), 0.0);
  }
  const glm::ivec3 n = classes_.grid().size;
  bricks_ = (n + ((1 << kBrickLog2) - 1)) >> kBrickLog2;
  brickVersion_.assign(std::size_t(bricks_.x) * std::size_t(bricks_.y) * std::size_t(bricks_.z), 0);
  brickClass_ = uniformBrickClasses(classes_, bricks_);
}

double AblationState::fill(std::size_t voxel) const {
  const double t = thresholdJ(voxel);
  if (!(t > 0.0)) {
    return 1.0;
  }
  return std::min(1.0, energyJ(voxel) / t);
}

Volume<float> AblationState::energyVolume() const {
  if (precision_ == EnergyPrecision::Float) {
    return Volume<float>(grid(), energyF_);
  }
  std::vector<float> v(energyD_.size());
  std::transform(energyD_.begin(), energyD_.end(), v.begin(), [](double e) { return float(e); });
  return Volume<float>(grid(), std::move(v));
}

std::size_t AblationState::ablatedCount() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < classes_.size(); ++i) {
    n += ablated(i) ? 1 : 0;
  }
  return n;
}

double AblationState::totalEnergyJ() const {
  double s = 0.0;
  if (precision_ == EnergyPrecision::Float) {
    for (float e : energyF_) {
      s += double(e);
    }
  } else {
    for (double e : energyD_) {
      s += e;
    }
  }
  return s;
}

bool AblationState::allFinite() const {
  if (precision_ == EnergyPrecision::Float) {
    return std::all_of(energyF_.begin(), energyF_.end(), [](float e) { return std::isfinite(e); });
  }
  return std::all_of(energyD_.begin(), energyD_.end(), [](double e) { return std::isfinite(e); });
}

std::uint64_t AblationState::stateHash() const {
  std::uint64_t h = 1469598103934665603ULL;
  auto eat = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ULL;
    }
  };
  if (precision_ == EnergyPrecision::Float) {
    eat(energyF_.data(), energyF_.size() * sizeof(float));
  } else {
    eat(energyD_.data(), energyD_.size() * sizeof(double));
  }
  return h;
}

std::size_t AblationState::stateBytes() const {
  return classes_.size() * sizeof(std::uint8_t) + energyF_.size() * sizeof(float) +
         energyD_.size() * sizeof(double) + brickVersion_.size() * sizeof(std::uint32_t) +
         brickClass_.size() * sizeof(std::int16_t);
}

void AblationState::setTissueResponse(std::uint8_t tissueClass, double attenuationPerMm,
                                      double thresholdJPerMl) {
  const std::size_t c = tissueClass;
  if (c >= table_.tissues.size()) {
    throw InputError("tissueClass", "no tissue class " + std::to_string(c) + " (only " +
                                        std::to_string(table_.tissues.size()) + " defined)");
  }
  const std::string where = "tissues[" + std::to_string(c) + "]";
  Tissue t = table_.tissues[c];
  t.attenuationPerMm = attenuationPerMm;
  t.thresholdJPerMl = thresholdJPerMl;
  t.validate(where);
  const double thrJ = thresholdPerVoxelJ(t, classes_.grid().voxelVolumeMl(), where);
  const bool thresholdChanged =
      float(thrJ) != thresholdJ_[c] || (thrJ > 0.0 && !t.heatSink) != ablatable_[c];
  table_.tissues[c] = t;
  muPerMm_[c] = attenuationPerMm;
  thresholdJ_[c] = float(thrJ);
  ablatable_[c] = thrJ > 0.0 && !t.heatSink;
  if (!thresholdChanged) {
    return;  // nothing stored or derived changes; μ applies from the next step
  }
  ++version_;
  const glm::ivec3 n = classes_.grid().size;
  const std::uint8_t* cls = classes_.data();
  forEachRow(n, bricks_, [&](std::size_t row, std::size_t brickRow) {
    for (int x = 0; x < n.x; ++x) {
      if (cls[row + std::size_t(x)] == tissueClass) {
        brickVersion_[brickRow + std::size_t(x >> kBrickLog2)] = version_;
      }
    }
  });
}

void AblationState::setFill(std::span<const float> fill) {
  if (fill.size() != classes_.size()) {
    throw InputError("fill", "has " + std::to_string(fill.size()) + " voxels, the grid " +
                                 std::to_string(classes_.size()));
  }
  const glm::ivec3 n = classes_.grid().size;
  const std::uint32_t next = version_ + 1;
  bool changed = false;
  forEachRow(n, bricks_, [&](std::size_t row, std::size_t brickRow) {
    for (int x = 0; x < n.x; ++x) {
      const std::size_t v = row + std::size_t(x);
      const double f = std::clamp(double(fill[v]), 0.0, 1.0);
      const double thr = double(thresholdJ_[classes_[v]]);
      const double e = f >= 1.0 ? thr : thr * f;
      bool diff = false;
      if (precision_ == EnergyPrecision::Float) {
        diff = energyF_[v] != float(e);
        energyF_[v] = float(e);
      } else {
        diff = energyD_[v] != e;
        energyD_[v] = e;
      }
      if (diff) {
        brickVersion_[brickRow + std::size_t(x >> kBrickLog2)] = next;
        changed = true;
      }
    }
  });
  if (changed) {
    version_ = next;
  }
}

}  // namespace ablate
