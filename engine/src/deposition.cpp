#include "ablate/deposition.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <thread>

#include <glm/glm.hpp>

#include "ablate/error.hpp"

namespace ablate {

Ledger& Ledger::operator+=(const Ledger& o) {
  emittedJ += o.emittedJ;
  absorbedJ += o.absorbedJ;
  escapedJ += o.escapedJ;
  cutoffJ += o.cutoffJ;
  rays += o.rays;
  raySteps += o.raySteps;
  return *this;
}

void DepositionSettings::validate(const std::string& where) const {
  if (!(stepMm >= 0.0) || !std::isfinite(stepMm)) {
    throw InputError(
        where + ".stepMm",
        "must be finite and >= 0 mm (0: smallest voxel spacing), got " + std::to_string(stepMm));
  }
  if (!(cutoffFraction >= 0.0 && cutoffFraction < 1.0)) {
    throw InputError(where + ".cutoffFraction",
                     "must lie in [0, 1), got " + std::to_string(cutoffFraction));
  }
  if (threads < 1) {
    throw InputError(where + ".threads", "must be >= 1, got " + std::to_string(threads));
  }
  if (kernel.type == SplatKernelType::Gaussian) {
    if (!(kernel.sigmaVoxels > 0.0) || !std::isfinite(kernel.sigmaVoxels)) {
      throw InputError(where + ".kernel.sigmaVoxels", "must be finite and > 0 voxels");
    }
    if (kernel.radiusVoxels < 1 || kernel.radiusVoxels > 4) {
      throw InputError(where + ".kernel.radiusVoxels",
                       "must lie in [1, 4] voxels, got " + std::to_string(kernel.radiusVoxels));
    }
  }
}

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
    const double thrJ = t.thresholdJPerMl * voxelMl;
    if (thrJ > double(std::numeric_limits<float>::max())) {
      throw InputError("tissues[" + std::to_string(c) + "].thresholdJPerMl",
                       "threshold per voxel exceeds the float range");
    }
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
         energyD_.size() * sizeof(double) + brickVersion_.size() * sizeof(std::uint32_t);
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
  const double thrJ = thresholdJPerMl * classes_.grid().voxelVolumeMl();
  if (thrJ > double(std::numeric_limits<float>::max())) {
    throw InputError(where + ".thresholdJPerMl", "threshold per voxel exceeds the float range");
  }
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
  for (int z = 0; z < n.z; ++z) {
    for (int y = 0; y < n.y; ++y) {
      const std::size_t row =
          std::size_t(n.x) * (std::size_t(y) + std::size_t(n.y) * std::size_t(z));
      const std::size_t brickRow =
          std::size_t(bricks_.x) *
          (std::size_t(y >> kBrickLog2) + std::size_t(bricks_.y) * std::size_t(z >> kBrickLog2));
      for (int x = 0; x < n.x; ++x) {
        if (cls[row + std::size_t(x)] == tissueClass) {
          brickVersion_[brickRow + std::size_t(x >> kBrickLog2)] = version_;
        }
      }
    }
  }
}

namespace {

constexpr double kReachTolerance = 1e-12;

struct Material {
  double alphaFull;  // 1 − exp(−μ·stepMm)
  float capJ;        // threshold per voxel
};

struct RayResult {
  double absorbedJ = 0.0;
  double escapedJ = 0.0;
  double cutoffJ = 0.0;
  std::uint64_t steps = 0;
};

// The part of a ray inside the grid, in index space: p(t) = p0 + t·dir, t in mm along the ray.
struct Clipped {
  glm::dvec3 p0;
  glm::dvec3 dir;
  double tEnter = 0.0;
  double tExit = -1.0;
  [[nodiscard]] bool hit() const { return tExit > tEnter; }
};

Clipped clip(const Grid& g, const glm::dmat3& w2i, const Ray& ray) {
  Clipped c;
  c.p0 = w2i * (ray.originMm - g.originMm);
  c.dir = w2i * ray.direction;
  double t0 = 0.0;  // rays start at their origin
  double t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    const double lo = -0.5;
    const double hi = double(g.size[a]) - 0.5;
    if (c.dir[a] == 0.0) {
      if (c.p0[a] < lo || c.p0[a] > hi) {
        return c;  // parallel to the slab and outside it
      }
      continue;
    }
    double ta = (lo - c.p0[a]) / c.dir[a];
    double tb = (hi - c.p0[a]) / c.dir[a];
    if (ta > tb) {
      std::swap(ta, tb);
    }
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  c.tEnter = t0;
  c.tExit = t1;
  return c;
}

// Splat neighbourhood along one axis for trilinear weights: voxels i0 and i0+1 with weights
// 1−f and f. Positions outside [0, n−1] are clamped, which is the same as renormalising the
// weights over the voxels inside the grid.
inline void trilinearAxis(double p, int n, int& i0, double& f) {
  if (n == 1) {
    i0 = 0;
    f = 0.0;
    return;
  }
  p = std::clamp(p, 0.0, double(n - 1));
  i0 = std::min(int(p), n - 2);
  f = p - double(i0);
}

template <class T>
struct Marcher {
  const Grid& grid;
  glm::ivec3 n;
  std::size_t sy, sz;
  const std::uint8_t* cls;
  T* energy;
  const double* mu;
  const float* thr;
  const double* alphaFull;   // per class, for a full step
  const Material* material;  // per class: α for a full step and the cap, packed
  std::uint32_t* brickVersion;
  std::uint32_t version;
  glm::ivec3 bricks;
  SplatKernel kernel;
  double stepMm;
  double cutoffFraction;
  // Per ray (a Marcher is copied for each ray): the brick box marked last.
  mutable glm::ivec3 lastMarkedLo{-1};
  mutable glm::ivec3 lastMarkedHi{-1};

  // Writes only when the value changes: neighbouring bricks marked by other threads share
  // cache lines, and a store per sample would bounce them between cores.
  void setVersion(std::size_t brick) const {
    if (brickVersion[brick] != version) {
      brickVersion[brick] = version;
    }
  }

  void markChanged(glm::ivec3 lo, glm::ivec3 hi) const {
    hi = glm::min(hi, n - 1);
    lo >>= AblationState::kBrickLog2;
    hi >>= AblationState::kBrickLog2;
    if (lo == lastMarkedLo && hi == lastMarkedHi) {
      return;
    }
    lastMarkedLo = lo;
    lastMarkedHi = hi;
    for (int z = lo.z; z <= hi.z; ++z) {
      for (int y = lo.y; y <= hi.y; ++y) {
        for (int x = lo.x; x <= hi.x; ++x) {
          setVersion(std::size_t(x) +
                     std::size_t(bricks.x) *
                         (std::size_t(y) + std::size_t(bricks.y) * std::size_t(z)));
        }
      }
    }
  }

  // Equation (6) for one voxel; returns the energy the voxel took up, which is exactly the
  // change in its stored value (so the ledger matches the state in float and double).
  template <class AlphaOf>
  inline double absorb(std::size_t idx, double receivedJ, const AlphaOf& alphaOf) const {
    const std::uint8_t c = cls[idx];
    const T cap = T(thr[c]);
    const T e = energy[idx];
    if (!(e < cap)) {
      return 0.0;  // saturated, or a zero threshold: absorbs nothing
    }
    const double want = receivedJ * alphaOf(c);
    const double room = double(cap) - double(e);
    // Reaching the threshold to within kReachTolerance (relative) counts as reaching it, so
    // exact ties do not depend on the last bit of α; the voxel takes `room`, the ledger agrees.
    if (want >= room * (1.0 - kReachTolerance)) {
      energy[idx] = cap;
      return room;
    }
    const T next = T(double(e) + want);
    if (next >= cap) {  // rounded up onto the threshold
      energy[idx] = cap;
      return room;
    }
    energy[idx] = next;
    return double(next) - double(e);
  }

  template <class AlphaOf>
  inline double splatTrilinear(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf) const {
    int i0 = 0, j0 = 0, k0 = 0;
    double fx = 0.0, fy = 0.0, fz = 0.0;
    if (p.x >= 0.0 && p.y >= 0.0 && p.z >= 0.0 && p.x < double(n.x - 1) && p.y < double(n.y - 1) &&
        p.z < double(n.z - 1)) {
      i0 = int(p.x);  // interior: all eight neighbours exist (the common case)
      j0 = int(p.y);
      k0 = int(p.z);
      fx = p.x - double(i0);
      fy = p.y - double(j0);
      fz = p.z - double(k0);
    } else {
      trilinearAxis(p.x, n.x, i0, fx);
      trilinearAxis(p.y, n.y, j0, fy);
      trilinearAxis(p.z, n.z, k0, fz);
    }
    const std::size_t base = std::size_t(i0) + std::size_t(j0) * sy + std::size_t(k0) * sz;
    // On a one-voxel axis the second neighbour has weight 0; point it at the first.
    const std::size_t ox = n.x > 1 ? 1 : 0;
    const std::size_t oy = n.y > 1 ? sy : 0;
    const std::size_t oz = n.z > 1 ? sz : 0;
    // Zero weights absorb nothing (want = 0 < room), so the eight updates run unconditionally.
    const double ex0 = (1.0 - fx) * eRay, ex1 = fx * eRay;
    const double wy0z0 = (1.0 - fy) * (1.0 - fz), wy1z0 = fy * (1.0 - fz);
    const double wy0z1 = (1.0 - fy) * fz, wy1z1 = fy * fz;
    double took = absorb(base, wy0z0 * ex0, alphaOf);
    took += absorb(base + ox, wy0z0 * ex1, alphaOf);
    took += absorb(base + oy, wy1z0 * ex0, alphaOf);
    took += absorb(base + oy + ox, wy1z0 * ex1, alphaOf);
    took += absorb(base + oz, wy0z1 * ex0, alphaOf);
    took += absorb(base + oz + ox, wy0z1 * ex1, alphaOf);
    took += absorb(base + oz + oy, wy1z1 * ex0, alphaOf);
    took += absorb(base + oz + oy + ox, wy1z1 * ex1, alphaOf);
    if (took > 0.0) {
      const int bx = i0 >> AblationState::kBrickLog2, by = j0 >> AblationState::kBrickLog2,
                bz = k0 >> AblationState::kBrickLog2;
      const int bx1 = std::min(i0 + 1, n.x - 1) >> AblationState::kBrickLog2;
      const int by1 = std::min(j0 + 1, n.y - 1) >> AblationState::kBrickLog2;
      const int bz1 = std::min(k0 + 1, n.z - 1) >> AblationState::kBrickLog2;
      if ((bx ^ bx1) | (by ^ by1) | (bz ^ bz1)) {
        markChanged({i0, j0, k0}, {i0 + 1, j0 + 1, k0 + 1});
      } else {  // one brick: the common case
        setVersion(std::size_t(bx) +
                   std::size_t(bricks.x) *
                       (std::size_t(by) + std::size_t(bricks.y) * std::size_t(bz)));
      }
    }
    return took;
  }

  static void gaussAxis(double p, int n, int r, double sigma, int& lo, int& hi, double* g,
                        double& sum) {
    const int c = std::clamp(int(std::floor(p + 0.5)), 0, n - 1);
    lo = std::max(0, c - r);
    hi = std::min(n - 1, c + r);
    sum = 0.0;
    for (int i = lo; i <= hi; ++i) {
      const double d = double(i) - p;
      g[i - lo] = std::exp(-d * d / (2.0 * sigma * sigma));
      sum += g[i - lo];
    }
  }

  template <class AlphaOf>
  inline double splatGaussian(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf) const {
    double gx[9], gy[9], gz[9];
    glm::ivec3 lo(0), hi(0);
    double sx = 0.0, sY = 0.0, sZ = 0.0;
    gaussAxis(p.x, n.x, kernel.radiusVoxels, kernel.sigmaVoxels, lo.x, hi.x, gx, sx);
    gaussAxis(p.y, n.y, kernel.radiusVoxels, kernel.sigmaVoxels, lo.y, hi.y, gy, sY);
    gaussAxis(p.z, n.z, kernel.radiusVoxels, kernel.sigmaVoxels, lo.z, hi.z, gz, sZ);
    const double norm = eRay / (sx * sY * sZ);  // weights normalised over in-grid voxels
    double took = 0.0;
    for (int k = lo.z; k <= hi.z; ++k) {
      const double wz = gz[k - lo.z] * norm;
      for (int j = lo.y; j <= hi.y; ++j) {
        const double wzy = wz * gy[j - lo.y];
        const std::size_t row = std::size_t(j) * sy + std::size_t(k) * sz;
        for (int i = lo.x; i <= hi.x; ++i) {
          took += absorb(row + std::size_t(i), wzy * gx[i - lo.x], alphaOf);
        }
      }
    }
    if (took > 0.0) {
      markChanged(lo, hi);
    }
    return took;
  }

  template <class AlphaOf>
  inline double splat(const glm::dvec3& p, double eRay, const AlphaOf& alphaOf) const {
    return kernel.type == SplatKernelType::Trilinear ? splatTrilinear(p, eRay, alphaOf)
                                                     : splatGaussian(p, eRay, alphaOf);
  }

  // Step layout along a clipped ray: nFull steps of stepMm, then one shorter step of remMm.
  struct Steps {
    std::int64_t full = 0;
    double remMm = 0.0;
  };
  [[nodiscard]] Steps stepsOf(const Clipped& c) const {
    const double len = c.tExit - c.tEnter;
    Steps s;
    s.full = std::int64_t(std::floor(len / stepMm));
    s.remMm = len - double(s.full) * stepMm;
    if (s.remMm < 1e-9 * stepMm) {
      s.remMm = 0.0;
    } else if (stepMm - s.remMm < 1e-9 * stepMm) {
      ++s.full;
      s.remMm = 0.0;
    }
    return s;
  }

  // The full steps of a trilinear march: the hot loop, with every pointer that the energy
  // stores could otherwise alias held in __restrict locals. Same arithmetic as absorb() and
  // splatTrilinear(), bit for bit. Returns true when the ray was cut off.
  bool fullStepsTrilinear(const Clipped& c, std::int64_t nSteps, double& e, double stopBelow,
                          RayResult& r) {
    T* __restrict en = energy;
    const std::uint8_t* __restrict cl = cls;
    const Material* __restrict mt = material;
    std::uint32_t* __restrict bv = brickVersion;
    const std::uint32_t ver = version;
    const double lx = double(n.x - 1), ly = double(n.y - 1), lz = double(n.z - 1);
    const std::size_t SY = sy, SZ = sz;
    const int BL = AblationState::kBrickLog2;
    const std::size_t nbx = std::size_t(bricks.x),
                      nbxy = std::size_t(bricks.x) * std::size_t(bricks.y);
    const double step = stepMm, t0 = c.tEnter;
    const glm::dvec3 p0 = c.p0, d = c.dir;
    const double keep = 1.0 - kReachTolerance;
    auto one = [&](std::size_t idx, double rec) -> double {
      const Material m = mt[cl[idx]];
      const T cap = T(m.capJ);
      const T ev = en[idx];
      if (!(ev < cap)) {
        return 0.0;
      }
      const double want = rec * m.alphaFull;
      const double room = double(cap) - double(ev);
      if (want >= room * keep) {
        en[idx] = cap;
        return room;
      }
      const T next = T(double(ev) + want);
      if (next >= cap) {
        en[idx] = cap;
        return room;
      }
      en[idx] = next;
      return double(next) - double(ev);
    };
    auto full = [this](std::uint8_t cc) { return alphaFull[cc]; };
    for (std::int64_t k = 0; k < nSteps; ++k) {
      const double t = t0 + (double(k) + 0.5) * step;
      const glm::dvec3 p = p0 + t * d;
      double took = 0.0;
      if (p.x >= 0.0 && p.y >= 0.0 && p.z >= 0.0 && p.x < lx && p.y < ly && p.z < lz) {
        const int i0 = int(p.x), j0 = int(p.y), k0 = int(p.z);
        const double fx = p.x - double(i0), fy = p.y - double(j0), fz = p.z - double(k0);
        const std::size_t base = std::size_t(i0) + std::size_t(j0) * SY + std::size_t(k0) * SZ;
        const double ex0 = (1.0 - fx) * e, ex1 = fx * e;
        const double wy0z0 = (1.0 - fy) * (1.0 - fz), wy1z0 = fy * (1.0 - fz);
        const double wy0z1 = (1.0 - fy) * fz, wy1z1 = fy * fz;
        took = one(base, wy0z0 * ex0);
        took += one(base + 1, wy0z0 * ex1);
        took += one(base + SY, wy1z0 * ex0);
        took += one(base + SY + 1, wy1z0 * ex1);
        took += one(base + SZ, wy0z1 * ex0);
        took += one(base + SZ + 1, wy0z1 * ex1);
        took += one(base + SZ + SY, wy1z1 * ex0);
        took += one(base + SZ + SY + 1, wy1z1 * ex1);
        if (took > 0.0) {
          const int bx = i0 >> BL, by = j0 >> BL, bz = k0 >> BL;
          if (((bx ^ ((i0 + 1) >> BL)) | (by ^ ((j0 + 1) >> BL)) | (bz ^ ((k0 + 1) >> BL))) != 0) {
            markChanged({i0, j0, k0}, {i0 + 1, j0 + 1, k0 + 1});
          } else {
            std::uint32_t& slot =
                bv[std::size_t(bx) + nbx * std::size_t(by) + nbxy * std::size_t(bz)];
            if (slot != ver) {  // write once per step: threads share these cache lines
              slot = ver;
            }
          }
        }
      } else {
        took = splatTrilinear(p, e, full);
      }
      r.absorbedJ += took;
      e -= took;
      ++r.steps;
      if (e < stopBelow || e <= 0.0) {
        r.cutoffJ =
            e;  // may be a rounding residue of a few ulp below zero; kept so the ledger closes
        return true;
      }
    }
    return false;
  }

  // Marches one ray; call on a per-ray copy (it caches the last marked brick box).
  RayResult march(const Ray& ray) {
    RayResult r;
    const double e0 = ray.energyJ;
    if (!(e0 > 0.0)) {
      return r;
    }
    const Clipped c = clip(grid, grid.worldToIndexMatrix(), ray);
    if (!c.hit()) {
      r.escapedJ = e0;
      return r;
    }
    const Steps s = stepsOf(c);
    const double stopBelow = cutoffFraction * e0;
    double e = e0;
    auto full = [this](std::uint8_t cl) { return alphaFull[cl]; };
    if (kernel.type == SplatKernelType::Trilinear) {
      if (fullStepsTrilinear(c, s.full, e, stopBelow, r)) {
        return r;
      }
    }
    for (std::int64_t k = kernel.type == SplatKernelType::Trilinear ? s.full : 0; k < s.full; ++k) {
      const double t = c.tEnter + (double(k) + 0.5) * stepMm;
      const double took = splat(c.p0 + t * c.dir, e, full);
      r.absorbedJ += took;
      e -= took;
      ++r.steps;
      if (e < stopBelow || e <= 0.0) {
        r.cutoffJ =
            e;  // may be a rounding residue of a few ulp below zero; kept so the ledger closes
        return r;
      }
    }
    if (s.remMm > 0.0) {
      const double rem = s.remMm;
      auto partial = [this, rem](std::uint8_t cl) { return -std::expm1(-mu[cl] * rem); };
      const double t = c.tEnter + double(s.full) * stepMm + 0.5 * rem;
      const double took = splat(c.p0 + t * c.dir, e, partial);
      r.absorbedJ += took;
      e -= took;
      ++r.steps;
      if (e < stopBelow || e <= 0.0) {
        r.cutoffJ = e;
        return r;
      }
    }
    r.escapedJ = e;
    return r;
  }

  // A superset of the bricks this ray's splats can touch (whatever its energy does), appended
  // to out. Coarse points every few voxels along the clipped segment; each covers the samples
  // within half a coarse step of it, dilated by the splat kernel's reach. A superset is all
  // the scheduler needs: a larger footprint only adds waiting, never a wrong order.
  // `seen[b] == stamp` marks bricks already listed for this ray (one stamp per ray).
  void footprint(const Ray& ray, std::vector<std::uint32_t>& out, std::vector<std::uint32_t>& seen,
                 std::uint32_t stamp) const {
    if (!(ray.energyJ > 0.0)) {
      return;
    }
    const Clipped c = clip(grid, grid.worldToIndexMatrix(), ray);
    if (!c.hit()) {
      return;
    }
    const double maxComp = std::max({std::abs(c.dir.x), std::abs(c.dir.y), std::abs(c.dir.z)});
    const double coarseT = 4.0 / maxComp;  // at most 4 voxels per axis between coarse points
    const double len = c.tExit - c.tEnter;
    const auto nCoarse = std::int64_t(std::ceil(len / coarseT));
    const double reach =
        kernel.type == SplatKernelType::Trilinear ? 1.0 : double(kernel.radiusVoxels) + 0.5;
    glm::dvec3 half;
    for (int a = 0; a < 3; ++a) {
      half[a] = std::abs(c.dir[a]) * 0.5 * coarseT + reach + 1e-9;
    }
    glm::ivec3 lastLo(-1), lastHi(-1);
    for (std::int64_t k = 0; k <= nCoarse; ++k) {
      const double t = std::min(c.tEnter + double(k) * coarseT, c.tExit);
      const glm::dvec3 p = c.p0 + t * c.dir;
      glm::ivec3 lo, hi;
      for (int a = 0; a < 3; ++a) {
        lo[a] =
            std::clamp(int(std::floor(p[a] - half[a])), 0, n[a] - 1) >> AblationState::kBrickLog2;
        hi[a] = std::clamp(int(std::floor(p[a] + half[a])) + 1, 0, n[a] - 1) >>
                AblationState::kBrickLog2;
      }
      if (lo == lastLo && hi == lastHi) {
        continue;
      }
      lastLo = lo;
      lastHi = hi;
      for (int z = lo.z; z <= hi.z; ++z) {
        for (int y = lo.y; y <= hi.y; ++y) {
          for (int x = lo.x; x <= hi.x; ++x) {
            const auto b = std::uint32_t(x + bricks.x * (y + bricks.y * z));
            if (seen[b] != stamp) {
              seen[b] = stamp;
              out.push_back(b);
            }
          }
        }
      }
    }
  }
};

}  // namespace

Ledger AblationState::deposit(std::span<const Ray> rays, const DepositionSettings& settings) {
  settings.validate();
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Ray& r = rays[i];
    if (!(r.energyJ >= 0.0) || !std::isfinite(r.energyJ)) {
      throw InputError("rays[" + std::to_string(i) + "].energyJ",
                       "must be finite and >= 0 J, got " + std::to_string(r.energyJ));
    }
    const double len = glm::length(r.direction);
    if (!std::isfinite(len) || std::abs(len - 1.0) > 1e-6) {
      throw InputError("rays[" + std::to_string(i) + "].direction", "must be a unit vector");
    }
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(r.originMm[a])) {
        throw InputError("rays[" + std::to_string(i) + "].originMm", "must be finite");
      }
    }
  }
  const Ledger step = precision_ == EnergyPrecision::Float
                          ? depositImpl(rays, settings, energyF_.data())
                          : depositImpl(rays, settings, energyD_.data());
  total_ += step;
  ++version_;
#ifdef ABLATE_CHECK_STATE_EVERY_STEP
  ABLATE_CHECK(allFinite());
  ABLATE_CHECK(std::isfinite(total_.imbalanceJ()));
#endif
  return step;
}

template <class T>
Ledger AblationState::depositImpl(std::span<const Ray> rays, const DepositionSettings& s,
                                  T* energy) {
  const Grid& g = grid();
  const double stepMm = s.stepMm > 0.0 ? s.stepMm : g.minSpacingMm();
  if (stepMm < 1e-3 * g.minSpacingMm()) {
    throw InputError("deposition.stepMm", "must be at least 1/1000 of the smallest voxel spacing");
  }
  std::vector<double> alphaFull(256);
  std::vector<Material> material(256);
  for (std::size_t c = 0; c < 256; ++c) {
    alphaFull[c] = -std::expm1(-muPerMm_[c] * stepMm);
    material[c] = {alphaFull[c], thresholdJ_[c]};
  }

  const Marcher<T> m{g,
                     g.size,
                     std::size_t(g.size.x),
                     std::size_t(g.size.x) * std::size_t(g.size.y),
                     classes_.data(),
                     energy,
                     muPerMm_.data(),
                     thresholdJ_.data(),
                     alphaFull.data(),
                     material.data(),
                     brickVersion_.data(),
                     version_ + 1,
                     bricks_,
                     s.kernel,
                     stepMm,
                     s.cutoffFraction};

  const std::size_t nRays = rays.size();
  std::vector<RayResult> results(nRays);
  // Few rays are not worth a thread team; any schedule gives the same bits.
  constexpr std::size_t kMinRaysPerThread = 128;
  auto sequential = [&] {
    for (std::size_t i = 0; i < nRays; ++i) {
      results[i] = Marcher<T>(m).march(rays[i]);
    }
  };
  if (s.threads == 1 || nRays < kMinRaysPerThread * std::size_t(s.threads)) {
    sequential();
  } else {
    // Footprints (parallel). Then, in ray order, each ray's predecessors: for every brick it
    // may touch, the last earlier ray that may touch it. A ray runs only once they are done;
    // since each of them waited for its own predecessors, every earlier ray sharing a brick
    // is done, which is all the sequential order requires.
    constexpr std::uint32_t kNone = ~std::uint32_t{0};
    std::vector<std::vector<std::uint32_t>> fp(nRays);
#pragma omp parallel num_threads(s.threads)
    {
      std::vector<std::uint32_t> seen(brickVersion_.size(), kNone);
#pragma omp for schedule(dynamic, 16)
      for (std::size_t i = 0; i < nRays; ++i) {
        m.footprint(rays[i], fp[i], seen, std::uint32_t(i));
      }
    }
    std::vector<std::uint32_t> lastRay(brickVersion_.size(), kNone);
    std::vector<std::uint32_t> lastWave(brickVersion_.size(), 0);
    std::vector<std::uint32_t> wave(nRays, 0);
    std::vector<std::size_t> predStart(nRays + 1, 0);
    std::vector<std::uint32_t> preds;
    std::vector<std::uint32_t> predSeen(nRays, kNone);  // predSeen[p] == i: p listed for ray i
    std::uint32_t nWaves = 0;
    for (std::size_t i = 0; i < nRays; ++i) {
      std::uint32_t w = 0;
      for (std::uint32_t b : fp[i]) {
        w = std::max(w, lastWave[b]);
        const std::uint32_t p = lastRay[b];
        if (p != kNone && predSeen[p] != std::uint32_t(i)) {
          predSeen[p] = std::uint32_t(i);
          preds.push_back(p);
        }
      }
      predStart[i + 1] = preds.size();
      ++w;
      for (std::uint32_t b : fp[i]) {
        lastWave[b] = w;
        lastRay[b] = std::uint32_t(i);
      }
      wave[i] = w;
      nWaves = std::max(nWaves, w);
    }
    if (std::size_t(nWaves) * 2 > nRays) {
      // Nearly every ray waits for the one before (a needle's rays share its tip): serial.
      sequential();
    } else {
      // Claim rays wave by wave (ray order inside a wave) so that predecessors are usually done.
      std::vector<std::size_t> start(std::size_t(nWaves) + 2, 0);
      for (std::size_t i = 0; i < nRays; ++i) {
        ++start[wave[i] + 1];
      }
      for (std::size_t w = 1; w < start.size(); ++w) {
        start[w] += start[w - 1];
      }
      std::vector<std::size_t> order(nRays);
      {
        std::vector<std::size_t> fill(start.begin(), start.end() - 1);
        for (std::size_t i = 0; i < nRays; ++i) {
          order[fill[wave[i]]++] = i;
        }
      }
      // Inside a wave the order is free (its rays are disjoint): interleave the two halves so
      // that rays claimed at the same time lie far apart and share no cache lines.
      for (std::uint32_t w = 1; w <= nWaves; ++w) {
        const std::size_t b = start[w], e = start[w + 1], half = (e - b + 1) / 2;
        std::vector<std::size_t> mixed;
        mixed.reserve(e - b);
        for (std::size_t k = 0; k < half; ++k) {
          mixed.push_back(order[b + k]);
          if (b + half + k < e) {
            mixed.push_back(order[b + half + k]);
          }
        }
        std::copy(mixed.begin(), mixed.end(), order.begin() + std::ptrdiff_t(b));
      }
      std::unique_ptr<std::atomic<bool>[]> done(new std::atomic<bool>[nRays]);
      for (std::size_t i = 0; i < nRays; ++i) {
        done[i].store(false, std::memory_order_relaxed);
      }
      std::atomic<std::size_t> next{0};
#pragma omp parallel num_threads(s.threads)
      {
        for (std::size_t k = next.fetch_add(1); k < nRays; k = next.fetch_add(1)) {
          const std::size_t r = order[k];
          for (std::size_t q = predStart[r]; q < predStart[r + 1]; ++q) {
            // Claimed earlier by a running thread: progress is guaranteed, so wait for it.
            for (int spin = 0; !done[preds[q]].load(std::memory_order_acquire); ++spin) {
              if (spin > 64) {
                std::this_thread::yield();
              }
            }
          }
          results[r] = Marcher<T>(m).march(rays[r]);
          done[r].store(true, std::memory_order_release);
        }
      }
    }
  }

  Ledger l;
  for (std::size_t i = 0; i < nRays; ++i) {
    l.emittedJ += rays[i].energyJ;
    l.absorbedJ += results[i].absorbedJ;
    l.escapedJ += results[i].escapedJ;
    l.cutoffJ += results[i].cutoffJ;
    l.raySteps += results[i].steps;
  }
  l.rays = nRays;
  return l;
}

}  // namespace ablate
