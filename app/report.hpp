#pragma once
// What `ablate run` reports: the clinical score of a state, report.json's content and the
// summary printed on the terminal. `ablate view` shows the same score object.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "ablate/deposition.hpp"
#include "ablate/scoring.hpp"
#include "case.hpp"
#include "scenario.hpp"

namespace ablate::app {

class Session;

// Hex digest of an energy volume's bytes as reported in report.json's stateHash.
[[nodiscard]] std::string hexHash(std::uint64_t h);

// The clinical score of a state, as `ablate run` reports it.
[[nodiscard]] Score scoreState(const Scenario& s, const Case& c, const AblationState& state);
// report.json's "score" object for a score.
[[nodiscard]] nlohmann::json scoreJson(const Scenario& s, const Score& score);

// How long a run took, for report.json's "timing".
struct RunTiming {
  double depositMsPerStep = 0.0;
  double renderMsPerFrame = 0.0;
  int threads = 1;
  double wallS = 0.0;
};

// report.json (all but "outputs") for a session at its end.
[[nodiscard]] nlohmann::json reportJson(const Session& session, const Score& score,
                                        const RunTiming& timing);
// The lines `ablate run` prints; `report` names report.json and `moreFiles` the files beside it
// (no line when not written).
[[nodiscard]] std::string summaryText(const Session& session, const Score& score, int threads,
                                      const std::optional<std::filesystem::path>& report,
                                      std::size_t moreFiles);

}  // namespace ablate::app
