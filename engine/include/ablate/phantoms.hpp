#pragma once
// Procedural test volumes with labels, deterministic (no randomness), axis-aligned LPS grids
// centred on the world origin. Label 0 is background (air, -1000 HU) in every phantom.
#include <map>
#include <string>

#include "ablate/tissue.hpp"

namespace ablate::phantoms {

struct Phantom {
  HuVolume hu;
  LabelVolume labels;
  std::map<int, std::string> labelNames;  // label value -> name
};

// Paper Fig. 9a: a sphere of `layers` concentric shells of equal thickness (outer radius 45% of
// the extent), HU rising inward from 100 to 1000 with smooth (about one voxel wide) transitions.
// Labels 1..layers from outside in, named "layer1".."layerN".
Phantom layeredSphere(int sizeVoxels = 64, int layers = 4, double spacingMm = 1.0);

// Paper Fig. 9b: a soft cube (40 HU, half the extent wide, label 1 "soft") holding a hard cube
// (1000 HU, a quarter of the extent, label 2 "hard"), with smooth one-voxel boundaries.
Phantom hardCubeInSoftCube(int sizeVoxels = 64, double spacingMm = 1.0);

// Abdomen-like case: body ellipsoid (soft tissue 40 HU, fat rim -100 HU), liver ellipsoid
// (55 HU), a spherical tumour of `tumourRadiusMm` (15 HU, hypodense) in the liver, and one
// straight vessel (6 mm wide, 180 HU, contrast-enhanced) passing `vesselGapMm` from the tumour
// surface. Labels 1 "body", 2 "liver", 3 "tumour", 4 "vessel".
struct LiverPhantomSpec {
  int sizeVoxels = 96;
  double spacingMm = 1.5;
  double tumourRadiusMm = 12.0;
  double vesselGapMm = 5.0;
  double vesselRadiusMm = 3.0;
};
Phantom liverPhantom(const LiverPhantomSpec& spec = {});

// Homogeneous slab for validation: `hu` everywhere except the first `airVoxels` slices along
// index z (air, -1000 HU), with a sharp planar boundary so analytic depths apply exactly.
// Label 1 "slab".
Phantom slab(int sizeVoxels = 64, double hu = 50.0, int airVoxels = 0, double spacingMm = 1.0);

}  // namespace ablate::phantoms
