#pragma once
// Typed voxel storage on a Grid. The volume owns its voxels; samplers and walkers query it.
#include <cstddef>
#include <span>
#include <vector>

#include "ablate/error.hpp"
#include "ablate/grid.hpp"

namespace ablate {

template <class T>
class Volume {
 public:
  using value_type = T;
  Volume() = default;
  explicit Volume(const Grid& grid, T fill = T{}) : grid_(grid), data_(grid.voxelCount(), fill) {}
  Volume(const Grid& grid, std::vector<T> data) : grid_(grid), data_(std::move(data)) {
    ABLATE_CHECK_EQ(data_.size(), grid_.voxelCount());
  }

  [[nodiscard]] const Grid& grid() const { return grid_; }
  [[nodiscard]] std::size_t size() const { return data_.size(); }
  [[nodiscard]] T* data() { return data_.data(); }
  [[nodiscard]] const T* data() const { return data_.data(); }
  [[nodiscard]] std::span<T> values() { return data_; }
  [[nodiscard]] std::span<const T> values() const { return data_; }
  [[nodiscard]] T& operator[](std::size_t i) { return data_[i]; }
  [[nodiscard]] const T& operator[](std::size_t i) const { return data_[i]; }
  [[nodiscard]] T& at(int i, int j, int k) { return data_[grid_.linear(i, j, k)]; }
  [[nodiscard]] const T& at(int i, int j, int k) const { return data_[grid_.linear(i, j, k)]; }

 private:
  Grid grid_;
  std::vector<T> data_;
};

}  // namespace ablate
