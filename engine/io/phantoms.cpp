// Procedural phantoms (paper Fig. 9a/9b, a liver case, a slab). Boundaries are smoothed with a
// logistic ramp of about one voxel so renderings and gradients behave like real CT.
#include "ablate/phantoms.hpp"

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>

#include "ablate/error.hpp"

namespace ablate::phantoms {
namespace {

constexpr double kAirHu = -1000.0;

Grid cubeGrid(int n, double spacingMm, const char* what) {
  if (n < 4 || n > 1024) {
    throw InputError(what, "sizeVoxels must be in 4..1024, got " + std::to_string(n));
  }
  if (!(spacingMm > 0.0) || !std::isfinite(spacingMm)) {
    throw InputError(what, "spacingMm must be > 0, got " + std::to_string(spacingMm));
  }
  Grid g;
  g.size = {n, n, n};
  g.spacingMm = glm::dvec3(spacingMm);
  g.originMm = glm::dvec3(-0.5 * double(n - 1) * spacingMm);  // centred on the world origin
  return g;
}

// 1 well inside (signed distance << 0), 0 well outside, 0.5 on the surface.
double inside(double signedDistMm, double widthMm) {
  return 1.0 / (1.0 + std::exp(signedDistMm / (0.25 * widthMm)));
}

std::int16_t hu(double v) {
  return std::int16_t(std::clamp(std::nearbyint(v), -32768.0, 32767.0));
}

// Signed distance to an axis-aligned box of half-size h centred at the origin.
double boxDistance(const glm::dvec3& p, double h) {
  const glm::dvec3 q = glm::abs(p) - glm::dvec3(h);
  const double outside = glm::length(glm::max(q, glm::dvec3(0.0)));
  return outside + std::min(std::max(q.x, std::max(q.y, q.z)), 0.0);
}

template <class F>
void fill(Phantom& ph, F&& f) {
  const Grid& g = ph.hu.grid();
  for (int k = 0; k < g.size.z; ++k) {
    for (int j = 0; j < g.size.y; ++j) {
      for (int i = 0; i < g.size.x; ++i) {
        const glm::dvec3 p = g.indexToWorld(glm::dvec3(i, j, k));
        auto [h, l] = f(p);
        ph.hu.at(i, j, k) = hu(h);
        ph.labels.at(i, j, k) = std::uint8_t(l);
      }
    }
  }
}

Phantom make(const Grid& g) {
  return {HuVolume(g, hu(kAirHu)), LabelVolume(g, 0), {}};
}

}  // namespace

Phantom layeredSphere(int sizeVoxels, int layers, double spacingMm) {
  const Grid g = cubeGrid(sizeVoxels, spacingMm, "phantom layered-sphere");
  if (layers < 1 || layers > 16) {
    throw InputError("phantom layered-sphere", "layers must be in 1..16");
  }
  Phantom ph = make(g);
  const double outerMm = 0.45 * double(sizeVoxels) * spacingMm;
  const double shellMm = outerMm / double(layers);
  const double edgeMm = spacingMm;
  // Layer l (0 = outermost) has HU 100 + 900·l/(layers-1): distinct and rising inward.
  auto layerHu = [&](int l) {
    return layers == 1 ? 100.0 : 100.0 + 900.0 * double(l) / double(layers - 1);
  };
  for (int l = 0; l < layers; ++l) {
    ph.labelNames[l + 1] = "layer" + std::to_string(l + 1);
  }
  fill(ph, [&](const glm::dvec3& p) {
    const double r = glm::length(p);
    double h = kAirHu;
    int label = 0;
    double prev = kAirHu;
    for (int l = 0; l < layers; ++l) {
      const double radius = outerMm - double(l) * shellMm;
      h += (layerHu(l) - prev) * inside(r - radius, edgeMm);
      prev = layerHu(l);
      if (r <= radius) {
        label = l + 1;
      }
    }
    return std::pair{h, label};
  });
  return ph;
}

Phantom hardCubeInSoftCube(int sizeVoxels, double spacingMm) {
  const Grid g = cubeGrid(sizeVoxels, spacingMm, "phantom hard-cube");
  Phantom ph = make(g);
  const double extentMm = double(sizeVoxels) * spacingMm;
  const double softHalf = 0.25 * extentMm;
  const double hardHalf = 0.125 * extentMm;
  ph.labelNames = {{1, "soft"}, {2, "hard"}};
  fill(ph, [&](const glm::dvec3& p) {
    const double ds = boxDistance(p, softHalf);
    const double dh = boxDistance(p, hardHalf);
    const double h =
        kAirHu + (40.0 - kAirHu) * inside(ds, spacingMm) + (1000.0 - 40.0) * inside(dh, spacingMm);
    const int label = dh <= 0.0 ? 2 : (ds <= 0.0 ? 1 : 0);
    return std::pair{h, label};
  });
  return ph;
}

Phantom liverPhantom(const LiverPhantomSpec& s) {
  const Grid g = cubeGrid(s.sizeVoxels, s.spacingMm, "phantom liver");
  if (!(s.tumourRadiusMm > 0.0) || !(s.vesselRadiusMm > 0.0) || !(s.vesselGapMm >= 0.0)) {
    throw InputError("phantom liver", "tumour and vessel radii must be > 0 and the gap >= 0");
  }
  Phantom ph = make(g);
  const double e = double(s.sizeVoxels) * s.spacingMm;  // extent in mm
  const glm::dvec3 bodyR(0.46 * e, 0.36 * e, 0.48 * e);
  const glm::dvec3 liverC(-0.12 * e, 0.0, 0.0);  // patient right (LPS: -x)
  const glm::dvec3 liverR(0.24 * e, 0.22 * e, 0.3 * e);
  const glm::dvec3 tumourC = liverC + glm::dvec3(0.02 * e, -0.03 * e, 0.04 * e);
  // Vessel along z, beside the tumour in +y, its wall `vesselGapMm` from the tumour surface.
  const glm::dvec2 vesselXy(tumourC.x,
                            tumourC.y + s.tumourRadiusMm + s.vesselGapMm + s.vesselRadiusMm);
  const double w = s.spacingMm;
  const double fatMm = 2.0 * s.spacingMm;
  if (s.tumourRadiusMm > 0.2 * e) {
    throw InputError("phantom liver", "tumour too large for the grid");
  }
  ph.labelNames = {{1, "body"}, {2, "liver"}, {3, "tumour"}, {4, "vessel"}};
  // Approximate signed distance to an ellipsoid in mm (exact for spheres).
  auto ellipsoid = [](const glm::dvec3& p, const glm::dvec3& c, const glm::dvec3& r) {
    const double q = glm::length((p - c) / r);
    return (q - 1.0) * std::min(r.x, std::min(r.y, r.z));
  };
  fill(ph, [&](const glm::dvec3& p) {
    const double dBody = ellipsoid(p, glm::dvec3(0.0), bodyR);
    const double dMuscle = dBody + fatMm;  // subcutaneous fat rim
    const double dLiver = ellipsoid(p, liverC, liverR);
    const double dTumour = glm::length(p - tumourC) - s.tumourRadiusMm;
    const double dVessel = glm::length(glm::dvec2(p.x, p.y) - vesselXy) - s.vesselRadiusMm;
    double h = kAirHu;
    h += (-100.0 - kAirHu) * inside(dBody, w);
    h += (40.0 + 100.0) * inside(dMuscle, w);
    h += (55.0 - 40.0) * inside(dLiver, w);
    h += (15.0 - 55.0) * inside(dTumour, w);
    // The vessel runs through the whole body; inside the liver it replaces liver and tumour.
    const double base = dTumour <= 0.0 ? 15.0 : (dLiver <= 0.0 ? 55.0 : 40.0);
    if (dBody <= 0.0) {
      h += (180.0 - base) * inside(dVessel, w);
    }
    int label = 0;
    if (dBody <= 0.0) {
      label = 1;
    }
    if (dBody <= 0.0 && dLiver <= 0.0) {
      label = 2;
    }
    if (dBody <= 0.0 && dTumour <= 0.0) {
      label = 3;
    }
    if (dBody <= 0.0 && dVessel <= 0.0) {
      label = 4;
    }
    return std::pair{h, label};
  });
  return ph;
}

Phantom slab(int sizeVoxels, double huValue, int airVoxels, double spacingMm) {
  const Grid g = cubeGrid(sizeVoxels, spacingMm, "phantom slab");
  if (airVoxels < 0 || airVoxels >= sizeVoxels) {
    throw InputError("phantom slab", "airVoxels must be in 0.." + std::to_string(sizeVoxels - 1));
  }
  if (!(huValue >= -1024.0 && huValue <= 3071.0)) {
    throw InputError("phantom slab", "hu must be in -1024..3071");
  }
  Phantom ph = make(g);
  ph.labelNames = {{1, "slab"}};
  for (int k = airVoxels; k < g.size.z; ++k) {
    for (int j = 0; j < g.size.y; ++j) {
      for (int i = 0; i < g.size.x; ++i) {
        ph.hu.at(i, j, k) = hu(huValue);
        ph.labels.at(i, j, k) = 1;
      }
    }
  }
  return ph;
}

}  // namespace ablate::phantoms
