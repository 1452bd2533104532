#pragma once
// The one piecewise-linear evaluator: the transfer functions (baseline, colour and opacity)
// and ablate::PiecewiseLinear are all evaluated here.
#include <algorithm>
#include <vector>

#include <glm/vec3.hpp>

namespace ablate {

// y on the segment from (0, ya) to (dx, yb) at distance `along` from its start. A scalar is
// interpolated in double; a colour in float, with the segment fraction rounded to float once.
[[nodiscard]] inline double lerpSegment(double ya, double yb, double along, double dx) {
  return ya + (yb - ya) * along / dx;
}
[[nodiscard]] inline glm::vec3 lerpSegment(const glm::vec3& ya, const glm::vec3& yb, double along,
                                           double dx) {
  return ya + (yb - ya) * float(along / dx);
}

// The function through `points` (x strictly increasing, as xOf reads it; y as yOf reads it) at
// x, held constant beyond the first and last points; `empty` when there are no points.
template <class Point, class XOf, class YOf, class Y>
[[nodiscard]] Y evalPiecewiseLinear(const std::vector<Point>& points, double x, XOf xOf, YOf yOf,
                                    Y empty) {
  if (points.empty()) {
    return empty;
  }
  if (x <= xOf(points.front())) {
    return yOf(points.front());
  }
  if (x >= xOf(points.back())) {
    return yOf(points.back());
  }
  const auto it = std::upper_bound(points.begin(), points.end(), x,
                                   [&](double v, const Point& p) { return v < xOf(p); });
  const Point& a = *(it - 1);
  return lerpSegment(yOf(a), yOf(*it), x - xOf(a), xOf(*it) - xOf(a));
}

}  // namespace ablate
