// compassd — a small plotting layer over OpenCV for the tools' figures
// (compass-bench, compass-report): one look everywhere and a layout that
// is checked, not hoped for.
//
// A Figure is a title, an x and a y axis (labels with their unit in
// brackets, "time [s]"), and Series of points drawn as lines and/or
// markers. Render() lays it out in this order, each part in its own box:
//
//     +------------------------------------------------------------+
//     | title                                                      |
//     | y   +------------------------------------+  ── legend 1    |
//     | l   |                                    |  ── legend 2    |
//     | a  t|          plot area (data only)     |                 |
//     | b  i|                                    |                 |
//     | e  c+------------------------------------+                 |
//     | l    x ticks                                               |
//     |                x label                                     |
//     +------------------------------------------------------------+
//
// The margins are measured from the text they hold (cv::getTextSize), so
// no text overlaps another and no text lies in the plot area; the legend
// sits in its own column right of the plot area and can never cover data;
// data are clipped to the plot area.
//
// Ticks fall on round numbers:
//   * linear axes: steps of 1, 2 or 5 × 10^k, at most 10 ticks, the
//     axis ends widened to a multiple of the step (0–168.7 s → 0…180 in
//     steps of 20, never 33.81 / 67.62);
//   * integer axes (counts: Figure::x_integer): the step is at least 1;
//   * log axes: decades (every 2nd or 5th decade when there are many);
//   * category axes (Figure::y_categories): one tick per named category.
// Tick labels carry exactly the decimals the step needs.
//
// CheckLayout() states these rules on the boxes Render() used; the tests
// (test/tools/plot_test.cc) check every figure the tools make, and
// Save() checks too when the environment has COMPASSD_PLOT_CHECK=1 (the
// tools' tests set it), printing each broken rule and failing.
#ifndef COMPASSD_TOOLS_PLOT_PLOT_H_
#define COMPASSD_TOOLS_PLOT_PLOT_H_

#include <cmath>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace compassd::plot {

// One look: the colours of the tools' figures (BGR, as OpenCV).
inline const cv::Scalar kBlue(200, 80, 20), kRed(30, 30, 210), kGreen(40, 160, 40),
    kOrange(0, 140, 255), kPurple(160, 60, 140), kGrey(120, 120, 120), kBlack(0, 0, 0);
// Series colours in order, for figures without a meaning per colour.
const std::vector<cv::Scalar>& Palette();

struct Series {
  std::string name;          // legend entry; empty = not in the legend
  cv::Scalar color = kBlue;
  std::vector<cv::Point2d> points;  // (x, y) in data units; non-finite y = gap
  bool markers = true;       // a dot per point
  bool line = true;          // a line through consecutive points
  int thickness = 2;         // line width, pixels
};

// A tick: its value and its label.
struct Tick {
  double value = 0.0;
  std::string label;
};

// An axis' ticks and its (widened) ends.
struct Axis {
  double min = 0.0, max = 1.0;
  double step = 0.0;  // linear: the tick step; log: decades per tick
  std::vector<Tick> ticks;
};

// Round-number ticks covering [lo, hi] (see the header comment).
Axis LinearAxis(double lo, double hi, bool integer, int max_ticks = 10,
                double fixed_step = NAN);
Axis LogAxis(double lo, double hi, int max_ticks = 8);  // lo, hi > 0, data units

struct Box {
  std::string what;  // "title", "x label", "y label", "legend", "x tick 20", ...
  cv::Rect rect;
};

// Where Render() put everything (pixels of the image).
struct Layout {
  cv::Size image;
  cv::Rect plot_area;
  std::vector<Box> texts;  // title, axis labels, tick labels, legend
  Axis x_axis, y_axis;
  bool log_y = false;
  bool x_integer = false;
  bool y_categorical = false;
  bool y_degrees = false;  // the y label's unit is [deg]
  int data_points_outside = 0;  // drawn points outside the plot area (must be 0)
};

struct Figure {
  std::string title, x_label, y_label;
  bool log_y = false;
  bool x_integer = false;            // counts on x: integer ticks
  bool equal_aspect = false;         // same µT per pixel on both axes (projections)
  std::vector<std::string> y_categories;  // non-empty: y is category 0, 1, ... (named ticks)
  std::vector<Series> series;
  double y_min = NAN, y_max = NAN, x_min = NAN, x_max = NAN;  // NaN = from the data
  // A fixed y tick step (NaN = chosen): e.g. 90 for a heading in [0, 360] deg.
  // The check accepts 1, 2, 5 × 10^k, and 15, 30, 45, 90 on a [deg] axis.
  double y_step = NAN;
  int width = 960, height = 620;

  // Draws into *image (created width × height). Returns the layout.
  Layout Render(cv::Mat* image) const;
  // Render() and write a PNG; false (message on stderr) if it cannot be
  // written or, with COMPASSD_PLOT_CHECK=1, if CheckLayout() finds a fault.
  bool Save(const std::string& path) const;
};

// Every broken layout rule, one sentence each; empty = the figure is right.
std::vector<std::string> CheckLayout(const Layout& layout, const Figure& figure);

// Several figures side by side in one PNG (e.g. the three projections of a
// 3-D point cloud). Same checks as Figure::Save.
bool SaveRow(const std::vector<Figure>& figures, const std::string& path);

// Creates `directory` and its parents (mkdir -p). False with a message.
bool MakeDirectories(const std::string& directory, std::string* error);

}  // namespace compassd::plot

#endif  // COMPASSD_TOOLS_PLOT_PLOT_H_
