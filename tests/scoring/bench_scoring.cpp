// Scoring a 512×512×300 CT grid (0.8×0.8×1 mm): a 15 mm tumour in a 22 mm zone, or in a
// 100 mm zone (a large heat source), with critical structures. Rates are grid voxels per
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

// Arguments: zone radius in mm; 0, 1 or 2 structures (a vessel beside the zone, then one
// 200 mm away, whose exact distance needs a transform spanning both).
void BM_Score(benchmark::State& state) {
  const ablate::Grid g = ctGrid();
  const Mask tumour = sphereMask(g, {10, -5, 0}, 15.0);
  const Mask zone = sphereMask(g, {12, -4, 1}, double(state.range(0)));
  std::map<std::string, Mask> critical;
  if (state.range(1) >= 1) {
    critical.emplace("vessel", sphereMask(g, {45, 0, 0}, 6.0));
  }
  if (state.range(1) >= 2) {
    critical.emplace("far", sphereMask(g, {-150, 150, -100}, 10.0));
  }
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop idiom
    const ablate::Score s = ablate::scoreAblation(tumour, zone, critical);
    benchmark::DoNotOptimize(s.minMarginMm);
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(g.voxelCount()));
}

void BM_MarginShell(benchmark::State& state) {
  const ablate::Grid g = ctGrid();
  const Mask tumour = sphereMask(g, {10, -5, 0}, 15.0);
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the benchmark loop idiom
    benchmark::DoNotOptimize(ablate::marginShell(tumour, 5.0));
  }
  state.SetItemsProcessed(state.iterations() * std::int64_t(g.voxelCount()));
}
BENCHMARK(BM_Score)
    ->ArgsProduct({{22, 100}, {0, 1, 2}})
    ->ArgNames({"zoneMm", "structures"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_MarginShell)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
