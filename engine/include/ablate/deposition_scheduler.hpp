#pragma once
// Who runs a deposition step's rays. The step itself (AblationState::deposit) only says what
// a ray's march is; the scheduler runs the rays one after another on the calling thread, or
// cuts them into segments and runs those on a team of threads in an order that gives the
// same bits (a task graph: docs/deposition-threading.md). It remembers, from step to step,
// the last graph it built and what the last step's rays did, which decide how the next
// step runs (SchedulerPolicy); none of it changes a bit of the state.
#include <cstdint>
#include <memory>
#include <vector>

#include "ablate/scheduler_policy.hpp"

namespace ablate {

struct DepositionSettings;

namespace detail {
struct TaskGraph;  // deposition/task_graph.hpp
class RayWork;     // deposition/ray_work.hpp
}  // namespace detail

class DepositionScheduler {
 public:
  // Marches every ray of `work` exactly once, with up to settings.threads threads; throws
  // InternalError if a scheduled task did not run.
  void run(detail::RayWork& work, const DepositionSettings& settings);

  // How many task graphs it has built: one per change of the rays' geometry (origins,
  // directions, which rays carry energy), of the grid step, the kernel's reach,
  // segmentSteps, minTasksPerWave or footprintStrideVoxels, except while a narrow graph's
  // tool keeps moving (rebuildMinTasksPerWave). A tool that stays put reuses its graph,
  // whatever its power.
  [[nodiscard]] std::uint64_t graphBuilds() const { return graphBuilds_; }
  // How many steps ran on more than one thread (the others on one: threads = 1, few rays, or
  // a rule of SchedulerPolicy).
  [[nodiscard]] std::uint64_t threadedSteps() const { return threadedSteps_; }
  // Tasks per wave (the bound on its speed-up) of the last graph built; 0 before any.
  [[nodiscard]] double tasksPerWave() const;

 private:
  // Whether this step runs on the graph (graph_ set for it) and whether the last step had
  // these rays.
  struct Decision {
    bool threaded = false;
    bool sameRaysAsLast = false;
  };
  Decision decide(const detail::RayWork& work, const DepositionSettings& settings);
  [[nodiscard]] bool diedEarly(const SchedulerPolicy& p) const;
  void runThreaded(detail::RayWork& work, const DepositionSettings& settings, bool sameRaysAsLast);

  std::shared_ptr<const detail::TaskGraph> graph_;  // the last one built
  std::uint64_t graphBuilds_ = 0;
  std::uint64_t threadedSteps_ = 0;
  std::uint64_t lastGeometry_ = 0;           // geometryKey() of the last threaded step's rays
  std::vector<std::uint32_t> lastRaySteps_;  // and the steps each of them marched
};

}  // namespace ablate
