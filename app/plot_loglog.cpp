#include "plot_loglog.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include "ablate/error.hpp"

namespace ablate::app {
namespace {
namespace OIIO = OIIO_NAMESPACE;

struct Canvas {
  OIIO::ImageBuf img;
  void dot(int x, int y, const float* c) { img.setpixel(x, y, c, 3); }
  void line(double x0, double y0, double x1, double y1, const float* c, int width = 1,
            int dashPx = 0) {
    const int n = int(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
    for (int i = 0; i <= n; ++i) {
      if (dashPx > 0 && (i / dashPx) % 2 == 1) {
        continue;
      }
      const double t = double(i) / double(n);
      const int x = int(std::lround(x0 + t * (x1 - x0)));
      const int y = int(std::lround(y0 + t * (y1 - y0)));
      for (int d = 0; d < width; ++d) {
        dot(x, y + d, c);
      }
    }
  }
  void square(double x, double y, int r, const float* c) {
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        dot(int(std::lround(x)) + dx, int(std::lround(y)) + dy, c);
      }
    }
  }
  void ring(double x, double y, double r, const float* c) {
    for (int a = 0; a < 64; ++a) {
      const double t = 2.0 * 3.14159265358979 * a / 64.0;
      dot(int(std::lround(x + r * std::cos(t))), int(std::lround(y + r * std::sin(t))), c);
    }
  }
  std::string font;
  // Text needs a font; where none is installed the plot is still written, unlabelled.
  void text(int x, int y, const std::string& s, const float* c, int size = 13) {
    (void)OIIO::ImageBufAlgo::render_text(img, x, y, s, size, font, {c, 3});
  }
};

std::string decade(int e) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "1e%d", e);
  return buf;
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = 0.0;
  void add(double v) {
    if (v > 0.0 && std::isfinite(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  // Whole decades around the data, at least one decade wide.
  void finish() {
    if (!(hi > 0.0)) {
      lo = 1.0;
      hi = 10.0;
    }
    lo = std::pow(10.0, std::floor(std::log10(lo)));
    hi = std::pow(10.0, std::ceil(std::log10(hi)));
    if (hi <= lo) {
      hi = lo * 10.0;
    }
  }
};

}  // namespace

void writeLogLogPlot(const std::filesystem::path& file, const std::string& title,
                     const std::string& xLabel, const std::string& yLabel,
                     const std::vector<LogLogPanel>& panels, int columns, int panelWidthPx,
                     int panelHeightPx) {
  ABLATE_CHECK(columns >= 1);
  std::vector<std::pair<std::string, glm::vec3>> legend;
  for (const auto& p : panels) {
    for (const auto& c : p.curves) {
      if (std::none_of(legend.begin(), legend.end(),
                       [&](const auto& l) { return l.first == c.name; })) {
        legend.emplace_back(c.name, c.color);
      }
    }
  }
  const int rows = int((panels.size() + std::size_t(columns) - 1) / std::size_t(columns));
  const int legendRows = int((legend.size() + 2) / 3);
  const int width = columns * panelWidthPx;
  const int height = 40 + rows * panelHeightPx + 20 + (legendRows + 1) * 18;
  Canvas cv{OIIO::ImageBuf(OIIO::ImageSpec(width, height, 3, OIIO::TypeDesc::UINT8)), {}};
  // OpenImageIO's default font name is not installed on Debian; DejaVu (fonts-dejavu-core) is.
  const std::filesystem::path dejavu = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  if (std::filesystem::exists(dejavu)) {
    cv.font = dejavu.string();
  }
  const float white[3] = {1.0F, 1.0F, 1.0F};
  const float black[3] = {0.0F, 0.0F, 0.0F};
  const float grey[3] = {0.85F, 0.85F, 0.85F};
  const float red[3] = {0.85F, 0.0F, 0.0F};
  OIIO::ImageBufAlgo::fill(cv.img, white);
  cv.text(10, 22, title, black, 16);

  for (std::size_t pi = 0; pi < panels.size(); ++pi) {
    const LogLogPanel& p = panels[pi];
    const int ox = int(pi % std::size_t(columns)) * panelWidthPx;
    const int oy = 40 + int(pi / std::size_t(columns)) * panelHeightPx;
    const int left = ox + 60, right = ox + panelWidthPx - 15, top = oy + 22,
              bottom = oy + panelHeightPx - 40;
    Range rx, ry;
    for (const auto& c : p.curves) {
      for (const auto& q : c.points) {
        rx.add(q.x);
        ry.add(q.y);
      }
    }
    const double xFloor = rx.lo, yFloor = ry.lo;  // clamp targets for zero errors
    rx.finish();
    ry.finish();
    auto px = [&](double x) {
      x = x > 0.0 ? x : xFloor;
      return left + (right - left) * (std::log10(x) - std::log10(rx.lo)) /
                        (std::log10(rx.hi) - std::log10(rx.lo));
    };
    auto py = [&](double y) {
      y = y > 0.0 ? y : yFloor;
      return bottom - (bottom - top) * (std::log10(y) - std::log10(ry.lo)) /
                          (std::log10(ry.hi) - std::log10(ry.lo));
    };
    for (int e = int(std::lround(std::log10(rx.lo))); e <= int(std::lround(std::log10(rx.hi)));
         ++e) {
      const double x = px(std::pow(10.0, e));
      cv.line(x, top, x, bottom, grey);
      cv.text(int(x) - 12, bottom + 16, decade(e), black, 11);
    }
    for (int e = int(std::lround(std::log10(ry.lo))); e <= int(std::lround(std::log10(ry.hi)));
         ++e) {
      const double y = py(std::pow(10.0, e));
      cv.line(left, y, right, y, grey);
      cv.text(ox + 8, int(y) + 4, decade(e), black, 11);
    }
    cv.line(left, bottom, right, bottom, black);
    cv.line(left, top, left, bottom, black);
    cv.text(left, oy + 14, p.title, black, 13);
    cv.text(left + (right - left) / 2 - 40, bottom + 32, xLabel, black, 11);
    cv.text(left + 6, top + 14, yLabel, black, 11);
    for (const auto& c : p.curves) {
      const float col[3] = {c.color.r, c.color.g, c.color.b};
      for (std::size_t i = 0; i < c.points.size(); ++i) {
        cv.square(px(c.points[i].x), py(c.points[i].y), 2, col);
        if (i > 0) {
          cv.line(px(c.points[i - 1].x), py(c.points[i - 1].y), px(c.points[i].x),
                  py(c.points[i].y), col);
        }
      }
    }
    for (std::size_t i = 0; i < p.front.size(); ++i) {
      cv.ring(px(p.front[i].x), py(p.front[i].y), 5.0, black);
      if (i > 0) {
        cv.line(px(p.front[i - 1].x), py(p.front[i - 1].y), px(p.front[i].x), py(p.front[i].y),
                black, 1, 4);
      }
    }
    for (const auto& k : p.knee) {
      const double x = px(k.x), y = py(k.y);
      cv.line(x - 7, y - 7, x + 7, y + 7, red, 2);
      cv.line(x - 7, y + 7, x + 7, y - 7, red, 2);
    }
  }
  const int ly = 40 + rows * panelHeightPx + 14;
  for (std::size_t i = 0; i < legend.size(); ++i) {
    const int x = 10 + int(i % 3) * (width / 3);
    const int y = ly + int(i / 3) * 18;
    const float col[3] = {legend[i].second.r, legend[i].second.g, legend[i].second.b};
    cv.square(x + 4, y - 4, 4, col);
    cv.text(x + 14, y, legend[i].first, black, 12);
  }
  const int fy = ly + legendRows * 18;
  cv.ring(width - 300, fy - 4, 5.0, black);
  cv.text(width - 290, fy, "Pareto front", black, 12);
  cv.line(width - 170, fy - 10, width - 158, fy + 2, red, 2);
  cv.line(width - 170, fy + 2, width - 158, fy - 10, red, 2);
  cv.text(width - 150, fy, "knee", black, 12);

  const std::filesystem::path tmp = file.string() + ".tmp.png";
  if (!cv.img.write(tmp.string(), OIIO::TypeDesc::UINT8, "png")) {
    throw InputError(file.string(), "cannot write the plot: " + cv.img.geterror());
  }
  std::filesystem::rename(tmp, file);
}

}  // namespace ablate::app
