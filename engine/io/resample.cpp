// Nearest-neighbour label resampling through world coordinates (no ITK needed).
#include <cmath>
#include <sstream>

#include "ablate/error.hpp"
#include "ablate/io.hpp"

namespace ablate::io {

LabelVolume resampleNearest(const LabelVolume& src, const Grid& target, const std::string& where) {
  const Grid& sg = src.grid();
  if (sg == target) {
    return src;
  }
  // target index -> source continuous index is affine: p = M * ijk + t.
  const glm::dmat3 m = sg.worldToIndexMatrix() * target.indexToWorldMatrix();
  const glm::dvec3 t = sg.worldToIndex(target.originMm);
  LabelVolume out(target, std::uint8_t{0});
  std::size_t inside = 0;
  for (int k = 0; k < target.size.z; ++k) {
    for (int j = 0; j < target.size.y; ++j) {
      for (int i = 0; i < target.size.x; ++i) {
        const glm::dvec3 p = m * glm::dvec3(i, j, k) + t;
        // Round half up, consistently for negative values: floor(x + 0.5).
        const int si = int(std::floor(p.x + 0.5));
        const int sj = int(std::floor(p.y + 0.5));
        const int sk = int(std::floor(p.z + 0.5));
        if (!sg.contains(si, sj, sk)) {
          continue;
        }
        ++inside;
        out.at(i, j, k) = src.at(si, sj, sk);
      }
    }
  }
  if (inside == 0) {
    const auto a = sg.worldBounds();
    const auto b = target.worldBounds();
    std::ostringstream os;
    os << "label map grid does not overlap the CT grid (labels span [" << a[0].x << "," << a[0].y
       << "," << a[0].z << "]..[" << a[1].x << "," << a[1].y << "," << a[1].z << "] mm, CT ["
       << b[0].x << "," << b[0].y << "," << b[0].z << "]..[" << b[1].x << "," << b[1].y << ","
       << b[1].z << "] mm)";
    throw InputError(where, os.str());
  }
  return out;
}

}  // namespace ablate::io
