// report.html (see report_html.hpp).
#include "report_html.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>

#include "ablate/error.hpp"

namespace ablate::app {
namespace {

std::string escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (const char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// Number formats: shown values (4 significant digits), tick labels, SVG coordinates, exact.
enum class Fmt { Shown, Tick, Coord, Exact };
std::string fmt(double v, Fmt f = Fmt::Shown) {
  char buf[64];
  switch (f) {
    case Fmt::Shown: std::snprintf(buf, sizeof buf, "%.4g", v); break;
    case Fmt::Tick: std::snprintf(buf, sizeof buf, "%g", v); break;
    case Fmt::Coord: std::snprintf(buf, sizeof buf, "%.1f", v); break;
    case Fmt::Exact: std::snprintf(buf, sizeof buf, "%.17g", v); break;
  }
  return buf;
}

std::string rgb(const glm::vec3& c) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", int(std::lround(255.0F * c.r)),
                int(std::lround(255.0F * c.g)), int(std::lround(255.0F * c.b)));
  return buf;
}


// A table cell showing the number at `path` times `scale`, tagged with the path, the exact
// JSON value and the scale so that a reader (or test) can trace it back to report.json.
std::string numberCell(const nlohmann::json& report, const std::string& path, double scale = 1.0) {
  const nlohmann::json* v = jsonAtPath(report, path);
  if (v == nullptr || v->is_null()) {
    return "<td data-key=\"" + escape(path) + "\" data-value=\"null\">–</td>";
  }
  if (!v->is_number()) {
    return "<td>" + escape(v->dump()) + "</td>";
  }
  const double x = v->get<double>();
  return "<td data-key=\"" + escape(path) + "\" data-value=\"" + escape(v->dump()) +
         "\" data-scale=\"" + fmt(scale, Fmt::Exact) + "\">" + fmt(x * scale) + "</td>";
}

struct Row {
  const char* label;
  std::string path;
  const char* unit;
  double scale;
};

std::string scoreTable(const nlohmann::json& r) {
  std::vector<Row> rows = {
      {"Tumour volume", "score.tumourMl", "mL", 1.0},
      {"Coverage", "score.coverage", "%", 100.0},
      {"Tumour ablated", "score.tumourAblatedMl", "mL", 1.0},
      {"Residual tumour", "score.residualTumourMl", "mL", 1.0},
      {"Minimal ablative margin", "score.minMarginMm", "mm", 1.0},
      {"Target margin", "score.marginMm", "mm", 1.0},
      {"Healthy tissue ablated", "score.healthyAblatedMl", "mL", 1.0},
      {"Ablation zone", "ablatedMl", "mL", 1.0},
      {"Energy emitted", "energy.emittedJ", "J", 1.0},
      {"Energy absorbed", "energy.absorbedJ", "J", 1.0},
      {"Energy escaped", "energy.escapedJ", "J", 1.0},
      {"Simulated time", "simulation.durationS", "s", 1.0},
  };
  if (jsonAtPath(r, "score.dice") != nullptr) {
    rows.push_back({"Dice against the planned zone", "score.dice", "", 1.0});
  }
  if (const nlohmann::json* st = jsonAtPath(r, "score.structures"); st != nullptr && st->is_object()) {
    for (const auto& [name, _] : st->items()) {
      rows.push_back({"Critical structure ablated", "score.structures." + name + ".ablatedMl", "mL", 1.0});
      rows.push_back({"Distance to the zone", "score.structures." + name + ".minDistanceMm", "mm", 1.0});
    }
  }
  std::ostringstream o;
  o << "<table class=\"score\"><tr><th>measure</th><th>value</th><th>unit</th></tr>\n";
  for (const Row& row : rows) {
    std::string label = row.label;
    const std::string prefix = "score.structures.";
    if (row.path.rfind(prefix, 0) == 0) {
      label += " (" + row.path.substr(prefix.size(), row.path.rfind('.') - prefix.size()) + ")";
    }
    o << "<tr><td>" << escape(label) << "</td>" << numberCell(r, row.path, row.scale) << "<td>"
      << row.unit << "</td></tr>\n";
  }
  o << "</table>\n";
  return o.str();
}

// Any other numeric sections (thermal, needle, ...) as key/value tables, as they stand.
std::string extraTables(const nlohmann::json& r) {
  std::ostringstream o;
  for (const char* section : {"thermal", "needle", "physics"}) {
    const nlohmann::json* s = jsonAtPath(r, section);
    if (s == nullptr || !s->is_object()) {
      continue;
    }
    o << "<h2>" << section << "</h2><table class=\"score\">\n";
    for (const auto& [key, value] : s->items()) {
      o << "<tr><td>" << escape(key) << "</td>";
      o << (value.is_number() ? numberCell(r, std::string(section) + "." + key)
                              : "<td>" + escape(value.dump()) + "</td>");
      o << "</tr>\n";
    }
    o << "</table>\n";
  }
  return o.str();
}

// An SVG plot frame: axes, ticks with their numbers, titles; maps data to the plot box.
struct PlotBox {
  double x0 = 70, y0 = 20, w = 560, h = 170;  // plot area in SVG units
  double xLo = 0, xHi = 1, yLo = 0, yHi = 1;
  [[nodiscard]] double px(double x) const { return x0 + (x - xLo) / (xHi - xLo) * w; }
  [[nodiscard]] double py(double y) const { return y0 + h - (y - yLo) / (yHi - yLo) * h; }
};

std::string axes(const PlotBox& b, const std::string& xLabel, const std::string& yLabel,
                 const std::vector<double>& xt, const std::vector<double>& yt) {
  std::ostringstream o;
  o << "<rect x=\"" << b.x0 << "\" y=\"" << b.y0 << "\" width=\"" << b.w << "\" height=\"" << b.h
    << "\" fill=\"none\" stroke=\"#555\"/>\n";
  for (const double t : xt) {
    o << "<line x1=\"" << b.px(t) << "\" y1=\"" << b.y0 + b.h << "\" x2=\"" << b.px(t) << "\" y2=\""
      << b.y0 + b.h + 5 << "\" stroke=\"#555\"/><text x=\"" << b.px(t) << "\" y=\"" << b.y0 + b.h + 18
      << "\" text-anchor=\"middle\">" << fmt(t, Fmt::Tick) << "</text>\n";
  }
  for (const double t : yt) {
    o << "<line x1=\"" << b.x0 - 5 << "\" y1=\"" << b.py(t) << "\" x2=\"" << b.x0 + b.w << "\" y2=\""
      << b.py(t) << "\" stroke=\"#ddd\"/><text x=\"" << b.x0 - 8 << "\" y=\"" << b.py(t) + 4
      << "\" text-anchor=\"end\">" << fmt(t, Fmt::Tick) << "</text>\n";
  }
  o << "<text x=\"" << b.x0 + b.w / 2 << "\" y=\"" << b.y0 + b.h + 36
    << "\" text-anchor=\"middle\">" << escape(xLabel) << "</text>\n";
  o << "<text transform=\"translate(16," << b.y0 + b.h / 2
    << ") rotate(-90)\" text-anchor=\"middle\">" << escape(yLabel) << "</text>\n";
  return o.str();
}

std::string timelinePanel(const TimelinePanel& p) {
  PlotBox b;
  double tMax = 0.0, yMin = 0.0, yMax = 0.0;
  for (const TimelineCurve& c : p.curves) {
    for (const double t : c.timeS) tMax = std::max(tMax, t);
    for (const double v : c.values) {
      yMin = std::min(yMin, v);
      yMax = std::max(yMax, v);
    }
  }
  const std::vector<double> xt = niceTicks(0.0, tMax > 0.0 ? tMax : 1.0);
  const std::vector<double> yt = niceTicks(yMin, yMax > yMin ? yMax : yMin + 1.0);
  b.xHi = std::max(xt.back(), tMax > 0.0 ? tMax : 1.0);
  b.yLo = std::min(yt.front(), yMin);
  b.yHi = std::max(yt.back(), yMax);
  std::ostringstream o;
  o << "<svg class=\"plot\" viewBox=\"0 0 660 250\" width=\"660\" height=\"250\">\n";
  o << axes(b, "time (s)", p.yLabel, xt, yt);
  int legendY = int(b.y0) + 14;
  for (const TimelineCurve& c : p.curves) {
    o << "<polyline fill=\"none\" stroke-width=\"2\" stroke=\"" << rgb(c.color) << "\" points=\"";
    for (std::size_t i = 0; i < std::min(c.timeS.size(), c.values.size()); ++i) {
      o << fmt(b.px(c.timeS[i]), Fmt::Coord) << ',' << fmt(b.py(c.values[i]), Fmt::Coord) << ' ';
    }
    o << "\"/>\n<text x=\"" << b.x0 + 10 << "\" y=\"" << legendY << "\" fill=\"" << rgb(c.color)
      << "\">" << escape(c.name) << "</text>\n";
    legendY += 16;
  }
  o << "</svg>\n";
  return o.str();
}

// The margin histogram as bars of the surface fractions, from report.json.
std::string marginHistogram(const nlohmann::json& r) {
  const nlohmann::json* h = jsonAtPath(r, "score.marginHistogram");
  if (h == nullptr || !h->is_object()) {
    return "";
  }
  const nlohmann::json* marginMm = jsonAtPath(r, "score.marginMm");
  const double edge = marginMm != nullptr && marginMm->is_number() ? marginMm->get<double>() : 5.0;
  // report.json's keys carry the margin rounded to an integer (report.cpp): 0to5, atLeast5.
  const std::string m = std::to_string(std::lround(edge));
  const struct {
    std::string key;
    std::string label;
    const char* color;
  } bins[] = {{"below0", "m < 0 (residual)", "#e61f1a"},
              {"0to" + m, "0 ≤ m < " + fmt(edge, Fmt::Tick) + " mm", "#ffa60d"},
              {"atLeast" + m, "m ≥ " + fmt(edge, Fmt::Tick) + " mm", "#26cc40"}};
  PlotBox b;
  b.yHi = 100.0;
  std::ostringstream o;
  o << "<svg class=\"plot\" viewBox=\"0 0 660 250\" width=\"660\" height=\"250\">\n";
  o << axes(b, "margin m(t) of the tumour's surface", "share of the surface (%)", {}, niceTicks(0, 100));
  const double bw = b.w / 3.0;
  for (int i = 0; i < 3; ++i) {
    const std::string path = std::string("score.marginHistogram.") + bins[i].key;
    const nlohmann::json* v = jsonAtPath(r, path);
    const double f = v != nullptr && v->is_number() ? v->get<double>() : 0.0;
    const double x = b.x0 + bw * i + 20;
    o << "<rect x=\"" << x << "\" y=\"" << b.py(100.0 * f) << "\" width=\"" << bw - 40
      << "\" height=\"" << b.y0 + b.h - b.py(100.0 * f) << "\" fill=\"" << bins[i].color << "\"/>\n";
    o << "<text x=\"" << x + (bw - 40) / 2 << "\" y=\"" << b.py(100.0 * f) - 4
      << "\" text-anchor=\"middle\" data-key=\"" << path << "\" data-value=\""
      << (v != nullptr ? escape(v->dump()) : "null") << "\" data-scale=\"100\">" << fmt(100.0 * f)
      << "</text>\n";
    o << "<text x=\"" << x + (bw - 40) / 2 << "\" y=\"" << b.y0 + b.h + 18
      << "\" text-anchor=\"middle\">" << escape(bins[i].label) << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

std::string readFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) {
    throw InputError(p.string(), "cannot read the image to embed in report.html");
  }
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

const char* kStyle = R"(body{font-family:sans-serif;margin:2em;max-width:1100px;color:#222}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.5em;border-bottom:1px solid #ccc}
table.score{border-collapse:collapse}table.score td,table.score th{border:1px solid #ccc;
padding:3px 10px;text-align:left}table.score td[data-value]{text-align:right}
figure{display:inline-block;margin:0.5em;vertical-align:top}figure img{max-width:520px;
image-rendering:auto;border:1px solid #999}svg.plot text{font-size:12px}
pre{background:#f4f4f4;padding:1em;overflow:auto;font-size:0.85em})";

}  // namespace

const nlohmann::json* jsonAtPath(const nlohmann::json& j, const std::string& path) {
  const nlohmann::json* cur = &j;
  std::size_t from = 0;
  while (from <= path.size()) {
    const std::size_t dot = path.find('.', from);
    const std::string key = path.substr(from, dot == std::string::npos ? std::string::npos : dot - from);
    if (!cur->is_object() || !cur->contains(key)) {
      return nullptr;
    }
    cur = &(*cur)[key];
    if (dot == std::string::npos) {
      break;
    }
    from = dot + 1;
  }
  return cur;
}

std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t v = std::uint32_t(std::uint8_t(bytes[i])) << 16;
    v |= n > 1 ? std::uint32_t(std::uint8_t(bytes[i + 1])) << 8 : 0;
    v |= n > 2 ? std::uint32_t(std::uint8_t(bytes[i + 2])) : 0;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += n > 1 ? k[(v >> 6) & 63] : '=';
    out += n > 2 ? k[v & 63] : '=';
  }
  return out;
}

std::vector<double> niceTicks(double lo, double hi, int target) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) {
    return {lo};
  }
  const double raw = (hi - lo) / double(std::max(target, 1));
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10.0 * mag;
  for (const double m : {1.0, 2.0, 5.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  std::vector<double> t;
  for (double v = std::floor(lo / step) * step; v <= hi + 1e-9 * step; v += step) {
    t.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  }
  if (t.back() < hi) {
    t.push_back(t.back() + step);
  }
  return t;
}

std::string renderHtmlReport(const HtmlReportInputs& in) {
  const nlohmann::json& r = in.report;
  const nlohmann::json* name = jsonAtPath(r, "scenario.name");
  const std::string title = name != nullptr && name->is_string() ? name->get<std::string>() : "Ablate run";
  std::ostringstream o;
  o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>"
    << escape(title) << "</title>\n<style>" << kStyle << "</style></head><body>\n";
  o << "<h1>" << escape(title) << "</h1>\n";
  if (const nlohmann::json* f = jsonAtPath(r, "scenario.file"); f != nullptr && f->is_string()) {
    o << "<p>Scenario file <code>" << escape(f->get<std::string>()) << "</code>";
    if (const nlohmann::json* h = jsonAtPath(r, "stateHash"); h != nullptr && h->is_string()) {
      o << ", state hash <code>" << escape(h->get<std::string>()) << "</code>";
    }
    o << ".</p>\n";
  }
  o << "<h2>Score</h2>\n" << scoreTable(r);
  o << "<h2>Margin histogram</h2>\n" << marginHistogram(r);
  if (!in.timeline.empty()) {
    o << "<h2>Timeline</h2>\n";
    for (const TimelinePanel& p : in.timeline) {
      o << timelinePanel(p);
    }
  }
  o << extraTables(r);
  if (!in.images.empty()) {
    o << "<h2>Images</h2>\n";
    for (const HtmlImage& img : in.images) {
      o << "<figure><img alt=\"" << escape(img.caption) << "\" src=\"data:image/png;base64,"
        << base64(readFile(img.png)) << "\"><figcaption>" << escape(img.caption)
        << "</figcaption></figure>\n";
    }
  }
  o << "<h2>Scenario</h2>\n<pre>" << escape(in.scenarioText) << "</pre>\n";
  o << "<details><summary>report.json</summary><pre>" << escape(r.dump(2)) << "</pre></details>\n";
  o << "</body></html>\n";
  return o.str();
}

}  // namespace ablate::app
