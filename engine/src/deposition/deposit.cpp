// One deposition step: the inputs checked, the step's march set up (α per class, the
// kernels' tables) and handed to a scheduler, the ledger reduced in ray order.
#include <cmath>
#include <string>
#include <vector>

#include "ablate/deposition.hpp"
#include "ablate/error.hpp"
#include "ray_march.hpp"
#include "ray_work.hpp"

namespace ablate {

Ledger& Ledger::operator+=(const Ledger& o) {
  emittedJ += o.emittedJ;
  absorbedJ += o.absorbedJ;
  escapedJ += o.escapedJ;
  cutoffJ += o.cutoffJ;
  rays += o.rays;
  raySteps += o.raySteps;
  return *this;
}

void DepositionSettings::validate(const std::string& where) const {
  if (!(stepMm >= 0.0) || !std::isfinite(stepMm)) {
    throw InputError(
        where + ".stepMm",
        "must be finite and >= 0 mm (0: smallest voxel spacing), got " + std::to_string(stepMm));
  }
  if (!(cutoffFraction >= 0.0 && cutoffFraction < 1.0)) {
    throw InputError(where + ".cutoffFraction",
                     "must lie in [0, 1), got " + std::to_string(cutoffFraction));
  }
  if (threads < 1) {
    throw InputError(where + ".threads", "must be >= 1, got " + std::to_string(threads));
  }
  scheduling.validate(where + ".scheduling");
  if (kernel.type == SplatKernelType::Gaussian) {
    if (!(kernel.sigmaVoxels > 0.0) || !std::isfinite(kernel.sigmaVoxels)) {
      throw InputError(where + ".kernel.sigmaVoxels", "must be finite and > 0 voxels");
    }
    if (kernel.radiusVoxels < 1 || kernel.radiusVoxels > 4) {
      throw InputError(where + ".kernel.radiusVoxels",
                       "must lie in [1, 4] voxels, got " + std::to_string(kernel.radiusVoxels));
    }
  }
}

namespace {

void validateRays(std::span<const Ray> rays) {
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const Ray& r = rays[i];
    if (!(r.energyJ >= 0.0) || !std::isfinite(r.energyJ)) {
      throw InputError("rays[" + std::to_string(i) + "].energyJ",
                       "must be finite and >= 0 J, got " + std::to_string(r.energyJ));
    }
    const double len = glm::length(r.direction);
    if (!std::isfinite(len) || std::abs(len - 1.0) > 1e-6) {
      throw InputError("rays[" + std::to_string(i) + "].direction", "must be a unit vector");
    }
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(r.originMm[a])) {
        throw InputError("rays[" + std::to_string(i) + "].originMm", "must be finite");
      }
    }
  }
}

// One step's rays and their marches, as the scheduler runs them.
template <class T>
class StepWork final : public detail::RayWork {
 public:
  StepWork(std::span<const Ray> rays, const detail::MarchLayout& layout,
           const detail::Marcher<T>& marcher)
      : RayWork(rays, layout), marcher_(marcher), results_(rays.size()) {}

  void marchRay(std::size_t ray) override { results_[ray] = marcher_.march(rays()[ray]); }
  void beginSegments() override { marches_.resize(rays().size()); }
  void marchSegment(std::size_t ray, bool first, std::int64_t kEnd, bool last) override {
    marcher_.segment(marches_[ray], rays()[ray], first, kEnd, last);
    if (last) {
      results_[ray] = marches_[ray].r;
    }
  }
  [[nodiscard]] std::uint64_t stepsMarched(std::size_t ray) const override {
    return results_[ray].steps;
  }

  // The step's ledger, summed in ray order.
  [[nodiscard]] Ledger ledger() const {
    Ledger l;
    for (std::size_t i = 0; i < results_.size(); ++i) {
      l.emittedJ += rays()[i].energyJ;
      l.absorbedJ += results_[i].absorbedJ;
      l.escapedJ += results_[i].escapedJ;
      l.cutoffJ += results_[i].cutoffJ;
      l.raySteps += results_[i].steps;
    }
    l.rays = results_.size();
    return l;
  }

 private:
  detail::Marcher<T> marcher_;
  std::vector<detail::RayResult> results_;
  std::vector<detail::RayMarch> marches_;  // per ray, while it runs in segments
};

}  // namespace

Ledger AblationState::deposit(std::span<const Ray> rays, const DepositionSettings& settings) {
  return deposit(rays, settings, scheduler_);
}

Ledger AblationState::deposit(std::span<const Ray> rays, const DepositionSettings& settings,
                              DepositionScheduler& scheduler) {
  settings.validate();
  validateRays(rays);
  const Ledger step = precision_ == EnergyPrecision::Float
                          ? depositImpl(rays, settings, energyF_.data(), scheduler)
                          : depositImpl(rays, settings, energyD_.data(), scheduler);
  total_ += step;
  ++version_;
#ifdef ABLATE_CHECK_STATE_EVERY_STEP
  ABLATE_CHECK(allFinite());
  ABLATE_CHECK(std::isfinite(total_.imbalanceJ()));
#endif
  return step;
}

template <class T>
Ledger AblationState::depositImpl(std::span<const Ray> rays, const DepositionSettings& s, T* energy,
                                  DepositionScheduler& scheduler) {
  const Grid& g = grid();
  const double stepMm = s.stepMm > 0.0 ? s.stepMm : g.minSpacingMm();
  if (stepMm < 1e-3 * g.minSpacingMm()) {
    throw InputError("deposition.stepMm", "must be at least 1/1000 of the smallest voxel spacing");
  }
  std::vector<double> alphaFull(256);
  for (std::size_t c = 0; c < 256; ++c) {
    alphaFull[c] = -std::expm1(-muPerMm_[c] * stepMm);
  }
  const std::size_t sy = std::size_t(g.size.x);
  const detail::BrickMarks marks{brickVersion_.data(), version_ + 1, bricks_, g.size};
  const detail::Splatter<T> splatter{g.size,          sy,      sy * std::size_t(g.size.y),
                                     classes_.data(), energy,  thresholdJ_.data(),
                                     marks,           s.kernel};
  const detail::Marcher<T> marcher{splatter,           &g,     muPerMm_.data(),  alphaFull.data(),
                                   brickClass_.data(), stepMm, s.cutoffFraction, s.simd};
  StepWork<T> work(rays, detail::MarchLayout{&g, bricks_, s.kernel, stepMm}, marcher);
  scheduler.run(work, s);
  return work.ledger();
}

}  // namespace ablate
