// Scoring a 512×512×300 CT grid (0.8×0.8×1 mm): a 15 mm tumour in a 22 mm zone with two
// critical structures, and a 100 mm zone (a large heat source). Rates are grid voxels per
// second, so the distance transforms' bounding boxes show up as speed.
#include <map>
#include <string>

#include <benchmark/benchmark.h>

#include "ablate/scoring.hpp"
#include "scoring_support.hpp"

namespace {

using ablate::Mask;
using ablate::testing::centredGrid;
using ablate::testing::sphereMask;

ablate::Grid ctGrid() {
  return centredGrid({512, 512, 300}, {0.8, 0.8, 1.0});
}

void scoreCase(benchmark::State& state, double zoneMm) {
  const ablate::Grid g = ctGrid();
  const Mask tumour = sphereMask(g, {10, -5, 0}, 15.0);
  const Mask zone = sphereMask(g, {12, -4, 1}, zoneMm);
  const std::map<std::string, Mask> critical{{"vessel", sphereMask(g, {45, 0, 0}, 6.0)},
                                             {"far", sphereMask(g, {-150, 150, -100}, 10.0)}};
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop idiom
    const ablate::Score s = ablate::scoreAblation(tumour, zone, critical);
    benchmark::DoNotOptimize(s.minMarginMm);
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(g.voxelCount()));
}

void BM_ScoreTumourCase(benchmark::State& state) {
  scoreCase(state, 22.0);
}
void BM_ScoreLargeZone(benchmark::State& state) {
  scoreCase(state, 100.0);
}
void BM_MarginShell(benchmark::State& state) {
  const ablate::Grid g = ctGrid();
  const Mask tumour = sphereMask(g, {10, -5, 0}, 15.0);
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop idiom
    benchmark::DoNotOptimize(ablate::marginShell(tumour, 5.0));
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(g.voxelCount()));
}
BENCHMARK(BM_ScoreTumourCase)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_ScoreLargeZone)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MarginShell)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
