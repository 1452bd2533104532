// ablate_bench_render: frames per second of 512×512 renders (counter frames_per_s).
// Argument: thread count. Run e.g. ablate_bench_render --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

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

// Times frames of one view; the first frame, outside the timing, derives the volumes (and with
// a cut-away the focus codes).
void renderLoop(benchmark::State& st, BenchScene& sc, const render::TransferFunction& tf,
                const render::Overlays& o, const render::Camera& cam,
                const render::RenderSettings& s) {
  render::VolumeRenderer r(sc.ct, *sc.state, tf);
  r.render(cam, s, o);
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
// The benchmarks' view (benchCamera) at 512².
void renderLoop(benchmark::State& st, BenchScene& sc, const render::TransferFunction& tf,
                const render::Overlays& o = {}) {
  renderLoop(st, sc, tf, o, benchCamera(sc.ct.grid()), benchSettings(int(st.range(0))));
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
// The cut-away box of BM_Ct256_Cutaway: the ablated voxels' box grown by 7 voxels.
render::Overlays zoneCutaway(const BenchScene& sc) {
  const Grid& g = sc.ct.grid();
  glm::ivec3 lo(g.size), hi(-1);
  for (int k = 0; k < g.size.z; ++k) {
    for (int j = 0; j < g.size.y; ++j) {
      for (int i = 0; i < g.size.x; ++i) {
        if (sc.state->ablated(g.linear(i, j, k))) {
          lo = glm::min(lo, glm::ivec3(i, j, k));
          hi = glm::max(hi, glm::ivec3(i, j, k));
        }
      }
    }
  }
  render::Overlays o;
  o.cutaway.kind = render::CutawayKind::Box;
  o.cutaway.boxLo = glm::dvec3(lo) - 7.0;
  o.cutaway.boxHi = glm::dvec3(hi) + 7.0;
  return o;
}
void BM_Ct256_Cutaway(benchmark::State& st) {
  BenchScene& sc = ct256WithZone();
  st.counters["zone_ml"] = double(sc.state->ablatedCount()) * sc.ct.grid().voxelVolumeMl();
  renderLoop(st, sc, render::TransferFunction::opaqueSurface(), zoneCutaway(sc));
}

// The cut-away against the opaque frame, frame by frame, from one renderer of the same volumes:
// each iteration renders one frame of each, in turns (the order swapped every iteration), and
// keeps the ratio of their times; counter cut_over_opaque is the median of the ratios.
// Consecutive frames share the VM's speed of the moment, which drifts by several percent
// between the runs of separate cases, and one renderer's volumes share one memory layout:
// BM_Ct256_Opaque's, made apart, render the same frame (the same samples) up to ±1 % faster
// or slower for where they lie in memory.
void BM_Ct256_CutawayOverOpaque(benchmark::State& st) {
  BenchScene& sc = ct256WithZone();
  const render::Camera cam = benchCamera(sc.ct.grid());
  const render::RenderSettings s = benchSettings(int(st.range(0)));
  const render::Overlays cut = zoneCutaway(sc);
  render::VolumeRenderer r(sc.ct, *sc.state, render::TransferFunction::opaqueSurface());
  r.render(cam, s, cut);  // derive the volumes and the focus codes once, outside the timing
  using Clock = std::chrono::steady_clock;
  const auto timed = [&](const render::Overlays& o) {
    const Clock::time_point t0 = Clock::now();
    benchmark::DoNotOptimize(r.render(cam, s, o).pixels.data());
    return std::chrono::duration<double>(Clock::now() - t0).count();
  };
  std::vector<double> ratios;
  for (auto _ : st)  // NOLINT(clang-analyzer-deadcode.DeadStores): benchmark idiom
  {
    double opaqueS = 0.0, cutS = 0.0;
    if (ratios.size() % 2 == 0) {
      opaqueS = timed({});
      cutS = timed(cut);
    } else {
      cutS = timed(cut);
      opaqueS = timed({});
    }
    ratios.push_back(cutS / opaqueS);
  }
  std::sort(ratios.begin(), ratios.end());
  st.counters["cut_over_opaque"] = ratios.empty() ? 0.0 : ratios[ratios.size() / 2];
  st.counters["pairs"] = double(ratios.size());
}

// The cut's region alone: the cut-away frame's rays differ from the opaque frame's only where
// they pass through the box, about 2.5 % of the 512² frame, so a saving there is lost in the
// whole frame's noise. This pair renders just those rays, with and without the cut-away, in
// the same scene: the eye of BM_Ct256_Cutaway looking at the box's centre, the view the
// smallest square that holds the box's corners, at the 512² frame's angle per pixel.
void cutRegion(benchmark::State& st, bool cut) {
  BenchScene& sc = ct256WithZone();
  const Grid& g = sc.ct.grid();
  const render::Overlays box = zoneCutaway(sc);
  const render::Camera frame = benchCamera(g);
  const glm::dvec3 lo = box.cutaway.boxLo, hi = box.cutaway.boxHi;
  const glm::dvec3 centreMm = g.indexToWorld(0.5 * (lo + hi));
  const glm::dvec3 forward = glm::normalize(centreMm - frame.eyeMm);
  const glm::dvec3 right = glm::normalize(glm::cross(forward, frame.up));
  const glm::dvec3 up = glm::cross(right, forward);
  double tanHalf = 0.0;  // of the square's half side, seen from the eye
  for (int corner = 0; corner < 8; ++corner) {
    const glm::dvec3 d =
        g.indexToWorld(glm::dvec3((corner & 1) != 0 ? hi.x : lo.x, (corner & 2) != 0 ? hi.y : lo.y,
                                  (corner & 4) != 0 ? hi.z : lo.z)) -
        frame.eyeMm;
    const double depth = glm::dot(d, forward);
    tanHalf = std::max(
        {tanHalf, std::abs(glm::dot(d, right)) / depth, std::abs(glm::dot(d, up)) / depth});
  }
  render::RenderSettings s = benchSettings(int(st.range(0)));
  const double tanHalfFrame = std::tan(glm::radians(0.5 * frame.fovDeg));
  s.widthPx = s.heightPx = int(std::ceil(double(s.heightPx) * tanHalf / tanHalfFrame));
  const render::Camera cam = render::Camera::lookAt(frame.eyeMm, centreMm, frame.up,
                                                    glm::degrees(2.0 * std::atan(tanHalf)));
  st.counters["pixels"] = double(s.widthPx) * double(s.heightPx);
  renderLoop(st, sc, render::TransferFunction::opaqueSurface(), cut ? box : render::Overlays{}, cam,
             s);
}
void BM_Ct256_CutRegion_Opaque(benchmark::State& st) {
  cutRegion(st, false);
}
void BM_Ct256_CutRegion_Cutaway(benchmark::State& st) {
  cutRegion(st, true);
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
BENCHMARK(BM_Ct256_CutawayOverOpaque)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ct256_CutRegion_Opaque)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Ct256_CutRegion_Cutaway)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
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
