// The only ITK code of scoring: ITK's exact signed Euclidean distance transform (Maurer).
#include "distance_map.hpp"

#include <cstdint>
#include <memory>

#include <itkImage.h>
#include <itkSignedMaurerDistanceMapImageFilter.h>

#include "ablate/error.hpp"

namespace ablate::scoring_detail {

DistanceMap signedDistanceMm(const Mask& mask, const IndexBox& box, int threads) {
  ABLATE_CHECK(!box.empty());
  using InImage = itk::Image<std::uint8_t, 3>;
  using OutImage = itk::Image<float, 3>;
  const Grid& grid = mask.grid();
  const glm::ivec3 n = box.size();

  auto in = InImage::New();
  InImage::RegionType region;
  region.SetSize({{itk::SizeValueType(n.x), itk::SizeValueType(n.y), itk::SizeValueType(n.z)}});
  in->SetRegions(region);
  // Spacing only: with an orthonormal direction, physical distances do not depend on it.
  const double spacing[3] = {grid.spacingMm.x, grid.spacingMm.y, grid.spacingMm.z};
  in->SetSpacing(spacing);
  in->Allocate();
  in->FillBuffer(0);
  // The transform's sites are the mask's face-connected surface, not ITK's own (fully
  // connected, thicker) contour: a one-voxel-thin layer keeps margins within one voxel.
  std::uint8_t* buf = in->GetBufferPointer();
  const glm::ivec3 lo = glm::max(box.lo, glm::ivec3(0));
  const glm::ivec3 hi = glm::min(box.hi, grid.size - 1);
  auto inside = [&](int i, int j, int k) {
    return grid.contains(i, j, k) && mask.at(i, j, k) != 0;
  };
  for (int k = lo.z; k <= hi.z; ++k) {
    for (int j = lo.y; j <= hi.y; ++j) {
      for (int i = lo.x; i <= hi.x; ++i) {
        if (!inside(i, j, k)) {
          continue;
        }
        buf[box.linear({i, j, k})] = !inside(i - 1, j, k) || !inside(i + 1, j, k) ||
                                             !inside(i, j - 1, k) || !inside(i, j + 1, k) ||
                                             !inside(i, j, k - 1) || !inside(i, j, k + 1)
                                         ? 1
                                         : 0;
      }
    }
  }

  auto filter = itk::SignedMaurerDistanceMapImageFilter<InImage, OutImage>::New();
  filter->SetInput(in);
  filter->SetBackgroundValue(0);
  filter->SetUseImageSpacing(true);
  filter->SetSquaredDistance(false);
  filter->SetInsideIsPositive(false);
  if (threads > 0) {
    filter->SetNumberOfWorkUnits(itk::ThreadIdType(threads));
  }
  filter->Update();

  // ITK gives outside points their distance to the nearest surface voxel (exact, Maurer);
  // surface voxels are the zero level, and the mask's own voxels take the negative sign. The
  // values are fixed up in ITK's buffer, which the map then shares instead of copying.
  OutImage::Pointer out = filter->GetOutput();
  float* values = out->GetBufferPointer();
  for (int k = box.lo.z; k <= box.hi.z; ++k) {
    for (int j = box.lo.y; j <= box.hi.y; ++j) {
      for (int i = box.lo.x; i <= box.hi.x; ++i) {
        const std::size_t b = box.linear({i, j, k});
        const float d = buf[b] != 0 ? 0.0F : values[b];
        values[b] = inside(i, j, k) ? -d : d;
      }
    }
  }
  return {box, std::shared_ptr<const float>(values, [out](const float*) {})};
}

}  // namespace ablate::scoring_detail
