#pragma once
// Small procedural scenes with exact geometry for the renderer tests (1 mm voxels, centred on
// the world origin; odd sizes put a voxel centre at the origin).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"
#include "ablate/render.hpp"
#include "ablate/tissue.hpp"

namespace ablate::testscenes {

inline Grid centredGrid(int n) {
  Grid g;
  g.size = {n, n, n};
  g.spacingMm = {1.0, 1.0, 1.0};
  g.originMm = glm::dvec3(-0.5 * double(n - 1));
  return g;
}

struct Scene {
  HuVolume ct;
  std::unique_ptr<AblationState> state;
};

// Concentric layers: HU 100 / 300 / 600 / 1000 from outside (r < 20 mm) to the core (r < 5);
// classes 1..4 (4 is the core, used as "tumour"), class 0 air at −1000 HU.
inline constexpr double kLayerHu[4] = {100.0, 300.0, 600.0, 1000.0};
inline constexpr double kLayerOuterMm[4] = {20.0, 15.0, 10.0, 5.0};
inline Scene layeredSphere(int n = 49, double muPerMm = 0.4, double thresholdJPerMl = 1000.0) {
  const Grid g = centredGrid(n);
  HuVolume ct(g, std::int16_t{-1000});
  ClassVolume cls(g, std::uint8_t{0});
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const double r = glm::length(g.indexToWorld(glm::dvec3(i, j, k)));
        for (int l = 3; l >= 0; --l) {
          if (r < kLayerOuterMm[l]) {
            ct.at(i, j, k) = std::int16_t(kLayerHu[l]);
            cls.at(i, j, k) = std::uint8_t(l + 1);
            break;
          }
        }
        // The outer surface blurred over 1 mm, as a CT's partial volume would.
        if (r >= kLayerOuterMm[0] - 0.5 && r < kLayerOuterMm[0] + 0.5) {
          ct.at(i, j, k) = std::int16_t(
              std::lround(kLayerHu[0] + (r - kLayerOuterMm[0] + 0.5) * (-1000.0 - kLayerHu[0])));
        }
      }
    }
  }
  TissueTable t;
  t.tissues.push_back({"air", 0.0, 0.0, false});
  for (int l = 0; l < 4; ++l) {
    t.tissues.push_back(
        {"layer" + std::to_string(l), muPerMm, thresholdJPerMl, false});
  }
  Scene s{std::move(ct), nullptr};
  s.state = std::make_unique<AblationState>(std::move(cls), t);
  return s;
}

// A soft cube (side 2·outerHalfMm, HU 40, class 1) holding a hard cube (side 2·innerHalfMm,
// HU 1000, class 2, absorption near zero and a high threshold) in air.
inline Scene hardCubeInSoftCube(int n = 48, double outerHalfMm = 18.0, double innerHalfMm = 6.0) {
  const Grid g = centredGrid(n);
  HuVolume ct(g, std::int16_t{-1000});
  ClassVolume cls(g, std::uint8_t{0});
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const glm::dvec3 p = glm::abs(g.indexToWorld(glm::dvec3(i, j, k)));
        const double m = std::max(p.x, std::max(p.y, p.z));
        if (m < innerHalfMm) {
          ct.at(i, j, k) = 1000;
          cls.at(i, j, k) = 2;
        } else if (m < outerHalfMm) {
          ct.at(i, j, k) = 40;
          cls.at(i, j, k) = 1;
        }
      }
    }
  }
  TissueTable t;
  t.tissues.push_back({"air", 0.0, 0.0, false});
  t.tissues.push_back({"soft", 0.3, 500.0, false});
  t.tissues.push_back({"hard", 0.001, 1.0e6, false});
  Scene s{std::move(ct), nullptr};
  s.state = std::make_unique<AblationState>(std::move(cls), t);
  return s;
}

// Soft tissue block (HU 40) filling all but a 4-voxel air rim; optional hard sphere (HU ramping
// smoothly from 1000 at its centre to 40 across its 2 mm rim, as a CT's partial volume would).
inline Scene softBlock(int n = 49, double hardSphereMm = 0.0) {
  const Grid g = centredGrid(n);
  HuVolume ct(g, std::int16_t{-1000});
  ClassVolume cls(g, std::uint8_t{0});
  const double half = 0.5 * double(n - 1) - 4.0;
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const glm::dvec3 p = g.indexToWorld(glm::dvec3(i, j, k));
        const glm::dvec3 a = glm::abs(p);
        if (std::max(a.x, std::max(a.y, a.z)) > half) {
          continue;
        }
        ct.at(i, j, k) = 40;
        cls.at(i, j, k) = 1;
        if (hardSphereMm > 0.0) {
          const double r = glm::length(p);
          const double f = std::clamp((hardSphereMm + 1.0 - r) / 2.0, 0.0, 1.0);
          if (f > 0.0) {
            ct.at(i, j, k) = std::int16_t(std::lround(40.0 + f * 960.0));
            if (f >= 0.5) {
              cls.at(i, j, k) = 2;
            }
          }
        }
      }
    }
  }
  TissueTable t;
  t.tissues.push_back({"air", 0.0, 0.0, false});
  t.tissues.push_back({"soft", 0.3, 500.0, false});
  t.tissues.push_back({"hard", 0.001, 1.0e6, false});
  Scene s{std::move(ct), nullptr};
  s.state = std::make_unique<AblationState>(std::move(cls), t);
  return s;
}

// A beam from +z straight down at (x, y).
inline ToolState toolAbove(double zMm, double xMm = 0.0, double yMm = 0.0) {
  ToolState t;
  t.tipMm = {xMm, yMm, zMm};
  t.orientation = orientationFromDirection({0.0, 0.0, -1.0});
  t.energyOn = true;
  return t;
}

// Colours that tell the layers apart: red, green, blue, white by HU.
inline render::TransferFunction layerTf() {
  render::TransferFunction tf;
  tf.baselineOverHu = {{-500.0, 0.0}, {0.0, 1.0}};
  tf.colorOverHu = {
      {100.0, {1, 0, 0}}, {300.0, {0, 1, 0}}, {600.0, {0, 0, 1}}, {1000.0, {1, 1, 1}}};
  tf.opacityOverDensity = {{0.3, 0.0}, {0.5, 1.0}};
  return tf;
}

// Orthographic view straight down the z axis (towards −z), `heightMm` tall.
inline render::Camera topView(double heightMm) {
  return render::Camera::orthographic({0.0, 0.0, 200.0}, {0.0, 0.0, 0.0}, {0.0, 1.0, 0.0},
                                      heightMm);
}

}  // namespace ablate::testscenes
