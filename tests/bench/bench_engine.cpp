// ablate_bench_engine: deposition throughput. Benchmarks are named
// BM_Deposit/<beam>/<volume>/threads:<n> and report ray_steps_per_s (splatted samples per
// second); BM_DepositMoving/<beam>/256x256x256/threads:<n> moves the tool between steps, so
// that the threaded deposition needs a new task graph every step (it builds one only where
// the last was wide enough, see DepositionSettings::rebuildMinTasksPerWave; schedule_builds
// counts them).
#include <sys/resource.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"

using namespace ablate;

namespace {

double peakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

// One soft tissue that attenuates little and never saturates, so every ray crosses the whole
// volume and the cost per step is measured at its steady state.
std::shared_ptr<AblationState> volumeOf(glm::ivec3 n) {
  static std::map<std::string, std::shared_ptr<AblationState>> cache;
  const std::string key = std::to_string(n.x) + "x" + std::to_string(n.y) + "x" + std::to_string(n.z);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  cache.clear();  // keep one large volume alive at a time
  Grid g;
  g.size = n;
  g.spacingMm = glm::dvec3(1.0);
  TissueTable t;
  t.tissues.push_back({"air", 0.0, 0.0, {0, 0, 0}, 0.0F, false});
  t.tissues.push_back({"soft", 1e-4, 1e9, {1, 1, 1}, 1.0F, false});
  auto st = std::make_shared<AblationState>(ClassVolume(g, std::uint8_t{1}), t);
  cache[key] = st;
  return st;
}

struct BeamCase {
  std::string name;
  BeamSpec spec;
  bool inside;  // needle: the tip sits in the volume's centre
};

std::vector<BeamCase> beams() {
  std::vector<BeamCase> v;
  for (int side : {64, 128}) {
    BeamSpec p;
    p.shape = ParallelBeam{ApertureShape::Square, 0.5 * (side - 1)};
    p.raySpacingMm = 1.0;
    v.push_back({"parallel" + std::to_string(side), p, false});
  }
  BeamSpec c;
  c.shape = ConeBeam{8.0, 20.0};
  c.raySpacingMm = 0.125;
  v.push_back({"cone", c, false});
  BeamSpec f;
  f.shape = FocusedBeam{40.0, 100.0};
  f.raySpacingMm = 0.6;
  v.push_back({"focused", f, false});
  BeamSpec nd;
  nd.shape = NeedleBeam{20.0};
  nd.rays = 16384;
  v.push_back({"needle", nd, true});
  return v;
}

// moving: the tool shifts by 0.5 mm between steps (a hand-held stylus), so the threaded
// deposition cannot keep its task graph.
void runDeposit(benchmark::State& state, const BeamCase& beam, glm::ivec3 n, int threads,
                bool moving) {
  auto st = volumeOf(n);
  const glm::dvec3 c = glm::dvec3(n - 1) * 0.5;
  ToolState pose;
  pose.orientation = orientationFromDirection({0.0, 0.0, 1.0});
  // Off the voxel lattice so every splat really spreads over eight voxels.
  pose.tipMm = beam.inside ? c + glm::dvec3(0.37, 0.21, 0.0) : glm::dvec3(c.x + 0.37, c.y + 0.21, -1.0);
  const auto rays = castRays(beam.spec, pose, 1.0);
  ToolState shifted = pose;
  shifted.tipMm.x += 0.5;
  const auto raysShifted = castRays(beam.spec, shifted, 1.0);
  DepositionSettings ds;
  ds.threads = threads;
  std::uint64_t steps = 0;
  const std::uint64_t builds0 = st->scheduleBuilds();
  bool odd = false;
  for (auto _ : state) {
    const Ledger l = st->deposit(moving && odd ? raysShifted : rays, ds);
    odd = !odd;
    steps += l.raySteps;
    benchmark::DoNotOptimize(l.absorbedJ);
  }
  state.counters["schedule_builds"] = double(st->scheduleBuilds() - builds0);
  state.counters["ray_steps_per_s"] = benchmark::Counter(double(steps), benchmark::Counter::kIsRate);
  state.counters["rays"] = double(rays.size());
  state.counters["peak_rss_MB"] = peakRssMb();
  state.counters["state_bytes_per_voxel"] = double(st->stateBytes()) / double(st->grid().voxelCount());
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::pair<std::string, glm::ivec3>> volumes = {
      {"128x128x128", {128, 128, 128}}, {"256x256x256", {256, 256, 256}}, {"512x512x256", {512, 512, 256}}};
  for (const auto& [vname, n] : volumes) {
    for (const BeamCase& b : beams()) {
      for (int threads : {1, 2}) {
        const std::string name = "BM_Deposit/" + b.name + "/" + vname + "/threads:" + std::to_string(threads);
        benchmark::RegisterBenchmark(
            name.c_str(),
            [b, n = n, threads](benchmark::State& s) { runDeposit(s, b, n, threads, false); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
      }
    }
  }
  // The same beams through 256³ with the tool moving between steps.
  for (const BeamCase& b : beams()) {
    for (int threads : {1, 2}) {
      const std::string name =
          "BM_DepositMoving/" + b.name + "/256x256x256/threads:" + std::to_string(threads);
      benchmark::RegisterBenchmark(name.c_str(),
                                   [b, threads](benchmark::State& s) {
                                     runDeposit(s, b, {256, 256, 256}, threads, true);
                                   })
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
