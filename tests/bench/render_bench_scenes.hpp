#pragma once
// CT-like synthetic volumes for the render benchmarks: an elliptic body with skin, fat, soft
// tissue with deterministic noise, an organ, a spine and a rib cage, in air.
#include <cmath>
#include <cstdint>
#include <memory>

#include "ablate/deposition.hpp"
#include "ablate/render.hpp"
#include "ablate/tissue.hpp"

namespace ablate::benchscenes {

inline TissueRules ctRules() {
  TissueRules r;
  r.table.tissues = {{"air", 0.0, 0.0, false},
                     {"fat", 0.05, 2000.0, false},
                     {"soft", 0.25, 1240.0, false},
                     {"bone", 0.02, 8000.0, false}};
  r.huRules = {{-1024.0, -400.0, 0}, {-399.0, -30.0, 1}, {-29.0, 199.0, 2}, {200.0, 3071.0, 3}};
  return r;
}

// n voxels with spacing mm; the body fills most of the field of view as in a clinical scan.
inline HuVolume ctLike(glm::ivec3 n, glm::dvec3 spacingMm) {
  Grid g;
  g.size = n;
  g.spacingMm = spacingMm;
  g.originMm = -0.5 * glm::dvec3(n - 1) * spacingMm;
  HuVolume ct(g, std::int16_t{-1000});
  const glm::dvec3 ext = 0.5 * glm::dvec3(n) * spacingMm;
  const double ax = 0.85 * ext.x, ay = 0.7 * ext.y;
  for (int k = 0; k < n.z; ++k)
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i) {
        const glm::dvec3 p = g.indexToWorld(glm::dvec3(i, j, k));
        const double e =
            std::sqrt((p.x / ax) * (p.x / ax) + (p.y / ay) * (p.y / ay));  // 1 at the skin
        const double depthMm = (1.0 - e) * ay;  // roughly mm below the skin
        if (depthMm < -1.0) continue;
        double hu = 0.0;
        if (depthMm < 1.0)
          hu = -1000.0 + (depthMm + 1.0) * 0.5 * 1040.0;  // partial volume at the skin
        else if (depthMm < 12.0)
          hu = -100.0;  // subcutaneous fat
        else
          hu = 40.0;
        const double ribR = std::sqrt(p.x * p.x / (0.8 * 0.8) + p.y * p.y / (0.75 * 0.75));
        if (std::abs(ribR - 0.8 * ay) < 4.0 && std::fmod(std::abs(p.z) + 200.0, 25.0) < 9.0)
          hu = 600.0;
        if (std::hypot(p.x, p.y - 0.55 * ay) < 14.0) hu = 700.0;  // spine
        const glm::dvec3 o = (p - glm::dvec3(-0.3 * ax, -0.1 * ay, 0.0)) /
                             glm::dvec3(0.35 * ax, 0.3 * ay, 0.4 * ext.z);
        if (glm::dot(o, o) < 1.0) hu = 60.0;  // liver-like organ
        // Deterministic noise (±15 HU) so the inner loop sees realistic, varying data.
        const std::uint32_t h = (std::uint32_t(i) * 73856093U) ^ (std::uint32_t(j) * 19349663U) ^
                                (std::uint32_t(k) * 83492791U);
        if (hu > -900.0) hu += double(int(h % 31U) - 15);
        ct.at(i, j, k) = std::int16_t(std::lround(hu));
      }
  return ct;
}

struct BenchScene {
  HuVolume ct;
  std::unique_ptr<AblationState> state;
  explicit BenchScene(HuVolume v) : ct(std::move(v)) {
    const TissueRules r = ctRules();
    state = std::make_unique<AblationState>(classify(ct, nullptr, r), r.table);
  }
};

// The view of the benchmarks: perspective from the front (anterior, −y in LPS), superior up,
// 30° field of view, the volume's bounding sphere filling the image height.
inline render::Camera benchCamera(const Grid& g) {
  return render::Camera::framing(g, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}, 30.0);
}

inline render::RenderSettings benchSettings(int threads) {
  render::RenderSettings s;
  s.widthPx = 512;
  s.heightPx = 512;
  s.stepVoxels = 1.0;  // unit sample distance, as the VTK reference
  s.shading = true;
  s.threads = threads;
  return s;
}

}  // namespace ablate::benchscenes
