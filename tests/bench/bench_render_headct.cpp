// The named VTK comparison case on the real Debian head CT (data/Cranium.inv3, 256×256×108),
// compiled only once ablate::io::readCt exists. Same framing as the synthetic head case.
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

#include "ablate/io.hpp"
#include "render_bench_scenes.hpp"

namespace {

using namespace ablate;
using namespace ablate::benchscenes;

// readCt may return the HU volume itself or a record holding it.
template <class T>
const HuVolume& huOf(const T& ct) {
  if constexpr (requires { ct.hu; })
    return ct.hu;
  else if constexpr (requires { ct.ct; })
    return ct.ct;
  else
    return ct;
}

BenchScene* headCt() {
  static std::unique_ptr<BenchScene> s = [] {
    const std::filesystem::path p = ABLATE_SOURCE_DIR "/data/Cranium.inv3";
    if (!std::filesystem::exists(p)) return std::unique_ptr<BenchScene>();
    const auto ct = io::readCt(p.string());
    return std::make_unique<BenchScene>(huOf(ct));
  }();
  return s.get();
}

void headLoop(benchmark::State& st, const render::TransferFunction& tf,
              bool scenarioDefaults = false) {
  BenchScene* sc = headCt();
  if (sc == nullptr) {
    st.SkipWithError("data/Cranium.inv3 not found (cmake/setup-debian.sh fetches it)");
    return;
  }
  render::VolumeRenderer r(sc->ct, *sc->state, tf);
  const render::Camera cam = benchCamera(sc->ct.grid());
  render::RenderSettings s = benchSettings(int(st.range(0)));
  // What a scenario renders unless it says otherwise (app/scenario.hpp): gradient mix and
  // charring on.
  s.gradientMix = s.charring = scenarioDefaults;
  r.render(cam, s);
  for (auto _ : st) benchmark::DoNotOptimize(r.render(cam, s).pixels.data());
  st.counters["frames_per_s"] =
      benchmark::Counter(double(st.iterations()), benchmark::Counter::kIsRate);
}
void BM_HeadCt_Cranium_Opaque(benchmark::State& st) {
  headLoop(st, render::TransferFunction::opaqueSurface());
}
void BM_HeadCt_Cranium_SemiTransparent(benchmark::State& st) {
  headLoop(st, render::TransferFunction::semiTransparent());
}

void BM_HeadCt_Cranium_SemiTransparent_ScenarioDefaults(benchmark::State& st) {
  headLoop(st, render::TransferFunction::semiTransparent(), true);
}

}  // namespace

BENCHMARK(BM_HeadCt_Cranium_Opaque)->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HeadCt_Cranium_SemiTransparent)
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HeadCt_Cranium_SemiTransparent_ScenarioDefaults)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
