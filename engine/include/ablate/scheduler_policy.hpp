#pragma once
// The threaded deposition's tuning: when a step runs on several threads, how its rays are cut
// into tasks and which thread runs which. No field changes a bit of the result, only how fast
// it comes. docs/deposition-threading.md says how the values were chosen and what they gained.
#include <cstddef>
#include <string>

namespace ablate {

struct SchedulerPolicy {
  // Full steps of one ray per task (a segment); steps, >= 1.
  int segmentSteps = 32;
  // A graph with fewer tasks per wave (its bound on the speed-up) runs on one thread; >= 0.
  double minTasksPerWave = 4.0;
  // Fewer tasks per wave: thread i owns part i of every ray, else blocks of rays; >= 0, may be inf.
  double alongRaysBelowTasksPerWave = 16.0;
  // Rays moved: a new graph only if the last had this many tasks per wave; >= 0, inf: never.
  double rebuildMinTasksPerWave = 64.0;
  // One thread if these rays last marched less than this fraction of their graph's steps; [0, 1].
  double minLiveStepFraction = 0.5;
  // Fewer rays than this per thread: one thread, no graph; rays, >= 0.
  std::size_t minRaysPerThread = 128;
  // Rays per block of neighbouring rays one thread owns (blocks go round the threads); >= 1.
  std::size_t raysPerBlock = 64;
  // A thread may run any ready task among the next this many of a task list; tasks, >= 1.
  std::size_t lookAheadTasks = 64;
  // Passes that found no ready task before a waiting thread yields its core; passes, >= 0.
  int spinsBeforeYield = 64;
  // Largest gap between a footprint's coarse points, per axis; voxels, > 0.
  double footprintStrideVoxels = 4.0;
  // Rays per chunk a thread takes while the footprints are computed; rays, >= 1.
  int footprintRaysPerChunk = 16;

  // Throws InputError naming `where`.<field> for a value outside its range.
  void validate(const std::string& where) const;
};

}  // namespace ablate
