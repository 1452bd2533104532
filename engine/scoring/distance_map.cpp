// The only ITK code of scoring: ITK's exact signed Euclidean distance transform (Maurer).
#include "distance_map.hpp"

#include <cstdint>
#include <vector>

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
  std::vector<std::uint8_t> insideMask(buf, buf + region.GetNumberOfPixels());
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
        const std::size_t b = box.linear({i, j, k});
        insideMask[b] = 1;
        buf[b] = !inside(i - 1, j, k) || !inside(i + 1, j, k) || !inside(i, j - 1, k) ||
                         !inside(i, j + 1, k) || !inside(i, j, k - 1) || !inside(i, j, k + 1)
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
  // surface voxels are the zero level, and the mask's own voxels take the negative sign.
  const float* values = filter->GetOutput()->GetBufferPointer();
  DistanceMap map{box, std::vector<float>(region.GetNumberOfPixels())};
  for (std::size_t b = 0; b < map.valuesMm.size(); ++b) {
    const float d = buf[b] != 0 ? 0.0F : values[b];
    map.valuesMm[b] = insideMask[b] != 0 ? -d : d;
  }
  return map;
}

}  // namespace ablate::scoring_detail
