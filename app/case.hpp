#pragma once
// The case a scenario describes, loaded: the CT (or phantom), its labels and planted lesions,
// the tissue classes per voxel, and which labels are scored. Read once per session.
#include <map>
#include <string>
#include <vector>

#include "ablate/bioheat.hpp"

#include "ablate/tissue.hpp"
#include "scenario.hpp"

namespace ablate::app {

struct Case {
  HuVolume ct;
  LabelVolume labels;
  std::map<int, std::string> labelNames;  // value -> name
  TissueRules rules;
  std::vector<ThermalTissue> thermal;  // per tissue class, under physics.model "bioheat" only
  ClassVolume classes;
  int tumourLabel = 0;  // 0: no tumour scored
  int tumourClass = -1;
  std::map<std::string, int> criticalLabels;  // name -> value
};

// Loads everything a run needs; InputError names the scenario file and field on bad input.
[[nodiscard]] Case loadCase(const Scenario& scenario);
// The tissue rules for the given labels (preset, then the scenario's own rules) and, when
// `thermal` is given, each class's thermal properties (InputError naming the rule's
// .thermal where it has none).
[[nodiscard]] TissueRules buildTissueRules(const Scenario& scenario,
                                           const std::map<int, std::string>& labelNames,
                                           std::vector<ThermalTissue>* thermal = nullptr);

}  // namespace ablate::app
