#pragma once
// report.html: the session report as one self-contained page (no external references, images
// embedded as data URIs, styles inline) that opens from a file in any browser. Every number
// it shows is read from the report.json object it is given; each shown number carries its
// JSON path and exact value (`data-key`, `data-value`) so a test can check one against the
// other.
#include <filesystem>
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

namespace ablate::app {

// One curve of the timeline plot; x is the simulated time in s.
struct TimelineCurve {
  std::string name;  // legend text, with its unit
  std::vector<double> timeS;
  std::vector<double> values;
  glm::vec3 color{0.2F, 0.6F, 0.2F};
  bool dashed = false;  // drawn dashed (a request, behind what was delivered)
};

// One plot panel: curves sharing a y axis.
struct TimelinePanel {
  std::string yLabel;  // axis title with unit, e.g. "coverage (%)"
  std::vector<TimelineCurve> curves;
};

struct HtmlImage {
  std::string caption;
  std::filesystem::path png;  // read and embedded; a missing file is an InputError
  std::string section{};  // the heading it is shown under ("Images" when empty); sections keep
                          // the order of their first image
  bool wide = false;      // shown at its own size, not in the grid (the margin map's two views)
};

// The implicit noexcept move reaches nlohmann::json's own noexcept move, whose invariant
// check clang-tidy cannot prove free of throws; nothing here throws.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct HtmlReportInputs {
  nlohmann::json report;     // what report.json holds
  std::string scenarioText;  // the scenario file as the user wrote it (its "description" is
                             // shown under the title)
  std::vector<TimelinePanel> timeline;
  std::vector<HtmlImage> images;  // slices, margin map, final frame, ...
};

[[nodiscard]] std::string renderHtmlReport(const HtmlReportInputs& inputs);

// The JSON value at a dotted path ("score.coverage", "score.structures.vessel.ablatedMl",
// "needle.scans.0.timeS": a number indexes an array), or null when any part is absent;
// report.html's data-key attributes are such paths.
[[nodiscard]] const nlohmann::json* jsonAtPath(const nlohmann::json& json, const std::string& path);

// Standard base64 (RFC 4648) of bytes, for data URIs.
[[nodiscard]] std::string base64(const std::string& bytes);

// "Nice" axis ticks covering [lo, hi]: about `target` multiples of 1, 2 or 5 × 10^k.
[[nodiscard]] std::vector<double> niceTicks(double lo, double hi, int target = 5);

}  // namespace ablate::app
