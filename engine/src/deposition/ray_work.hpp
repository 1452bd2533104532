#pragma once
// What a deposition step hands its scheduler: the rays, what their marches reach, and how
// to march one (whole, or a segment of it).
#include <cstddef>
#include <cstdint>
#include <span>

#include "ablate/beam.hpp"
#include "task_graph.hpp"

namespace ablate::detail {

class RayWork {
 public:
  RayWork(std::span<const Ray> rays, const MarchLayout& layout) : rays_(rays), layout_(layout) {}
  RayWork(const RayWork&) = delete;
  RayWork& operator=(const RayWork&) = delete;
  virtual ~RayWork() = default;

  [[nodiscard]] std::span<const Ray> rays() const { return rays_; }
  [[nodiscard]] const MarchLayout& layout() const { return layout_; }

  // Marches ray `ray` from its start to its end.
  virtual void marchRay(std::size_t ray) = 0;
  // Called once, on one thread, before the first marchSegment of a step.
  virtual void beginSegments() = 0;
  // Marches ray `ray`'s full steps up to kEnd, setting the march up when `first` and
  // completing it (the shorter last step, escape or cut-off) when `last`. A ray's segments
  // come in order; different rays' may run on different threads at once.
  virtual void marchSegment(std::size_t ray, bool first, std::int64_t kEnd, bool last) = 0;
  // After the step: the samples ray `ray` splatted.
  [[nodiscard]] virtual std::uint64_t stepsMarched(std::size_t ray) const = 0;

 private:
  std::span<const Ray> rays_;
  MarchLayout layout_;
};

}  // namespace ablate::detail
