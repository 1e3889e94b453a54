// The plotting layer (tools/plot/plot.h): round ticks, and the layout rules
// checked on the boxes Render() drew, for figures shaped like every figure
// the tools make (compass-bench's Figs. 6–8 and BROAD plots, compass-report's
// time series, category timeline and projections). The tools' own figures
// are checked as they are written (COMPASSD_PLOT_CHECK=1 in their tests).
#include "tools/plot/plot.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

namespace compassd::plot {
namespace {

std::vector<double> Values(const Axis& axis) {
  std::vector<double> v;
  for (const Tick& t : axis.ticks) v.push_back(t.value);
  return v;
}
std::vector<std::string> Labels(const Axis& axis) {
  std::vector<std::string> v;
  for (const Tick& t : axis.ticks) v.push_back(t.label);
  return v;
}

TEST(PlotTicks, SecondsOfABroadTrialFallOnRoundSteps) {
  // broad_34.png had ticks at 33.81 / 67.62 s over 0–169.05 s.
  const Axis axis = LinearAxis(0.0, 169.05, false);
  EXPECT_EQ(axis.step, 20.0);
  EXPECT_EQ(axis.min, 0.0);
  EXPECT_EQ(axis.max, 180.0);
  EXPECT_EQ(Labels(axis).front(), "0");
  EXPECT_EQ(Labels(axis).back(), "180");
}

TEST(PlotTicks, CountsGetIntegerTicks) {
  // fig6_motion_a.png had x ticks 1.8, 2.6, 3.4, 4.2 for 1–5 motions.
  const Axis axis = LinearAxis(1.0, 5.0, true);
  EXPECT_EQ(Values(axis), (std::vector<double>{1, 2, 3, 4, 5}));
  EXPECT_EQ(Labels(axis), (std::vector<std::string>{"1", "2", "3", "4", "5"}));
  EXPECT_LT(axis.min, 1.0);  // room for the first marker
  const Axis many = LinearAxis(0.0, 1000.0, true);
  for (double v : Values(many)) EXPECT_EQ(v, std::round(v));
  EXPECT_LE(many.ticks.size(), 10u);
  const Axis two = LinearAxis(0.0, 2.0, true);  // never 0.5 steps on a count
  EXPECT_EQ(two.step, 1.0);
}

TEST(PlotTicks, StepsAreOneTwoOrFiveTimesAPowerOfTen) {
  for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{
           {0, 1}, {-3.7, 12.2}, {0.001, 0.0047}, {-250, 250}, {47.1, 49.9}, {0, 360}}) {
    const Axis axis = LinearAxis(lo, hi, false);
    const double mantissa = axis.step / std::pow(10.0, std::floor(std::log10(axis.step) + 1e-9));
    EXPECT_TRUE(std::fabs(mantissa - 1) < 1e-9 || std::fabs(mantissa - 2) < 1e-9 ||
                std::fabs(mantissa - 5) < 1e-9)
        << lo << ".." << hi << ": step " << axis.step;
    EXPECT_LE(axis.min, lo);
    EXPECT_GE(axis.max, hi);
    EXPECT_GE(axis.ticks.size(), 2u);
    EXPECT_LE(axis.ticks.size(), 10u);
  }
  EXPECT_EQ(Labels(LinearAxis(0.0, 1.7, false)).at(3), "0.6");  // 3 × 0.2, not 0.6000000000000001
}

TEST(PlotTicks, LogAxesHaveDecades) {
  const Axis axis = LogAxis(0.1, 1000.0);
  EXPECT_EQ(Labels(axis), (std::vector<std::string>{"0.1", "1", "10", "100", "1000"}));
  const Axis wide = LogAxis(1e-3, 1e12);
  EXPECT_LE(wide.ticks.size(), 8u);
  for (double v : Values(wide)) EXPECT_NEAR(std::log10(v), std::round(std::log10(v)), 1e-9);
  const Axis narrow = LogAxis(3.0, 7.0);  // within one decade: its two ends
  EXPECT_EQ(Labels(narrow), (std::vector<std::string>{"1", "10"}));
}

std::vector<cv::Point2d> Curve(double x0, double x1, int n, double (*f)(double)) {
  std::vector<cv::Point2d> p;
  for (int i = 0; i < n; ++i) {
    const double x = x0 + (x1 - x0) * i / (n - 1);
    p.push_back({x, f(x)});
  }
  return p;
}

// Figures shaped like the tools' figures.
std::vector<Figure> ToolFigures() {
  std::vector<Figure> figures;
  {  // compass-bench Fig. 6/7: counts 1–5, log y, six series with long names
    Figure f;
    f.title = "Fig. 6: figure eight (motion A), mean and max over seeds";
    f.x_label = "number of motions [count]";
    f.y_label = "residual offset d [uT]";
    f.log_y = true;
    f.x_integer = true;
    const char* names[] = {"rls", "buffered", "buffered-50"};
    for (int k = 0; k < 3; ++k) {
      Series mean{names[k], Palette()[k], {}};
      Series max{std::string(names[k]) + " (max)", Palette()[k] * 0.6, {}};
      for (int n = 1; n <= 5; ++n) {
        mean.points.push_back({double(n), 0.05 * std::pow(0.3, n) * (k + 1)});
        max.points.push_back({double(n), 0.2 * std::pow(0.3, n) * (k + 1)});
      }
      f.series.push_back(mean);
      f.series.push_back(max);
    }
    figures.push_back(f);
  }
  {  // Fig. 8: buffer sizes 50–1000, log y
    Figure f;
    f.title = "Fig. 8: CPU time per sample";
    f.x_label = "buffer size of the buffered mode [samples]";
    f.y_label = "CPU time per sample [ns]";
    f.log_y = true;
    f.x_integer = true;
    Series rls{"rls (no buffer)", kBlue, {}, false};
    Series buffered{"buffered", kRed, {}};
    for (int size : {50, 100, 200, 500, 1000}) {
      rls.points.push_back({double(size), 180.0});
      buffered.points.push_back({double(size), 30.0 * size});
    }
    f.series = {rls, buffered};
    figures.push_back(f);
  }
  {  // BROAD: 0–169 s, log y fixed 0.1..1000
    Figure f;
    f.title = "BROAD trial 34: offset error";
    f.x_label = "time [s]";
    f.y_label = "|true - estimated offset| [uT]";
    f.log_y = true;
    f.y_min = 0.1;
    f.y_max = 1000;
    f.series = {{"rls", kBlue, Curve(0, 169.05, 500, [](double t) { return 300 * std::exp(-t / 9); }),
                 false},
                {"buffered", kRed,
                 Curve(0, 169.05, 500, [](double t) { return 100 * std::exp(-t / 30); }), false}};
    figures.push_back(f);
  }
  {  // compass-report: offsets with σ lines (negative values)
    Figure f;
    f.title = "Hard-iron offset estimate with its 1-sigma band";
    f.x_label = "time since the first message [s]";
    f.y_label = "offset [uT]";
    f.series = {{"offset x", kRed, Curve(0, 25, 200, [](double t) { return -40 + 10 / (1 + t); }),
                 false},
                {"", kRed, Curve(0, 25, 200, [](double t) { return -42 + 10 / (1 + t); }), false,
                 true, 1},
                {"offset y", kGreen, Curve(0, 25, 200, [](double t) { return 12.5 + 0 * t; }),
                 false},
                {"+/- 1 sigma (thin lines)", kGrey, {}, false, true, 1}};
    figures.push_back(f);
  }
  {  // compass-report: state timeline (categories)
    Figure f;
    f.title = "Calibration state and disturbance flags";
    f.x_label = "time since the first message [s]";
    f.y_label = "state [-]";
    f.y_categories = {"uncalibrated", "converging", "calibrated", "disturbed", "sample flagged"};
    f.series = {{"calibration state", kBlue, {{0, 0}, {3, 0}, {3, 1}, {9, 1}, {9, 2}, {25, 2}},
                 false},
                {"heading_t.disturbed", kRed, {{12, 4}, {12.1, 4}}, true, false, 1}};
    figures.push_back(f);
  }
  {  // compass-report: heading 0–360 and a projection panel (equal aspect)
    Figure f;
    f.title = "True heading: filtered and per sample";
    f.x_label = "time since the first message [s]";
    f.y_label = "heading [deg]";
    f.y_min = 0;
    f.y_max = 360;
    f.series = {{"filtered", kBlue, Curve(0, 25, 100, [](double t) { return 14.4 * t; }), false}};
    figures.push_back(f);
    Figure p;
    p.title = "Samples, x-y projection";
    p.x_label = "mag x [uT]";
    p.y_label = "mag y [uT]";
    p.equal_aspect = true;
    p.width = 640;
    p.height = 560;
    Series circle{"fitted sphere", kBlack, {}, false, true, 1};
    for (int k = 0; k <= 60; ++k) {
      circle.points.push_back({30 + 48 * std::cos(k * M_PI / 30), -20 + 48 * std::sin(k * M_PI / 30)});
    }
    p.series = {circle};
    figures.push_back(p);
  }
  return figures;
}

TEST(PlotLayout, EveryToolFigureKeepsTheRules) {
  for (const Figure& figure : ToolFigures()) {
    cv::Mat image;
    const Layout layout = figure.Render(&image);
    const std::vector<std::string> problems = CheckLayout(layout, figure);
    std::string text;
    for (const std::string& p : problems) text += "\n  " + p;
    EXPECT_TRUE(problems.empty()) << figure.title << ":" << text;
    EXPECT_EQ(image.cols, figure.width);
    EXPECT_EQ(image.rows, figure.height);
    // The legend is outside the plot area, right of it; the title above it;
    // the y label left of the y ticks; the x label below the x ticks.
    const Box* title = nullptr;
    const Box* legend = nullptr;
    const Box* x_label = nullptr;
    const Box* y_label = nullptr;
    for (const Box& b : layout.texts) {
      if (b.what == "title") title = &b;
      if (b.what == "legend") legend = &b;
      if (b.what == "x label") x_label = &b;
      if (b.what == "y label") y_label = &b;
    }
    ASSERT_TRUE(title && x_label && y_label) << figure.title;
    EXPECT_LE(title->rect.br().y, layout.plot_area.y);
    EXPECT_GE(x_label->rect.y, layout.plot_area.br().y);
    EXPECT_LE(y_label->rect.br().x, layout.plot_area.x);
    if (legend != nullptr) {
      EXPECT_GE(legend->rect.x, layout.plot_area.br().x);
    }
  }
}

TEST(PlotLayout, EqualAspectGivesTheSameUnitsPerPixel) {
  const Figure p = ToolFigures().back();
  cv::Mat image;
  const Layout layout = p.Render(&image);
  const double ux = (layout.x_axis.max - layout.x_axis.min) / layout.plot_area.width;
  const double uy = (layout.y_axis.max - layout.y_axis.min) / layout.plot_area.height;
  EXPECT_NEAR(ux / uy, 1.0, 0.35);  // round axis ends widen one axis a little
}

TEST(PlotLayout, TheCheckFindsBrokenRules) {
  // The rules are not vacuous: a layout with the faults of the old figures
  // (title over the y label, fractional ticks on a count axis, a label
  // without a unit) is reported.
  Figure f;
  f.title = "t";
  f.x_label = "number of motions";
  f.y_label = "d [uT]";
  Layout layout;
  layout.image = {400, 300};
  layout.plot_area = {60, 40, 300, 200};
  layout.texts = {{"title", {60, 10, 100, 20}}, {"y label", {50, 15, 20, 100}},
                  {"legend", {200, 60, 80, 40}}};
  layout.x_integer = true;
  layout.x_axis.step = 0.8;
  layout.x_axis.ticks = {{1.8, "1.8"}, {2.6, "2.6"}};
  layout.y_axis.step = 33.81;
  layout.y_axis.ticks = {{33.81, "33.81"}, {67.62, "67.62"}};
  const std::vector<std::string> problems = CheckLayout(layout, f);
  std::string all;
  for (const std::string& p : problems) all += p + "\n";
  EXPECT_NE(all.find("'title' overlaps 'y label'"), std::string::npos) << all;
  EXPECT_NE(all.find("'legend' overlaps the plot area"), std::string::npos) << all;
  EXPECT_NE(all.find("x label 'number of motions' has no unit"), std::string::npos) << all;
  EXPECT_NE(all.find("x tick 1.8 is not an integer"), std::string::npos) << all;
  EXPECT_NE(all.find("y tick step"), std::string::npos) << all;
}

TEST(PlotFiles, SaveCreatesThePngAndMakeDirectoriesCreatesParents) {
  const std::string dir = ::testing::TempDir() + "/plot_test_" + std::to_string(::getpid()) +
                          "/a/b";
  std::string error;
  ASSERT_TRUE(MakeDirectories(dir, &error)) << error;
  ASSERT_TRUE(MakeDirectories(dir, &error)) << error;  // exists: fine
  const std::string path = dir + "/fig.png";
  ASSERT_TRUE(ToolFigures().front().Save(path));
  const cv::Mat back = cv::imread(path);
  EXPECT_EQ(back.cols, 960);
  EXPECT_EQ(back.rows, 620);
  ASSERT_TRUE(SaveRow({ToolFigures().back(), ToolFigures().back()}, dir + "/row.png"));
  EXPECT_EQ(cv::imread(dir + "/row.png").cols, 1280);
  EXPECT_FALSE(MakeDirectories(path + "/x", &error));  // under a file
  EXPECT_NE(error.find("fig.png"), std::string::npos) << error;
}

}  // namespace
}  // namespace compassd::plot
