// report.html (see report_html.hpp).
#include "report_html.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>

#include "ablate/error.hpp"
#include "report_html_internal.hpp"

namespace ablate::app {
namespace html {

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

std::string fmt(double v, Fmt f) {
  char buf[64];
  switch (f) {
    case Fmt::Shown: {
      const double a = std::abs(v);
      if (!(a >= 1e-3 && a < 1e9)) {  // 0, tiny, huge or not finite
        std::snprintf(buf, sizeof buf, "%.4g", v);
        return buf;
      }
      // Four significant digits, more for numbers of 10000 and above, never an exponent: a
      // reader compares 24000 J with 21538 J at a glance, not 2.4e+04 with 2.154e+04.
      const int decimals = std::max(0, 3 - int(std::floor(std::log10(a))));
      std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
      std::string out = buf;
      if (out.find('.') != std::string::npos) {
        out.erase(out.find_last_not_of('0') + 1);
        if (out.back() == '.') {
          out.pop_back();
        }
      }
      return out == "-0" ? "0" : out;
    }
    case Fmt::Tick: std::snprintf(buf, sizeof buf, "%g", v); break;
    case Fmt::Coord: std::snprintf(buf, sizeof buf, "%.1f", v); break;
    case Fmt::Exact: std::snprintf(buf, sizeof buf, "%.17g", v); break;
  }
  return buf;
}

std::string tagged(const nlohmann::json& report, const std::string& path, double scale,
                   const char* tag) {
  const std::string open = std::string("<") + tag;
  const std::string close = std::string("</") + tag + ">";
  const nlohmann::json* v = jsonAtPath(report, path);
  if (v == nullptr || v->is_null()) {
    return open + " data-key=\"" + escape(path) + "\" data-value=\"null\">–" + close;
  }
  if (v->is_string()) {
    return open + ">" + escape(v->get<std::string>()) + close;
  }
  if (v->is_boolean()) {
    return open + ">" + (v->get<bool>() ? "yes" : "no") + close;
  }
  if (!v->is_number()) {
    return open + ">" + escape(v->dump()) + close;
  }
  return open + " data-key=\"" + escape(path) + "\" data-value=\"" + escape(v->dump()) +
         "\" data-scale=\"" + fmt(scale, Fmt::Exact) + "\">" + fmt(v->get<double>() * scale) + close;
}

}  // namespace html

namespace {
using html::escape;
using html::Fmt;
using html::fmt;

std::string rgb(const glm::vec3& c) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", int(std::lround(255.0F * c.r)),
                int(std::lround(255.0F * c.g)), int(std::lround(255.0F * c.b)));
  return buf;
}

// An SVG plot frame: axes, ticks with their numbers, titles; maps data to the plot box.
struct PlotBox {
  double x0 = 70, y0 = 30, w = 560, h = 170;  // plot area in SVG units
  double xLo = 0, xHi = 1, yLo = 0, yHi = 1;
  [[nodiscard]] double px(double x) const { return x0 + (x - xLo) / (xHi - xLo) * w; }
  [[nodiscard]] double py(double y) const { return y0 + h - (y - yLo) / (yHi - yLo) * h; }
};
constexpr const char* kSvgOpen =
    "<svg class=\"plot\" viewBox=\"0 0 660 260\" width=\"660\" height=\"260\">\n";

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

// The legend above the plot box, one swatch and name per curve, left to right.
std::string legend(const PlotBox& b, const std::vector<TimelineCurve>& curves) {
  std::ostringstream o;
  double x = b.x0;
  for (const TimelineCurve& c : curves) {
    o << "<line x1=\"" << x << "\" y1=\"" << b.y0 - 11 << "\" x2=\"" << x + 22 << "\" y2=\""
      << b.y0 - 11 << "\" stroke-width=\"2\" stroke=\"" << rgb(c.color) << "\""
      << (c.dashed ? " stroke-dasharray=\"6 4\"" : "") << "/><text x=\"" << x + 28 << "\" y=\""
      << b.y0 - 7 << "\">" << escape(c.name) << "</text>\n";
    x += 28.0 + 6.5 * double(c.name.size()) + 24.0;  // about 6.5 units a character at 12 px
  }
  return o.str();
}

std::string timelinePanel(const TimelinePanel& p) {
  PlotBox b;
  double tMax = 0.0, yMin = 0.0, yMax = 0.0;
  for (const TimelineCurve& c : p.curves) {
    for (const double t : c.timeS) {
      tMax = std::max(tMax, t);
    }
    for (const double v : c.values) {
      yMin = std::min(yMin, v);
      yMax = std::max(yMax, v);
    }
  }
  // The time axis ends where the session ends; ticks past it are dropped.
  b.xHi = tMax > 0.0 ? tMax : 1.0;
  std::vector<double> xt = niceTicks(0.0, b.xHi);
  std::erase_if(xt, [&](double t) { return t > b.xHi * (1.0 + 1e-9); });
  const std::vector<double> yt = niceTicks(yMin, yMax > yMin ? yMax : yMin + 1.0);
  b.yLo = std::min(yt.front(), yMin);
  b.yHi = std::max(yt.back(), yMax);
  std::ostringstream o;
  o << kSvgOpen << axes(b, "time (s)", p.yLabel, xt, yt) << legend(b, p.curves);
  for (const TimelineCurve& c : p.curves) {
    o << "<polyline fill=\"none\" stroke-width=\"2\" stroke=\"" << rgb(c.color) << "\""
      << (c.dashed ? " stroke-dasharray=\"6 4\"" : "") << " points=\"";
    for (std::size_t i = 0; i < std::min(c.timeS.size(), c.values.size()); ++i) {
      o << fmt(b.px(c.timeS[i]), Fmt::Coord) << ',' << fmt(b.py(c.values[i]), Fmt::Coord) << ' ';
    }
    o << "\"/>\n";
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
  } bins[] = {{"below0", "m < 0 mm (residual tumour)", "#e61f1a"},
              {"0to" + m, "0 ≤ m < " + fmt(edge, Fmt::Tick) + " mm (insufficient)", "#ffa60d"},
              {"atLeast" + m, "m ≥ " + fmt(edge, Fmt::Tick) + " mm (complete)", "#26cc40"}};
  PlotBox b;
  b.yHi = 100.0;
  std::ostringstream o;
  o << kSvgOpen;
  o << axes(b, "local margin m of the tumour's surface", "share of the surface (%)", {},
            niceTicks(0, 100));
  const double bw = b.w / 3.0;
  for (int i = 0; i < 3; ++i) {
    const std::string path = std::string("score.marginHistogram.") + bins[i].key;
    const nlohmann::json* v = jsonAtPath(r, path);
    const double f = v != nullptr && v->is_number() ? v->get<double>() : 0.0;
    const double x = b.x0 + bw * i + 20;
    o << "<rect x=\"" << x << "\" y=\"" << b.py(100.0 * f) << "\" width=\"" << bw - 40
      << "\" height=\"" << b.y0 + b.h - b.py(100.0 * f) << "\" fill=\"" << bins[i].color << "\"/>\n";
    o << "<text x=\"" << x + (bw - 40) / 2 << "\" y=\"" << b.py(100.0 * f) - 4
      << "\" text-anchor=\"middle\">" << html::tagged(r, path, 100.0, "tspan") << " %</text>\n";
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

const char* kStyle = R"(body{font-family:sans-serif;margin:2em;max-width:1240px;color:#222}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.5em;border-bottom:1px solid #ccc}
h3{font-size:1em;margin-bottom:0.3em}.lead{max-width:50em}
.row{display:flex;flex-wrap:wrap;gap:1.5em;align-items:flex-start}
table.score{border-collapse:collapse;margin-bottom:0.5em}table.score td,table.score th{
border:1px solid #ccc;padding:3px 10px;text-align:left}table.score td[data-value]{
text-align:right;font-variant-numeric:tabular-nums}table.score tr.group th{background:#eef2f6}
p.outcome{padding:0.6em 1em;border-left:6px solid;max-width:50em}p.outcome.bad{
border-color:#e61f1a;background:#fdecea}p.outcome.warn{border-color:#ffa60d;background:#fff5e0}
p.outcome.good{border-color:#26cc40;background:#e9f8ec}
.figs{display:grid;grid-template-columns:repeat(auto-fill,minmax(340px,1fr));gap:1em}
figure{margin:0}figure img{width:100%;max-width:512px;border:1px solid #999}
.figs.wide{display:block}.figs.wide figure img{width:auto;max-width:100%}
figcaption{font-size:0.9em;color:#444}
svg.plot{max-width:100%;height:auto}svg.plot text{font-size:12px}
pre{background:#f4f4f4;padding:1em;overflow:auto;font-size:0.85em;white-space:pre-wrap;
overflow-wrap:anywhere})";

// The scenario's "description", or nothing when it has none (or is not JSON).
std::string scenarioDescription(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false, true);
  if (j.is_object() && j.contains("description") && j["description"].is_string()) {
    return j["description"].get<std::string>();
  }
  return "";
}

// The images, grouped under their sections' headings in the order the sections first appear.
std::string imageSections(const std::vector<HtmlImage>& images) {
  std::vector<std::string> order;
  const auto sectionOf = [](const HtmlImage& img) {
    return img.section.empty() ? std::string("Images") : img.section;
  };
  for (const HtmlImage& img : images) {
    if (std::find(order.begin(), order.end(), sectionOf(img)) == order.end()) {
      order.push_back(sectionOf(img));
    }
  }
  std::ostringstream o;
  for (const std::string& section : order) {
    o << "<h2>" << escape(section) << "</h2>\n";
    bool open = false;
    bool wide = false;
    for (const HtmlImage& img : images) {
      if (sectionOf(img) != section) {
        continue;
      }
      if (!open || img.wide != wide) {
        o << (open ? "</div>\n" : "") << "<div class=\"figs" << (img.wide ? " wide" : "")
          << "\">\n";
        open = true;
        wide = img.wide;
      }
      o << "<figure><img alt=\"" << escape(img.caption) << "\" src=\"data:image/png;base64,"
        << base64(readFile(img.png)) << "\"><figcaption>" << escape(img.caption)
        << "</figcaption></figure>\n";
    }
    o << "</div>\n";
  }
  return o.str();
}

}  // namespace

const nlohmann::json* jsonAtPath(const nlohmann::json& j, const std::string& path) {
  const nlohmann::json* cur = &j;
  std::size_t from = 0;
  while (from <= path.size()) {
    const std::size_t dot = path.find('.', from);
    const std::string key = path.substr(from, dot == std::string::npos ? std::string::npos : dot - from);
    if (cur->is_array()) {
      const bool digits = !key.empty() && key.find_first_not_of("0123456789") == std::string::npos;
      if (!digits || key.size() > 9 || std::stoul(key) >= cur->size()) {
        return nullptr;
      }
      cur = &(*cur)[std::stoul(key)];
    } else if (cur->is_object() && cur->contains(key)) {
      cur = &(*cur)[key];
    } else {
      return nullptr;
    }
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
  // Tick n is (first + n)·step: computed from an integer count, so no error accumulates.
  std::vector<double> t;
  const double first = std::floor(lo / step);
  for (int n = 0;; ++n) {
    const double v = (first + double(n)) * step;
    if (!(v <= hi + 1e-9 * step)) {
      break;
    }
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
  o << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
       "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>"
    << escape(title) << "</title>\n<style>" << kStyle << "</style></head><body>\n";
  o << "<h1>" << escape(title) << "</h1>\n";
  if (const std::string d = scenarioDescription(in.scenarioText); !d.empty()) {
    o << "<p class=\"lead\">" << escape(d) << "</p>\n";
  }
  if (const nlohmann::json* f = jsonAtPath(r, "scenario.file"); f != nullptr && f->is_string()) {
    o << "<p>Scenario file <code>" << escape(f->get<std::string>()) << "</code>";
    if (const nlohmann::json* h = jsonAtPath(r, "stateHash"); h != nullptr && h->is_string()) {
      o << ", state hash <code>" << escape(h->get<std::string>()) << "</code>";
    }
    o << ".</p>\n";
  }
  o << html::outcomeLine(r);
  o << "<div class=\"row\"><div><h2>Score</h2>\n" << html::scoreTable(r) << "</div>\n";
  if (const std::string h = marginHistogram(r); !h.empty()) {
    o << "<div><h2>Margin histogram</h2>\n" << h << "</div>\n";
  }
  o << "</div>\n";
  o << imageSections(in.images);
  if (!in.timeline.empty()) {
    o << "<h2>Timeline</h2>\n";
    for (const TimelinePanel& p : in.timeline) {
      o << timelinePanel(p);
    }
  }
  o << html::needleBlock(r) << html::thermalBlock(r) << html::physicsBlock(r);
  o << "<h2>Scenario</h2>\n<pre>" << escape(in.scenarioText) << "</pre>\n";
  o << "<details><summary>report.json</summary><pre>" << escape(r.dump(2)) << "</pre></details>\n";
  o << "</body></html>\n";
  return o.str();
}

}  // namespace ablate::app
