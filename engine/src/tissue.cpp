#include "ablate/tissue.hpp"

#include <algorithm>
#include <cmath>

#include "ablate/error.hpp"
#include "ablate/piecewise_linear.hpp"

namespace ablate {

void Tissue::validate(const std::string& where) const {
  if (!(attenuationPerMm >= 0.0) || !std::isfinite(attenuationPerMm)) {
    throw InputError(where + ".attenuationPerMm",
                     "must be finite and >= 0 per mm, got " + std::to_string(attenuationPerMm));
  }
  if (!(thresholdJPerMl >= 0.0) || !std::isfinite(thresholdJPerMl)) {
    throw InputError(where + ".thresholdJPerMl",
                     "must be finite and >= 0 J/mL, got " + std::to_string(thresholdJPerMl));
  }
}

int TissueTable::find(const std::string& name) const {
  for (std::size_t i = 0; i < tissues.size(); ++i) {
    if (tissues[i].name == name) {
      return int(i);
    }
  }
  return -1;
}

void TissueTable::validate(const std::string& where) const {
  if (tissues.empty()) {
    throw InputError(where, "needs at least one tissue (class 0)");
  }
  if (tissues.size() > 256) {
    throw InputError(where, "at most 256 tissues are supported");
  }
  for (std::size_t i = 0; i < tissues.size(); ++i) {
    tissues[i].validate(where + "[" + std::to_string(i) + "]");
  }
}

void TissueRules::validate(const std::string& where) const {
  table.validate(where + ".tissues");
  const int n = int(table.tissues.size());
  for (std::size_t i = 0; i < huRules.size(); ++i) {
    const auto& r = huRules[i];
    const std::string w = where + ".huRules[" + std::to_string(i) + "]";
    if (!(r.loHu <= r.hiHu)) {
      throw InputError(w + ".huRange", "needs lo <= hi");
    }
    if (r.tissue < 0 || r.tissue >= n) {
      throw InputError(w, "refers to an unknown tissue");
    }
  }
  for (const auto& [label, t] : labelRules) {
    if (t < 0 || t >= n) {
      throw InputError(where + ".labelRules[" + std::to_string(label) + "]",
                       "refers to an unknown tissue");
    }
  }
}

ClassVolume classify(const HuVolume& ct, const LabelVolume* labels, const TissueRules& rules) {
  rules.validate("tissues");
  if (labels != nullptr && !(labels->grid() == ct.grid())) {
    throw InputError("labels", "label map must share the CT grid (resample it first)");
  }
  // A 64 Ki-entry lookup over every int16 HU value: one load per voxel.
  std::vector<std::uint8_t> lut(65536, 0);
  for (int hu = -32768; hu <= 32767; ++hu) {
    for (const auto& r : rules.huRules) {
      if (double(hu) >= r.loHu && double(hu) <= r.hiHu) {
        lut[std::size_t(std::int32_t(hu) + 32768)] = std::uint8_t(r.tissue);
        break;
      }
    }
  }
  std::array<int, 256> labelLut{};
  labelLut.fill(-1);
  for (const auto& [label, t] : rules.labelRules) {
    if (label >= 0 && label < 256) {
      labelLut[std::size_t(label)] = t;
    }
  }

  ClassVolume out(ct.grid(), std::uint8_t{0});
  const std::size_t n = ct.size();
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t c = lut[std::size_t(std::int32_t(ct[i]) + 32768)];
    if (labels != nullptr) {
      const int t = labelLut[(*labels)[i]];
      if (t >= 0) {
        c = std::uint8_t(t);
      }
    }
    out[i] = c;
  }
  return out;
}

double PiecewiseLinear::operator()(double x) const {
  return evalPiecewiseLinear(
      points, x, [](const auto& p) { return p.first; }, [](const auto& p) { return p.second; },
      0.0);
}

}  // namespace ablate
