#pragma once
// Small builders shared by the engine tests.
#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"

namespace ablate::testing {

// A box of one homogeneous tissue (class 1) with spacing h mm; class 0 is vacuum.
inline AblationState homogeneousState(glm::ivec3 size, double spacingMm, double muPerMm,
                                      double thresholdJPerMl,
                                      EnergyPrecision precision = EnergyPrecision::Float,
                                      glm::dvec3 originMm = glm::dvec3(0.0)) {
  Grid g;
  g.size = size;
  g.spacingMm = glm::dvec3(spacingMm);
  g.originMm = originMm;
  TissueTable t;
  t.tissues.push_back(Tissue{"vacuum", 0.0, 0.0, false});
  t.tissues.push_back(Tissue{"tissue", muPerMm, thresholdJPerMl, false});
  return AblationState(ClassVolume(g, std::uint8_t{1}), t, precision);
}

inline ToolState poseAt(glm::dvec3 tipMm, glm::dvec3 direction) {
  ToolState s;
  s.tipMm = tipMm;
  s.orientation = orientationFromDirection(direction);
  s.energyOn = true;
  return s;
}

}  // namespace ablate::testing
