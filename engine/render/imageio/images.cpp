#include "ablate/images.hpp"

#include <unistd.h>
#include <algorithm>
#include <atomic>
#include <string>
#include <system_error>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>

#include "ablate/error.hpp"

namespace ablate::images {
namespace {

OIIO::ImageBuf toBuf(const render::Image& img) {
  OIIO::ImageSpec spec(img.width, img.height, 4, OIIO::TypeDesc::FLOAT);
  OIIO::ImageBuf buf(spec);
  if (!img.pixels.empty()) {
    buf.set_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, img.pixels.data());
  }
  return buf;
}

// Temp name keeps the extension so OpenImageIO picks the same writer.
std::filesystem::path tempBeside(const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  std::filesystem::path t = path;
  t.replace_filename("." + path.stem().string() + ".tmp" + std::to_string(::getpid()) + "-" +
                     std::to_string(counter++) + path.extension().string());
  return t;
}

void writeAtomic(const std::filesystem::path& path, const render::Image& image,
                 const OIIO::TypeDesc& type) {
  if (image.width < 1 || image.height < 1 ||
      image.pixels.size() != std::size_t(image.width) * std::size_t(image.height)) {
    throw InputError(path.string(), "image is empty or its pixel count does not match its size");
  }
  const std::filesystem::path tmp = tempBeside(path);
  auto out = OIIO::ImageOutput::create(path.string());
  if (!out) {
    throw InputError(path.string(), "no image writer for this extension: " + OIIO::geterror());
  }
  OIIO::ImageSpec spec(image.width, image.height, 4, type);
  // Our colour is already composited, not premultiplied: store the channels as they are.
  spec.attribute("oiio:UnassociatedAlpha", 1);
  if (!out->open(tmp.string(), spec)) {
    throw InputError(path.string(), "cannot open for writing: " + out->geterror());
  }
  bool ok = false;
  if (type == OIIO::TypeDesc::UINT8) {
    std::vector<unsigned char> bytes(image.pixels.size() * 4);
    for (std::size_t i = 0; i < image.pixels.size(); ++i) {
      for (int c = 0; c < 4; ++c) {
        const float v = std::clamp(image.pixels[i][c], 0.0F, 1.0F);
        bytes[i * 4 + std::size_t(c)] = static_cast<unsigned char>(std::lround(v * 255.0F));
      }
    }
    ok = out->write_image(OIIO::TypeDesc::UINT8, bytes.data());
  } else {
    ok = out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data());
  }
  const std::string err = ok ? std::string() : out->geterror();
  ok = out->close() && ok;
  if (!ok) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw InputError(path.string(), "write failed: " + err);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw InputError(path.string(), "cannot rename the finished file into place: " + ec.message());
  }
}

}  // namespace

bool drawLabels(render::Image& image, const std::vector<render::SliceLabel>& labels, int textPx) {
  // OpenImageIO's default font name is not installed on Debian; DejaVu (in setup) is.
  const std::string font = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
  if (labels.empty() || image.width < 1 || image.height < 1 || !std::filesystem::exists(font)) {
    return false;
  }
  OIIO::ImageBuf buf = toBuf(image);
  const float dark[3] = {0.0F, 0.0F, 0.0F};
  for (const render::SliceLabel& l : labels) {
    const int baseline = l.yPx + (textPx * 4) / 5;  // render_text places the baseline
    // Only text wholly inside the image, its one-pixel outline included: render_text asserts
    // (and aborts the process) on text that lies outside the image, and a label cut by the
    // edge would misread anyway. A short image's slice view can place labels out there.
    const OIIO::ROI box = OIIO::ImageBufAlgo::text_size(l.text, textPx, font);
    if (!box.defined() || l.xPx + box.xbegin - 1 < 0 || baseline + box.ybegin - 1 < 0 ||
        l.xPx + box.xend + 1 > image.width || baseline + box.yend + 1 > image.height) {
      continue;
    }
    if (l.backdrop < 1.0F) {  // the text's row, as wide as the text and its outline (RGB)
      const OIIO::ROI row(std::max(0, l.xPx), std::min(image.width, l.xPx + box.xend + 2),
                          std::max(0, l.yPx), std::min(image.height, l.yPx + textPx), 0, 1, 0, 3);
      const float k[3] = {l.backdrop, l.backdrop, l.backdrop};
      (void)OIIO::ImageBufAlgo::mul(buf, buf, {k, 3}, row);
    }
    for (int d = 0; d < 4; ++d) {  // outline: the text offset by one pixel each way, dark
      const int dx = d == 0 ? -1 : (d == 1 ? 1 : 0);
      const int dy = d == 2 ? -1 : (d == 3 ? 1 : 0);
      (void)OIIO::ImageBufAlgo::render_text(buf, l.xPx + dx, baseline + dy, l.text, textPx, font,
                                            {dark, 3});
    }
    const float c[3] = {l.color.r, l.color.g, l.color.b};
    (void)OIIO::ImageBufAlgo::render_text(buf, l.xPx, baseline, l.text, textPx, font, {c, 3});
  }
  buf.get_pixels(OIIO::ROI::All(), OIIO::TypeDesc::FLOAT, image.pixels.data());
  return true;
}

void writePng(const std::filesystem::path& path, const render::Image& image) {
  writeAtomic(path, image, OIIO::TypeDesc::UINT8);
}

void writeExr(const std::filesystem::path& path, const render::Image& image) {
  writeAtomic(path, image, OIIO::TypeDesc::FLOAT);
}

render::Image readImage(const std::filesystem::path& path) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);  // keep channels as stored (see writeAtomic)
  auto in = OIIO::ImageInput::open(path.string(), &config);
  if (!in) {
    throw InputError(path.string(), "cannot read image: " + OIIO::geterror());
  }
  const OIIO::ImageSpec& spec = in->spec();
  const int nc = spec.nchannels;
  if (spec.width < 1 || spec.height < 1 || nc < 1 || spec.depth > 1) {
    throw InputError(path.string(), "expected a 2-D image with 1 to 4 channels, got " +
                                        std::to_string(nc) + " channels");
  }
  std::vector<float> data(std::size_t(spec.width) * std::size_t(spec.height) * std::size_t(nc));
  if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, data.data())) {
    throw InputError(path.string(), "cannot decode image: " + in->geterror());
  }
  render::Image img(spec.width, spec.height);
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    const float* p = &data[i * std::size_t(nc)];
    if (nc == 1) {
      img.pixels[i] = glm::vec4(p[0], p[0], p[0], 1.0F);
    } else if (nc == 2) {
      img.pixels[i] = glm::vec4(p[0], p[0], p[0], p[1]);
    } else if (nc == 3) {
      img.pixels[i] = glm::vec4(p[0], p[1], p[2], 1.0F);
    } else {
      img.pixels[i] = glm::vec4(p[0], p[1], p[2], p[3]);
    }
  }
  return img;
}

Comparison compare(const render::Image& a, const render::Image& b, float failThreshold,
                   float warnThreshold) {
  Comparison c;
  if (a.width != b.width || a.height != b.height) {
    c.sameSize = false;
    c.failures = std::max(a.pixels.size(), b.pixels.size());
    c.maxError = 1.0;
    return c;
  }
  const OIIO::ImageBuf ba = toBuf(a);
  const OIIO::ImageBuf bb = toBuf(b);
  const auto r = OIIO::ImageBufAlgo::compare(ba, bb, failThreshold, warnThreshold);
  c.meanError = r.meanerror;
  c.rmsError = r.rms_error;
  c.maxError = r.maxerror;
  c.failures = std::size_t(r.nfail);
  c.warnings = std::size_t(r.nwarn);
  return c;
}

}  // namespace ablate::images
