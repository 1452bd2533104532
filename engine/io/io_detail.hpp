#pragma once
// Internal to engine/io: readers that do not go through ITK.
#include <filesystem>

#include "ablate/tissue.hpp"

namespace ablate::io::detail {
// InVesalius project (.inv3): a gzip tar with main.plist and raw int16 matrix.dat.
HuVolume readInv3(const std::filesystem::path& path);
}  // namespace ablate::io::detail
