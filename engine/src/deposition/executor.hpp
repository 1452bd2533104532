#pragma once
// Runs a task graph on a team of threads. Each thread owns a list of tasks in the graph's
// wave order (blocks of neighbouring rays, or part i of every ray); it may run any of its
// next lookAheadTasks tasks whose predecessors are done, and when none is ready it takes a
// ready one from another thread's window. Each task is claimed once (an atomic exchange)
// and runs only after its predecessors, so the bits are the sequential ones. Progress, for
// any owners: the earliest unfinished task in wave order has its predecessors done and heads
// its owner's window. Ends by checking that every task ran exactly once (InternalError).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>

#include "ablate/scheduler_policy.hpp"
#include "task_graph.hpp"

namespace ablate::detail {

// Runs segment `segment` of ray `ray` (`last`: the ray's final one).
using SegmentRunner = std::function<void(std::uint32_t ray, std::size_t segment, bool last)>;

// Who owns which task. alongRays: thread i owns part i of every ray, its live segments split
// evenly (those of `lastRaySteps`, the steps each ray marched the last time, when given;
// else all it has in the grid); otherwise blocks of raysPerBlock rays go round the threads.
struct Owners {
  bool alongRays = false;
  std::span<const std::uint32_t> lastRaySteps;  // per ray, or empty
};

void executeTaskGraph(const TaskGraph& graph, int threads, const SchedulerPolicy& policy,
                      const Owners& owners, const SegmentRunner& runSegment);

}  // namespace ablate::detail
