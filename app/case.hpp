#pragma once
// The case a scenario describes, loaded: the CT (or phantom), its labels and planted lesions,
// the tissue classes per voxel, and which labels are scored. Read once per session.
#include <map>
#include <string>

#include "ablate/tissue.hpp"
#include "scenario.hpp"

namespace ablate::app {

struct Case {
  HuVolume ct;
  LabelVolume labels;
  std::map<int, std::string> labelNames;  // value -> name
  TissueRules rules;
  ClassVolume classes;
  int tumourLabel = 0;  // 0: no tumour scored
  int tumourClass = -1;
  std::map<std::string, int> criticalLabels;  // name -> value
};

// Loads everything a run needs; InputError names the scenario file and field on bad input.
[[nodiscard]] Case loadCase(const Scenario& scenario);
// The tissue rules for the given labels (preset, then the scenario's own rules).
[[nodiscard]] TissueRules buildTissueRules(const Scenario& scenario,
                                           const std::map<int, std::string>& labelNames);

}  // namespace ablate::app
