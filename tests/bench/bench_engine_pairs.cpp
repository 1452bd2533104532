// ablate_bench_engine_pairs: the deposition ratios the README reports, each from two
// configurations run alternately in one process (best of --rounds), because the speed of the
// shared VMs this project is measured on drifts by up to 2x within minutes and only numbers
// taken side by side compare. Same beams and tissue as ablate_bench_engine.
//   threads   2 threads against 1 through 256³, tool held still
//   moving    the same with the tool moved 0.5 mm every step
//   volumes   512×512×256 against 128³ per ray-step, 1 thread
// Usage: ablate_bench_engine_pairs [threads|moving|volumes ...] [--rounds N] [--mu PER_MM]
//        [--n VOXELS]
// --mu sets the tissue's attenuation (default 1e-4 per mm: every ray crosses the volume;
// 0.2 cuts them off after about 70 mm); --n sets the side of the cube threads and moving run
// through (default 256).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <string>
#include <vector>

#include "ablate/beam.hpp"
#include "ablate/deposition.hpp"
#include "bench_engine_cases.hpp"

using namespace ablate;

namespace {

using bench::BeamCase;
using bench::beams;
using bench::raysFor;

// ns per ray-step of one deposition step.
double timeStep(AblationState& st, const std::vector<Ray>& rays, int threads) {
  DepositionSettings ds;
  ds.threads = threads;
  const auto t0 = std::chrono::steady_clock::now();
  const Ledger l = st.deposit(rays, ds);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s * 1e9 / double(std::max<std::uint64_t>(l.raySteps, 1));
}

void threadPairs(int rounds, bool moving, double muPerMm, int side) {
  std::printf("%s: 2 threads against 1 through %d^3, tissue %g/mm (ns per ray-step, best of %d)\n",
              moving ? "moving" : "threads", side, muPerMm, rounds);
  const glm::ivec3 n{side, side, side};
  for (const BeamCase& b : beams()) {
    auto one = bench::softVolume(n, muPerMm);
    auto two = bench::softVolume(n, muPerMm);
    const auto rays = raysFor(b, n, 0.0);
    const auto shifted = raysFor(b, n, 0.5);
    double best1 = std::numeric_limits<double>::infinity(), best2 = best1;
    for (int r = 0; r < rounds; ++r) {
      const auto& rs = moving && (r % 2) == 1 ? shifted : rays;
      best1 = std::min(best1, timeStep(*one, rs, 1));
      best2 = std::min(best2, timeStep(*two, rs, 2));
    }
    std::printf("  %-12s 1 thread %6.1f  2 threads %6.1f  speed-up %.2fx  graphs built %llu, "
                "steps threaded %llu of %d, tasks per wave %.1f\n",
                b.name.c_str(), best1, best2, best1 / best2,
                static_cast<unsigned long long>(two->scheduler().graphBuilds()),
                static_cast<unsigned long long>(two->scheduler().threadedSteps()), rounds,
                two->scheduler().tasksPerWave());
  }
}

void volumePairs(int rounds, double muPerMm) {
  std::printf("volumes: 512x512x256 against 128^3, 1 thread, tissue %g/mm (ns per ray-step, best of %d)\n",
              muPerMm, rounds);
  const glm::ivec3 small{128, 128, 128}, large{512, 512, 256};
  auto s = bench::softVolume(small, muPerMm);
  auto l = bench::softVolume(large, muPerMm);
  for (const BeamCase& b : beams()) {
    const auto rs = raysFor(b, small, 0.0);
    const auto rl = raysFor(b, large, 0.0);
    double bestS = std::numeric_limits<double>::infinity(), bestL = bestS;
    for (int r = 0; r < rounds; ++r) {
      bestS = std::min(bestS, timeStep(*s, rs, 1));
      bestL = std::min(bestL, timeStep(*l, rl, 1));
    }
    std::printf("  %-12s 128^3 %6.1f  512x512x256 %6.1f  ratio %.2fx\n", b.name.c_str(), bestS, bestL,
                bestL / bestS);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int rounds = 7;
  double muPerMm = 1e-4;
  int side = 256;
  std::vector<std::string> what;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--rounds" && i + 1 < argc) {
      rounds = std::atoi(argv[++i]);
      if (rounds < 1) {
        std::fprintf(stderr, "ablate_bench_engine_pairs: --rounds must be >= 1, got %s\n", argv[i]);
        return 2;
      }
    } else if (a == "--mu" && i + 1 < argc) {
      muPerMm = std::atof(argv[++i]);
      if (!(muPerMm >= 0.0)) {
        std::fprintf(stderr, "ablate_bench_engine_pairs: --mu must be >= 0 (per mm), got %s\n", argv[i]);
        return 2;
      }
    } else if (a == "--n" && i + 1 < argc) {
      side = std::atoi(argv[++i]);
      if (side < 2) {
        std::fprintf(stderr, "ablate_bench_engine_pairs: --n must be >= 2 voxels, got %s\n", argv[i]);
        return 2;
      }
    } else if (a == "threads" || a == "moving" || a == "volumes") {
      what.push_back(a);
    } else {
      std::fprintf(stderr,
                   "ablate_bench_engine_pairs: unknown argument '%s' (expected threads, moving, "
                   "volumes, --rounds N, --mu PER_MM or --n VOXELS)\n",
                   a.c_str());
      return 2;
    }
  }
  if (what.empty()) {
    what = {"threads", "moving", "volumes"};
  }
  try {
    for (const std::string& w : what) {
      if (w == "volumes") {
        volumePairs(rounds, muPerMm);
      } else {
        threadPairs(rounds, w == "moving", muPerMm, side);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ablate_bench_engine_pairs: %s\n", e.what());
    return 1;
  }
  return 0;
}
