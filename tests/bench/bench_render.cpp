// ablate_bench_render: frames per second of 512×512 renders (counter frames_per_s).
// Argument: thread count. Run e.g. ablate_bench_render --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include "ablate/beam.hpp"
#include "render_bench_scenes.hpp"

namespace {

using namespace ablate;
using namespace ablate::benchscenes;

BenchScene& ct256() {
  static BenchScene s(ctLike({256, 256, 256}, {1.0, 1.0, 1.0}));
  return s;
}
BenchScene& headLike() {
  static BenchScene s(ctLike({256, 256, 108}, {0.957, 0.957, 1.5}));
  return s;
}

void renderLoop(benchmark::State& st, BenchScene& sc, const render::TransferFunction& tf,
                const render::Overlays& o = {}) {
  render::VolumeRenderer r(sc.ct, *sc.state, tf);
  const render::Camera cam = benchCamera(sc.ct.grid());
  const render::RenderSettings s = benchSettings(int(st.range(0)));
  r.render(cam, s, o);  // derive the volumes once, outside the timing
  std::uint64_t samples = 0;
  for (auto _ : st)  // NOLINT(clang-analyzer-deadcode.DeadStores): benchmark idiom
  {
    benchmark::DoNotOptimize(r.render(cam, s, o).pixels.data());
    samples += r.lastStats().samples;
  }
  st.counters["frames_per_s"] =
      benchmark::Counter(double(st.iterations()), benchmark::Counter::kIsRate);
  st.counters["samples_per_frame"] = double(samples) / double(st.iterations());
}

void BM_Ct256_Opaque(benchmark::State& st) {
  renderLoop(st, ct256(), render::TransferFunction::opaqueSurface());
}
void BM_Ct256_SemiTransparent(benchmark::State& st) {
  renderLoop(st, ct256(), render::TransferFunction::semiTransparent());
}
void BM_Ct256_NoEarlyTermination(benchmark::State& st) {
  renderLoop(st, ct256(), render::TransferFunction::noEarlyTermination());
}
void BM_HeadSynthetic_Opaque(benchmark::State& st) {
  renderLoop(st, headLike(), render::TransferFunction::opaqueSurface());
}
void BM_HeadSynthetic_SemiTransparent(benchmark::State& st) {
  renderLoop(st, headLike(), render::TransferFunction::semiTransparent());
}

// Focus and context: an RF zone burnt in the body's centre, seen through a cut-away box
// around it (the zone grown by 7 mm, as `ablate run` fits it with a 5 mm margin), the anatomy
// opaque around the cut. The zone is made once, outside the timing.
BenchScene& ct256WithZone() {
  static BenchScene s = [] {
    BenchScene sc(ctLike({256, 256, 256}, {1.0, 1.0, 1.0}));
    BeamSpec beam;
    beam.shape = NeedleBeam{20.0};
    beam.rays = 512;
    ToolState tool;
    tool.tipMm = {0.0, 0.0, -10.0};
    tool.orientation = orientationFromDirection({0.0, 0.0, -1.0});
    for (int i = 0; i < 10; ++i) {
      sc.state->deposit(castRays(beam, tool, 3000.0), DepositionSettings{});
    }
    return sc;
  }();
  return s;
}
void BM_Ct256_Cutaway(benchmark::State& st) {
  BenchScene& sc = ct256WithZone();
  const Grid& g = sc.ct.grid();
  glm::ivec3 lo(g.size), hi(-1);
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i)
        if (sc.state->ablated(g.linear(i, j, k))) {
          lo = glm::min(lo, glm::ivec3(i, j, k));
          hi = glm::max(hi, glm::ivec3(i, j, k));
        }
  render::Overlays o;
  o.cutaway.kind = render::CutawayKind::Box;
  o.cutaway.boxLo = glm::dvec3(lo) - 7.0;
  o.cutaway.boxHi = glm::dvec3(hi) + 7.0;
  st.counters["zone_ml"] = double(sc.state->ablatedCount()) * g.voxelVolumeMl();
  renderLoop(st, sc, render::TransferFunction::opaqueSurface(), o);
}

// One local ablation step (an RF needle at the body's front, 1 s at 60 W) per frame, then a
// full or an incremental frame with the camera fixed. The deposition is not timed.
void afterLocalStep(benchmark::State& st, bool incremental) {
  BenchScene sc(ctLike({256, 256, 256}, {1.0, 1.0, 1.0}));
  render::VolumeRenderer r(sc.ct, *sc.state, render::TransferFunction::opaqueSurface());
  const render::Camera cam = benchCamera(sc.ct.grid());
  const render::RenderSettings s = benchSettings(int(st.range(0)));
  r.render(cam, s);
  BeamSpec beam;
  beam.shape = NeedleBeam{10.0};
  beam.rays = 256;
  ToolState tool;
  tool.tipMm = {20.0, -70.0, 10.0};
  tool.orientation = orientationFromDirection({0.0, 1.0, 0.0});
  DepositionSettings ds;
  ds.threads = int(st.range(0));
  std::size_t tiles = 0, pixels = 0, updated = 0, changed = 0;
  std::uint64_t voxels = 0;
  for (auto _ : st)  // NOLINT(clang-analyzer-deadcode.DeadStores): benchmark idiom
  {
    st.PauseTiming();
    sc.state->deposit(castRays(beam, tool, 60.0), ds);
    st.ResumeTiming();
    if (incremental) {
      benchmark::DoNotOptimize(r.renderIncremental(cam, s).pixels.data());
    } else {
      benchmark::DoNotOptimize(r.render(cam, s).pixels.data());
    }
    tiles += r.lastStats().tilesRendered;
    pixels += r.lastStats().pixelsRendered;
    voxels += r.lastStats().voxelsDerived;
    updated += r.lastStats().bricksUpdated;
    changed += r.lastStats().bricksChanged;
  }
  st.counters["bricks_updated"] = double(updated) / double(st.iterations());
  st.counters["bricks_changed"] = double(changed) / double(st.iterations());
  st.counters["frames_per_s"] =
      benchmark::Counter(double(st.iterations()), benchmark::Counter::kIsRate);
  st.counters["tiles_per_frame"] = double(tiles) / double(st.iterations());
  st.counters["pixels_per_frame"] = double(pixels) / double(st.iterations());
  st.counters["voxels_derived"] = double(voxels) / double(st.iterations());
  st.counters["ablated_ml"] = double(sc.state->ablatedCount()) * sc.ct.grid().voxelVolumeMl();
}
void BM_Ct256_FullAfterLocalStep(benchmark::State& st) {
  afterLocalStep(st, false);
}
void BM_Ct256_IncrementalAfterLocalStep(benchmark::State& st) {
  afterLocalStep(st, true);
}

}  // namespace

BENCHMARK(BM_Ct256_Opaque)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ct256_Cutaway)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ct256_SemiTransparent)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ct256_NoEarlyTermination)
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ct256_FullAfterLocalStep)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ct256_IncrementalAfterLocalStep)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HeadSynthetic_Opaque)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HeadSynthetic_SemiTransparent)
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
