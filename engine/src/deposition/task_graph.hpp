#pragma once
// The threaded deposition's task graph for one set of rays: tasks are the rays' segments of
// segmentSteps full steps, numbered in ray order, then segment order; each task's
// predecessors are its ray's previous segment and, for every brick its footprint may touch,
// the last earlier task whose footprint may touch it. Every brick therefore sees its updates
// in the sequential order, and tasks that share no brick commute exactly. The graph depends
// only on the rays' geometry, the grid and the step settings, so a tool that stays put keeps
// it from step to step, whatever its power.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"

namespace ablate::detail {

// What a march's reach depends on besides the ray.
struct MarchLayout {
  const Grid* grid = nullptr;
  glm::ivec3 bricks{0};  // brick counts
  SplatKernel kernel;
  double stepMm = 0.0;
};

struct TaskGraph {
  std::vector<Ray> rays;  // the geometry it was built for
  double stepMm = 0.0;
  SplatKernel kernel;
  std::int64_t segSteps = 0;
  double minTasksPerWave = 0.0;        // the policy it was built with
  double footprintStrideVoxels = 0.0;  // likewise
  std::size_t nTasks = 0;
  std::vector<std::size_t> taskBase;   // ray r's tasks: [taskBase[r], taskBase[r + 1])
  std::vector<std::uint32_t> taskRay;  // per task
  std::vector<std::size_t>
      predStart;  // task t's predecessors: preds[predStart[t] .. predStart[t + 1])
  std::vector<std::uint32_t> preds;
  std::vector<std::uint32_t> order;  // tasks by wave (a task's wave: 1 + its predecessors' latest)
  double tasksPerWave = 0.0;         // nTasks / waves: the bound on its speed-up
  std::uint64_t coveredSteps = 0;    // the steps its rays have inside the grid
  std::uint64_t geometry = 0;        // geometryKey() of the rays it was built for
  bool serial = false;               // too little parallelism: run sequentially

  // Whether this graph orders `rays` under these settings (their geometry as sameGeometry()
  // compares it).
  [[nodiscard]] bool fits(std::span<const Ray> r, const MarchLayout& layout,
                          const SchedulerPolicy& p) const;
};

// Rays' geometry as the graph sees it: footprints depend on where a ray goes and on whether
// it carries energy, not on how much.
[[nodiscard]] bool sameGeometry(const Ray& a, const Ray& b);

// A 64-bit digest of what a task graph depends on (what fits() compares). It only tells a
// tool that stayed put from one that moved; a collision costs time, never bits (fits()
// decides whether a graph is reused).
[[nodiscard]] std::uint64_t geometryKey(std::span<const Ray> rays, const MarchLayout& layout,
                                        const SchedulerPolicy& p);

// The graph for `rays`; footprints computed on `threads` threads.
[[nodiscard]] TaskGraph buildTaskGraph(std::span<const Ray> rays, const MarchLayout& layout,
                                       const SchedulerPolicy& p, int threads);

}  // namespace ablate::detail
