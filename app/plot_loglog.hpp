#pragma once
// Log-log scatter panels written as PNG (OpenImageIO draws the text): the speed-against-error
// plot of `ablate bench`, one panel per case, one curve per setting family, Pareto front marked.
#include <filesystem>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "plot.hpp"

namespace ablate::app {

struct LogLogCurve {
  std::string name;
  glm::vec3 color{0.0F};
  std::vector<PlotPoint> points;  // x, y > 0; joined in the order given
};

struct LogLogPanel {
  std::string title;
  std::vector<LogLogCurve> curves;
  std::vector<PlotPoint> front;  // Pareto front, joined by a black line, each point ringed
  std::vector<PlotPoint> knee;   // at most one point, drawn as a red cross
};

// Panels in a grid of `columns`; the legend lists the curve names of the first panel that has
// each name. Non-positive values are clamped to the panel's smallest positive value. Written
// atomically.
void writeLogLogPlot(const std::filesystem::path& file, const std::string& title,
                     const std::string& xLabel, const std::string& yLabel,
                     const std::vector<LogLogPanel>& panels, int columns = 3,
                     int panelWidthPx = 420, int panelHeightPx = 320);

}  // namespace ablate::app
