// report.html: every number it shows traces back to report.json, and it refers to nothing
// outside itself.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "report_html.hpp"

namespace ablate::app {
namespace {

nlohmann::json sampleReport() {
  return nlohmann::json::parse(R"({
    "ablatedMl": 8.789975964471704,
    "energy": {"absorbedJ": 23999.938373180306, "emittedJ": 24000.0, "escapedJ": 0.0438},
    "scenario": {"file": "default.json", "name": "RF <needle> & lesion"},
    "score": {"coverage": 0.9566049776643267, "healthyAblatedMl": 6.730555212558125,
              "marginHistogram": {"0to5": 0.808, "atLeast5": 0.095, "below0": 0.097},
              "marginMm": 5.0, "minMarginMm": -1.9140625, "residualTumourMl": 0.0934,
              "structures": {"vessel": {"ablatedMl": 0.0, "minDistanceMm": null}},
              "tumourAblatedMl": 2.059, "tumourMl": 2.1528},
    "simulation": {"durationS": 480.0},
    "stateHash": "820f978a33dd4aaa",
    "thermal": {"maxTemperatureC": 97.5, "rollOffs": 3}
  })");
}


TEST(ReportHtml, EveryShownNumberIsTheReportsNumber) {
  const nlohmann::json r = sampleReport();
  HtmlReportInputs in;
  in.report = r;
  in.scenarioText = "{\"name\": \"x\"}";
  in.timeline.push_back({"coverage (%)", {{"coverage", {0, 4, 8}, {0, 40, 95.7}, {0.1F, 0.8F, 0.2F}}}});
  const std::string html = renderHtmlReport(in);
  const std::regex cell(
      R"re(data-key="([^"]+)" data-value="([^"]+)"(?: data-scale="([^"]+)")?>([^<]*)<)re");
  int numbers = 0;
  std::set<std::string> keys;
  for (auto it = std::sregex_iterator(html.begin(), html.end(), cell); it != std::sregex_iterator();
       ++it) {
    const std::string key = (*it)[1];
    const std::string value = (*it)[2];
    keys.insert(key);
    const nlohmann::json* found = jsonAtPath(r, key);
    ASSERT_NE(found, nullptr) << key;
    const nlohmann::json& want = *found;
    if (value == "null") {
      EXPECT_TRUE(want.is_null()) << key;
      continue;
    }
    EXPECT_EQ(nlohmann::json::parse(value), want) << key;
    const double scale = (*it)[3].matched ? std::stod((*it)[3]) : 1.0;
    char shown[64];
    std::snprintf(shown, sizeof shown, "%.4g", want.get<double>() * scale);
    EXPECT_EQ((*it)[4].str(), shown) << key;
    ++numbers;
  }
  for (const char* k : {"score.coverage", "score.minMarginMm", "score.tumourMl", "ablatedMl",
                        "score.marginHistogram.below0", "score.marginHistogram.atLeast5",
                        "score.structures.vessel.ablatedMl", "thermal.maxTemperatureC"}) {
    EXPECT_EQ(keys.count(k), 1U) << k;
  }
  EXPECT_GE(numbers, 15);
  // Escaped, not interpreted.
  EXPECT_NE(html.find("RF &lt;needle&gt; &amp; lesion"), std::string::npos);
}

TEST(ReportHtml, SelfContainedWithEmbeddedImages) {
  const auto dir = std::filesystem::temp_directory_path() / "ablate_report_html_test";
  std::filesystem::create_directories(dir);
  const std::string bytes("\x89PNG\r\n\x1a\n-some-bytes-\xff\x00\x01", 23);
  { std::ofstream(dir / "a.png", std::ios::binary) << bytes; }
  HtmlReportInputs in;
  in.report = sampleReport();
  in.images.push_back({"final frame", dir / "a.png"});
  const std::string html = renderHtmlReport(in);
  EXPECT_NE(html.find("data:image/png;base64," + base64(bytes) + "\""), std::string::npos);
  for (const char* external : {"http:", "https:", "<link", "<script", "url(", "file:"}) {
    EXPECT_EQ(html.find(external), std::string::npos) << external;
  }
  const std::regex src(R"re((?:src|href)="([^"]*)")re");
  for (auto it = std::sregex_iterator(html.begin(), html.end(), src); it != std::sregex_iterator();
       ++it) {
    EXPECT_EQ((*it)[1].str().rfind("data:", 0), 0U) << (*it)[1];
  }
  in.images.push_back({"missing", dir / "missing.png"});
  EXPECT_THROW((void)renderHtmlReport(in), std::exception);
  std::filesystem::remove_all(dir);
}

TEST(ReportHtml, Base64AndTicks) {
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(niceTicks(0.0, 480.0), (std::vector<double>{0, 100, 200, 300, 400, 500}));
  EXPECT_EQ(niceTicks(0.0, 95.7), (std::vector<double>{0, 20, 40, 60, 80, 100}));
  EXPECT_EQ(niceTicks(-2.0, 3.0), (std::vector<double>{-2, -1, 0, 1, 2, 3}));
}

}  // namespace
}  // namespace ablate::app
