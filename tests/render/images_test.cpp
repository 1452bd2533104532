// Image files: round trips, atomic writes, errors that name the file, comparison.
#include <filesystem>

#include <gtest/gtest.h>

#include "ablate/error.hpp"
#include "ablate/images.hpp"

namespace ablate {
namespace {

namespace fs = std::filesystem;

render::Image gradientImage() {
  render::Image img(37, 21);
  for (int y = 0; y < img.height; ++y) {
    for (int x = 0; x < img.width; ++x) {
      img.at(x, y) = glm::vec4(float(x) / 36.0F, float(y) / 20.0F, 0.3F, 0.5F + 0.01F * float(x));
    }
  }
  return img;
}

fs::path scratchDir(const char* name) {
  fs::path d = fs::path(ABLATE_BINARY_DIR) / "test-scratch" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

TEST(Images, PngRoundTripWithinQuantisation) {
  const fs::path d = scratchDir("png");
  const render::Image img = gradientImage();
  images::writePng(d / "a.png", img);
  const render::Image back = images::readImage(d / "a.png");
  ASSERT_EQ(back.width, img.width);
  ASSERT_EQ(back.height, img.height);
  const images::Comparison c =
      images::compare(img, back, 0.5F / 255.0F + 1e-6F, 0.5F / 255.0F + 1e-6F);
  EXPECT_EQ(c.failures, 0U);
  EXPECT_LE(c.maxError, 0.5 / 255.0 + 1e-6);
  EXPECT_GT(c.maxError, 0.0);  // 8 bits cannot hold these values exactly
  // Only the finished file is left: the temporary was renamed over it.
  int files = 0;
  for (const auto& e : fs::directory_iterator(d)) {
    files += e.is_regular_file() ? 1 : 0;
  }
  EXPECT_EQ(files, 1);
}

TEST(Images, ExrRoundTripIsExact) {
  const fs::path d = scratchDir("exr");
  const render::Image img = gradientImage();
  images::writeExr(d / "a.exr", img);
  const render::Image back = images::readImage(d / "a.exr");
  ASSERT_EQ(back.pixels.size(), img.pixels.size());
  for (std::size_t i = 0; i < img.pixels.size(); ++i) {
    ASSERT_EQ(back.pixels[i], img.pixels[i]) << i;
  }
}

TEST(Images, CompareCountsPixelsOverTheThreshold) {
  render::Image a = gradientImage();
  render::Image b = a;
  b.at(3, 4).r += 0.2F;
  b.at(5, 6).g += 0.05F;
  const images::Comparison c = images::compare(a, b, 0.1F, 0.01F);
  EXPECT_EQ(c.failures, 1U);
  EXPECT_EQ(c.warnings, 2U);
  EXPECT_NEAR(c.maxError, 0.2, 1e-6);
  const images::Comparison s = images::compare(a, render::Image(3, 3), 0.1F, 0.01F);
  EXPECT_FALSE(s.sameSize);
}

// Labels are drawn only where their text lies wholly inside the image: text above a strip a
// few pixels high made OpenImageIO's render_text assert and abort the process.
TEST(Images, LabelsOutsideTheImageAreSkipped) {
  const render::Image strip(16, 9, glm::vec4(0.2F, 0.2F, 0.2F, 1.0F));
  render::Image drawn = strip;
  const std::vector<render::SliceLabel> outside = {
      {"10 mm", 6, -16}, {"L", 3, -3}, {"I", 5, 4}, {"far", 40, 2}, {"low", 0, 30}};
  // drawLabels says whether it could draw at all: DejaVu (fonts-dejavu-core) is installed by
  // cmake/setup-debian.sh, so its absence is a failure, not a skip.
  ASSERT_TRUE(images::drawLabels(drawn, outside)) << "no DejaVu font (cmake/setup-debian.sh)";
  EXPECT_EQ(drawn.pixels, strip.pixels);  // each is wholly or partly outside: none is drawn
  // Inside a larger image the same text is drawn.
  const render::Image big(64, 32, glm::vec4(0.2F, 0.2F, 0.2F, 1.0F));
  render::Image text = big;
  ASSERT_TRUE(images::drawLabels(text, {{"10 mm", 6, 8}}));
  EXPECT_NE(text.pixels, big.pixels);
}

// A label's backdrop darkens its text's row as wide as the text, not a slot's estimate: on a
// white image, the row is dark from the label's x to just past the last glyph and white after.
TEST(Images, ABackdropHugsItsText) {
  const render::Image white(200, 24, glm::vec4(1.0F));
  render::Image drawn = white;
  render::SliceLabel label{"ablation zone", 4, 4, glm::vec3(1.0F, 0.85F, 0.0F)};
  label.backdrop = 0.45F;
  ASSERT_TRUE(images::drawLabels(drawn, {label})) << "no DejaVu font (cmake/setup-debian.sh)";
  // The text's right end: the last column the label changed in its row.
  int last = -1;
  for (int x = 0; x < drawn.width; ++x) {
    for (int y = 4; y < 4 + 14; ++y) {
      if (drawn.at(x, y) != white.at(x, y)) {
        last = x;
      }
    }
  }
  ASSERT_GT(last, 60);   // 13 glyphs at 14 px
  EXPECT_LT(last, 110);  // the slot estimate (0.62 em a glyph) would reach 118
  // Darkened at the row's start (no glyph at its left edge), untouched two pixels past it.
  EXPECT_LE(drawn.at(4, 5).r, 0.46F);
  EXPECT_EQ(drawn.at(last + 2, 10), white.at(last + 2, 10));
  // Without a backdrop the space between glyphs stays white.
  render::Image plain = white;
  label.backdrop = 1.0F;
  ASSERT_TRUE(images::drawLabels(plain, {label}));
  EXPECT_EQ(plain.at(4, 5), white.at(4, 5));
}

TEST(Images, ErrorsNameTheFile) {
  const fs::path d = scratchDir("errors");
  try {
    (void)images::readImage(d / "missing.png");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(e.where().find("missing.png"), std::string::npos);
  }
  EXPECT_THROW(images::writePng(d / "no-such-dir" / "a.png", gradientImage()), InputError);
  EXPECT_THROW(images::writePng(d / "a.png", render::Image()), InputError);
}

}  // namespace
}  // namespace ablate
