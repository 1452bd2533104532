// The scheduling rules (SchedulerPolicy) and the scheduler's memory between steps.
#include "ablate/deposition_scheduler.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "ablate/deposition.hpp"
#include "ablate/error.hpp"
#include "executor.hpp"
#include "ray_work.hpp"
#include "task_graph.hpp"

namespace ablate {

using detail::TaskGraph;

void SchedulerPolicy::validate(const std::string& where) const {
  auto fail = [&where](const char* field, const std::string& problem) {
    throw InputError(where + "." + field, problem);
  };
  if (!(minTasksPerWave >= 0.0) || !std::isfinite(minTasksPerWave)) {
    fail("minTasksPerWave", "must be finite and >= 0, got " + std::to_string(minTasksPerWave));
  }
  if (!(rebuildMinTasksPerWave >= 0.0)) {
    fail("rebuildMinTasksPerWave", "must be >= 0 (infinity: never for a moving tool), got " +
                                       std::to_string(rebuildMinTasksPerWave));
  }
  if (!(alongRaysBelowTasksPerWave >= 0.0)) {
    fail("alongRaysBelowTasksPerWave", "must be >= 0 (infinity: always along the rays), got " +
                                           std::to_string(alongRaysBelowTasksPerWave));
  }
  if (!(minLiveStepFraction >= 0.0 && minLiveStepFraction <= 1.0)) {
    fail("minLiveStepFraction", "must be in [0, 1], got " + std::to_string(minLiveStepFraction));
  }
  if (segmentSteps < 1) {
    fail("segmentSteps", "must be >= 1, got " + std::to_string(segmentSteps));
  }
  if (raysPerBlock < 1) {
    fail("raysPerBlock", "must be >= 1");
  }
  if (lookAheadTasks < 1) {
    fail("lookAheadTasks", "must be >= 1");
  }
  if (spinsBeforeYield < 0) {
    fail("spinsBeforeYield", "must be >= 0, got " + std::to_string(spinsBeforeYield));
  }
  if (!(footprintStrideVoxels > 0.0) || !std::isfinite(footprintStrideVoxels)) {
    fail("footprintStrideVoxels",
         "must be finite and > 0 voxels, got " + std::to_string(footprintStrideVoxels));
  }
  if (footprintRaysPerChunk < 1) {
    fail("footprintRaysPerChunk", "must be >= 1, got " + std::to_string(footprintRaysPerChunk));
  }
}

double DepositionScheduler::tasksPerWave() const {
  return graph_ ? graph_->tasksPerWave : 0.0;
}

void DepositionScheduler::run(detail::RayWork& work, const DepositionSettings& settings) {
  const SchedulerPolicy& p = settings.scheduling;
  const std::size_t nRays = work.rays().size();
  // Few rays are not worth a thread team; any schedule gives the same bits.
  bool threaded = false;
  bool sameRaysAsLast = false;
  if (settings.threads > 1 && nRays >= p.minRaysPerThread * std::size_t(settings.threads)) {
    const Decision d = decide(work, settings);
    threaded = d.threaded;
    sameRaysAsLast = d.sameRaysAsLast;
  }
  if (threaded) {
    ++threadedSteps_;
    runThreaded(work, settings, sameRaysAsLast);
  } else {
    for (std::size_t i = 0; i < nRays; ++i) {
      work.marchRay(i);
    }
  }
  if (settings.threads > 1) {
    lastRaySteps_.resize(nRays);  // with lastGeometry_: this step's rays
    for (std::size_t i = 0; i < nRays; ++i) {
      lastRaySteps_[i] = std::uint32_t(
          std::min<std::uint64_t>(work.stepsMarched(i), std::numeric_limits<std::uint32_t>::max()));
    }
  }
}

// minLiveStepFraction: the last step with these rays marched little of the graph's steps.
bool DepositionScheduler::diedEarly(const SchedulerPolicy& p) const {
  const std::uint64_t marched =
      std::accumulate(lastRaySteps_.begin(), lastRaySteps_.end(), std::uint64_t{0});
  return double(marched) < p.minLiveStepFraction * double(graph_->coveredSteps);
}

// Keeps the last graph while it fits the rays; otherwise builds one if the tool held still
// for a step or the last graph was wide enough to pay for a new one every step
// (rebuildMinTasksPerWave), else the step runs on one thread without one.
DepositionScheduler::Decision DepositionScheduler::decide(const detail::RayWork& work,
                                                          const DepositionSettings& settings) {
  const SchedulerPolicy& p = settings.scheduling;
  const detail::MarchLayout& layout = work.layout();
  Decision d;
  if (graph_ && graph_->fits(work.rays(), layout, p)) {
    d.sameRaysAsLast = lastGeometry_ == graph_->geometry;
    lastGeometry_ = graph_->geometry;
  } else {
    const std::uint64_t key = detail::geometryKey(work.rays(), layout, p);
    const bool heldStill = key == lastGeometry_;
    lastGeometry_ = key;
    // Before the first graph there is no width to go by: taken as narrow.
    const double lastWidth = graph_ ? graph_->tasksPerWave : 0.0;
    if (!heldStill && lastWidth < p.rebuildMinTasksPerWave) {
      return d;  // the rays moved and the last graph was narrow: one thread, no graph
    }
    auto built = detail::buildTaskGraph(work.rays(), layout, p, settings.threads);
    built.geometry = key;
    graph_ = std::make_shared<const TaskGraph>(std::move(built));
    ++graphBuilds_;
    d.sameRaysAsLast = heldStill;
  }
  const bool shortRays = d.sameRaysAsLast && diedEarly(p);
  d.threaded = !shortRays && !graph_->serial;
  return d;
}

void DepositionScheduler::runThreaded(detail::RayWork& work, const DepositionSettings& settings,
                                      bool sameRaysAsLast) {
  const SchedulerPolicy& p = settings.scheduling;
  const TaskGraph& g = *graph_;
  detail::Owners owners;
  owners.alongRays = g.tasksPerWave < p.alongRaysBelowTasksPerWave;
  if (sameRaysAsLast && lastRaySteps_.size() == work.rays().size()) {
    owners.lastRaySteps = lastRaySteps_;
  }
  const auto segSteps = std::int64_t(g.segSteps);
  work.beginSegments();
  detail::executeTaskGraph(g, settings.threads, p, owners,
                           [&work, segSteps](std::uint32_t r, std::size_t sg, bool last) {
                             const std::int64_t kEnd =
                                 last ? std::numeric_limits<std::int64_t>::max()
                                      : std::int64_t(sg + 1) * segSteps;
                             work.marchSegment(r, sg == 0, kEnd, last);
                           });
}

}  // namespace ablate
