#include "tools/plot/plot.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace compassd::plot {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kTickScale = 0.5, kLabelScale = 0.55, kTitleScale = 0.65, kLegendScale = 0.5;
constexpr int kPad = 10;
// x tick labels start this far below the plot area: clear of the lowest y
// tick label, which is centred on the bottom edge.
constexpr int kTickGap = 13;
const cv::Scalar kWhite(255, 255, 255), kGridGrey(225, 225, 225);

// Width and height (ascent + descent) of a text.
cv::Size TextSize(const std::string& text, double scale) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  return {size.width, size.height + baseline};
}

// Draws `text` with its box's top-left at `top_left`; returns the box.
cv::Rect DrawText(cv::Mat* image, const std::string& text, cv::Point top_left, double scale,
                  const cv::Scalar& color = kBlack) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  cv::putText(*image, text, {top_left.x, top_left.y + size.height}, kFont, scale, color, 1,
              cv::LINE_AA);
  return {top_left.x, top_left.y, size.width, size.height + baseline};
}

double NextNiceStep(double step) {
  const double decade = std::pow(10.0, std::floor(std::log10(step) + 1e-9));
  const double mantissa = step / decade;
  if (mantissa < 1.5) return 2 * decade;
  if (mantissa < 3.5) return 5 * decade;
  return 10 * decade;
}

double NiceStepAtLeast(double raw) {
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  const double mantissa = raw / decade;
  if (mantissa <= 1.0 + 1e-9) return decade;
  if (mantissa <= 2.0 + 1e-9) return 2 * decade;
  if (mantissa <= 5.0 + 1e-9) return 5 * decade;
  return 10 * decade;
}

std::string FormatTick(double value, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  if (std::fabs(value) < step * 1e-6) value = 0.0;
  char text[48];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::string FormatDecade(int exponent) {
  if (exponent >= -3 && exponent <= 4) {
    char text[32];
    std::snprintf(text, sizeof text, "%g", std::pow(10.0, exponent));
    return text;
  }
  return "1e" + std::to_string(exponent);
}

bool IsRoundStep(double step) {
  if (!(step > 0)) return false;
  const double decade = std::pow(10.0, std::floor(std::log10(step) + 1e-9));
  const double mantissa = step / decade;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (std::fabs(mantissa - m) < 1e-6) return true;
  }
  return false;
}

bool IsMultiple(double value, double step) {
  const double q = value / step;
  return std::fabs(q - std::round(q)) < 1e-6;
}

bool HasUnit(const std::string& label) {
  const size_t open = label.rfind('[');
  return open != std::string::npos && label.size() > open + 2 && label.back() == ']';
}

struct Transform {
  cv::Rect area;
  double x0, x1, y0, y1;  // y in log10 units when log_y
  bool log_y;
  double Y(double y) const { return log_y ? std::log10(y) : y; }
  cv::Point2d Pixel(double x, double y) const {
    const double px = area.x + (x - x0) / (x1 - x0) * area.width;
    const double py = area.y + area.height - (Y(y) - y0) / (y1 - y0) * area.height;
    return {std::clamp(px, -1e6, 1e6), std::clamp(py, -1e6, 1e6)};
  }
};

}  // namespace

const std::vector<cv::Scalar>& Palette() {
  static const std::vector<cv::Scalar> palette = {kBlue, kRed, kGreen, kOrange, kPurple, kGrey};
  return palette;
}

Axis LinearAxis(double lo, double hi, bool integer, int max_ticks, double fixed_step) {
  Axis axis;
  if (!std::isfinite(lo) || !std::isfinite(hi)) lo = 0.0, hi = 1.0;
  if (hi < lo) std::swap(lo, hi);
  if (hi - lo < 1e-12 * std::max(1.0, std::fabs(hi))) {
    lo -= integer ? 1.0 : std::max(0.5, std::fabs(lo) * 0.1);
    hi += integer ? 1.0 : std::max(0.5, std::fabs(hi) * 0.1);
  }
  double step = NiceStepAtLeast((hi - lo) / std::max(1, max_ticks - 1));
  if (integer) step = std::max(step, 1.0);
  auto count = [&](double s) { return std::ceil(hi / s - 1e-9) - std::floor(lo / s + 1e-9) + 1; };
  while (count(step) > max_ticks) step = NextNiceStep(step);
  if (fixed_step > 0) step = fixed_step;
  axis.step = step;
  if (integer) {
    // Counts: half a step of room so the first and last points are not on the frame.
    axis.min = lo - 0.5 * step;
    axis.max = hi + 0.5 * step;
  } else {
    axis.min = std::floor(lo / step + 1e-9) * step;
    axis.max = std::ceil(hi / step - 1e-9) * step;
  }
  for (double k = std::ceil(axis.min / step - 1e-9); k * step <= axis.max + step * 1e-9; k += 1) {
    axis.ticks.push_back({k * step, FormatTick(k * step, step)});
  }
  return axis;
}

Axis LogAxis(double lo, double hi, int max_ticks) {
  Axis axis;
  if (!(lo > 0) || !std::isfinite(lo)) lo = 1.0;
  if (!(hi > 0) || !std::isfinite(hi)) hi = 10.0;
  if (hi < lo) std::swap(lo, hi);
  int e0 = static_cast<int>(std::floor(std::log10(lo) + 1e-9));
  int e1 = static_cast<int>(std::ceil(std::log10(hi) - 1e-9));
  if (e1 <= e0) e1 = e0 + 1;
  int every = 1;
  const int first = e0, last = e1;
  for (int candidate : {1, 2, 5, 10, 20, 50}) {
    every = candidate;
    // Ends on ticks.
    e0 = static_cast<int>(std::floor(static_cast<double>(first) / every)) * every;
    e1 = static_cast<int>(std::ceil(static_cast<double>(last) / every)) * every;
    if ((e1 - e0) / every + 1 <= max_ticks) break;
  }
  axis.min = std::pow(10.0, e0);
  axis.max = std::pow(10.0, e1);
  axis.step = every;
  for (int e = e0; e <= e1; e += every) axis.ticks.push_back({std::pow(10.0, e), FormatDecade(e)});
  return axis;
}

Layout Figure::Render(cv::Mat* image) const {
  Layout layout;
  layout.image = {width, height};
  layout.log_y = log_y;
  layout.x_integer = x_integer;
  layout.y_categorical = !y_categories.empty();
  layout.y_degrees = y_label.size() >= 5 && y_label.substr(y_label.size() - 5) == "[deg]";
  *image = cv::Mat(height, width, CV_8UC3, kWhite);

  // Data ranges.
  double dx0 = INFINITY, dx1 = -INFINITY, dy0 = INFINITY, dy1 = -INFINITY;
  for (const Series& s : series) {
    for (const cv::Point2d& p : s.points) {
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || (log_y && !(p.y > 0))) continue;
      dx0 = std::min(dx0, p.x), dx1 = std::max(dx1, p.x);
      dy0 = std::min(dy0, p.y), dy1 = std::max(dy1, p.y);
    }
  }
  if (!(dx0 <= dx1)) dx0 = 0, dx1 = 1, dy0 = log_y ? 1 : 0, dy1 = log_y ? 10 : 1;
  if (std::isfinite(x_min)) dx0 = x_min;
  if (std::isfinite(x_max)) dx1 = x_max;
  if (std::isfinite(y_min)) dy0 = y_min;
  if (std::isfinite(y_max)) dy1 = y_max;

  // Text sizes that set the margins (the y ticks' widths depend on the axis,
  // which for equal_aspect depends on the plot area: two passes).
  const bool have_title = !title.empty();
  const cv::Size title_size = TextSize(title, kTitleScale);
  const cv::Size x_label_size = TextSize(x_label, kLabelScale);
  const cv::Size y_label_size = TextSize(y_label, kLabelScale);
  const int tick_height = TextSize("0123456789", kTickScale).height;
  std::vector<const Series*> legend_entries;
  int legend_text_width = 0;
  for (const Series& s : series) {
    if (s.name.empty()) continue;
    legend_entries.push_back(&s);
    legend_text_width = std::max(legend_text_width, TextSize(s.name, kLegendScale).width);
  }
  const int legend_width = legend_entries.empty() ? 0 : 36 + legend_text_width + kPad;
  const int top = have_title ? kPad + title_size.height + kPad + 4 : 2 * kPad;
  const int bottom = kPad + x_label_size.height + 8 + tick_height + kTickGap;

  Axis x_axis, y_axis;
  cv::Rect area;
  for (int pass = 0; pass < 2; ++pass) {
    double ex0 = dx0, ex1 = dx1, ey0 = dy0, ey1 = dy1;
    if (equal_aspect && pass == 1 && area.width > 0 && area.height > 0) {
      const double ux = (ex1 - ex0) / area.width, uy = (ey1 - ey0) / area.height;
      if (ux > uy) {
        const double c = 0.5 * (ey0 + ey1), half = 0.5 * ux * area.height;
        ey0 = c - half, ey1 = c + half;
      } else {
        const double c = 0.5 * (ex0 + ex1), half = 0.5 * uy * area.width;
        ex0 = c - half, ex1 = c + half;
      }
    }
    x_axis = LinearAxis(ex0, ex1, x_integer);
    if (!y_categories.empty()) {
      y_axis = Axis{};
      y_axis.min = -0.5;
      y_axis.max = static_cast<double>(y_categories.size()) - 0.5;
      y_axis.step = 1.0;
      for (size_t i = 0; i < y_categories.size(); ++i) {
        y_axis.ticks.push_back({static_cast<double>(i), y_categories[i]});
      }
    } else {
      y_axis = log_y ? LogAxis(ey0, ey1) : LinearAxis(ey0, ey1, false, 10, y_step);
    }
    int y_tick_width = 0;
    for (const Tick& tick : y_axis.ticks) {
      y_tick_width = std::max(y_tick_width, TextSize(tick.label, kTickScale).width);
    }
    const int last_x_tick_half =
        x_axis.ticks.empty() ? 0 : TextSize(x_axis.ticks.back().label, kTickScale).width / 2 + 4;
    const int left = kPad + y_label_size.height + 10 + y_tick_width + 8;
    const int right = std::max(legend_width + 2 * kPad, last_x_tick_half + kPad);
    area = cv::Rect(left, top, std::max(10, width - left - right),
                    std::max(10, height - top - bottom));
    if (!equal_aspect) break;
  }
  layout.plot_area = area;
  layout.x_axis = x_axis;
  layout.y_axis = y_axis;
  const Transform transform{area,
                            x_axis.min,
                            x_axis.max,
                            log_y ? std::log10(y_axis.min) : y_axis.min,
                            log_y ? std::log10(y_axis.max) : y_axis.max,
                            log_y};

  // Grid, ticks, frame.
  for (const Tick& tick : x_axis.ticks) {
    const int xp = static_cast<int>(std::lround(transform.Pixel(tick.value, 1.0).x));
    cv::line(*image, {xp, area.y}, {xp, area.y + area.height}, kGridGrey, 1);
    cv::line(*image, {xp, area.y + area.height}, {xp, area.y + area.height + 4}, kBlack, 1);
    const cv::Size size = TextSize(tick.label, kTickScale);
    const cv::Rect box = DrawText(image, tick.label,
                                  {xp - size.width / 2, area.y + area.height + kTickGap}, kTickScale);
    layout.texts.push_back({"x tick " + tick.label, box});
  }
  for (const Tick& tick : y_axis.ticks) {
    const double tick_y = log_y ? tick.value : tick.value;
    const int yp = static_cast<int>(std::lround(transform.Pixel(x_axis.min, tick_y).y));
    cv::line(*image, {area.x, yp}, {area.x + area.width, yp}, kGridGrey, 1);
    cv::line(*image, {area.x - 4, yp}, {area.x, yp}, kBlack, 1);
    const cv::Size size = TextSize(tick.label, kTickScale);
    const cv::Rect box =
        DrawText(image, tick.label, {area.x - 8 - size.width, yp - size.height / 2}, kTickScale);
    layout.texts.push_back({"y tick " + tick.label, box});
  }

  // Data, clipped to the plot area.
  const cv::Rect clip(area.x, area.y, area.width + 1, area.height + 1);
  for (const Series& s : series) {
    bool have_previous = false;
    cv::Point2d previous;
    for (const cv::Point2d& p : s.points) {
      const bool usable = std::isfinite(p.x) && std::isfinite(p.y) && (!log_y || p.y > 0);
      if (!usable) {
        have_previous = false;
        continue;
      }
      const cv::Point2d pixel = transform.Pixel(p.x, p.y);
      if (s.line && have_previous) {
        cv::Point a(static_cast<int>(std::lround(previous.x)),
                    static_cast<int>(std::lround(previous.y)));
        cv::Point b(static_cast<int>(std::lround(pixel.x)), static_cast<int>(std::lround(pixel.y)));
        if (cv::clipLine(clip, a, b)) cv::line(*image, a, b, s.color, s.thickness, cv::LINE_AA);
      }
      const cv::Point q(static_cast<int>(std::lround(pixel.x)),
                        static_cast<int>(std::lround(pixel.y)));
      if (s.markers) {
        const int r = s.line ? 4 : 2;
        if (clip.contains(q) && q.x - r >= area.x && q.x + r <= area.x + area.width &&
            q.y - r >= area.y && q.y + r <= area.y + area.height) {
          cv::circle(*image, q, r, s.color, cv::FILLED, cv::LINE_AA);
        }
      }
      previous = pixel;
      have_previous = true;
    }
  }
  cv::rectangle(*image, area, kBlack, 1);

  // Title (centred over the plot area), axis labels.
  if (have_title) {
    const int x = std::max(kPad, area.x + area.width / 2 - title_size.width / 2);
    layout.texts.push_back({"title", DrawText(image, title, {x, kPad}, kTitleScale)});
  }
  if (!x_label.empty()) {
    const int x = std::max(kPad, area.x + area.width / 2 - x_label_size.width / 2);
    const int y = area.y + area.height + kTickGap + tick_height + 8;
    layout.texts.push_back({"x label", DrawText(image, x_label, {x, y}, kLabelScale)});
  }
  if (!y_label.empty()) {
    cv::Mat text(y_label_size.height + 2, y_label_size.width + 2, CV_8UC3, kWhite);
    DrawText(&text, y_label, {1, 1}, kLabelScale);
    cv::Mat rotated;
    cv::rotate(text, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int x = kPad;
    const int y = area.y + area.height / 2 - rotated.rows / 2;
    cv::Rect box(x, y, rotated.cols, rotated.rows);
    const cv::Rect inside = box & cv::Rect(0, 0, width, height);
    if (inside.area() > 0) {
      rotated(cv::Rect(inside.x - box.x, inside.y - box.y, inside.width, inside.height))
          .copyTo((*image)(inside));
    }
    layout.texts.push_back({"y label", box});
  }

  // Legend: its own column right of the plot area.
  if (!legend_entries.empty()) {
    const int x = area.x + area.width + kPad + 8;
    int y = area.y;
    const int row = TextSize("Ag", kLegendScale).height + 8;
    for (const Series* s : legend_entries) {
      const int mid = y + row / 2;
      if (s->line) cv::line(*image, {x, mid}, {x + 26, mid}, s->color, 3, cv::LINE_AA);
      if (s->markers) cv::circle(*image, {x + 13, mid}, 4, s->color, cv::FILLED, cv::LINE_AA);
      DrawText(image, s->name, {x + 34, y + 4}, kLegendScale);
      y += row;
    }
    layout.texts.push_back({"legend", cv::Rect(x, area.y, 34 + legend_text_width, y - area.y)});
  }
  return layout;
}

std::vector<std::string> CheckLayout(const Layout& layout, const Figure& figure) {
  std::vector<std::string> problems;
  const cv::Rect image(0, 0, layout.image.width, layout.image.height);
  auto name = [](const Box& b) { return "'" + b.what + "'"; };
  if (figure.title.empty()) problems.push_back("the figure has no title");
  if (!HasUnit(figure.x_label)) {
    problems.push_back("x label '" + figure.x_label + "' has no unit in [brackets] at its end");
  }
  if (!HasUnit(figure.y_label)) {
    problems.push_back("y label '" + figure.y_label + "' has no unit in [brackets] at its end");
  }
  for (size_t i = 0; i < layout.texts.size(); ++i) {
    const Box& a = layout.texts[i];
    if ((a.rect & image) != a.rect) problems.push_back(name(a) + " is not inside the image");
    if ((a.rect & layout.plot_area).area() > 0) {
      problems.push_back(name(a) + " overlaps the plot area (the data)");
    }
    for (size_t j = i + 1; j < layout.texts.size(); ++j) {
      const Box& b = layout.texts[j];
      if ((a.rect & b.rect).area() > 0) problems.push_back(name(a) + " overlaps " + name(b));
    }
  }
  auto check_axis = [&](const Axis& axis, const char* which, bool log, bool integer,
                        bool categorical, bool degrees) {
    if (axis.ticks.size() < 2) {
      problems.push_back(std::string(which) + " axis has fewer than 2 ticks");
    }
    std::set<std::string> labels;
    for (const Tick& tick : axis.ticks) {
      if (!labels.insert(tick.label).second) {
        problems.push_back(std::string(which) + " tick label '" + tick.label + "' repeats");
      }
      if (categorical) continue;
      if (log) {
        const double e = std::log10(tick.value);
        if (std::fabs(e - std::round(e)) > 1e-9) {
          problems.push_back(std::string(which) + " tick " + tick.label + " is not a decade");
        }
      } else {
        const bool angle_step = degrees && (axis.step == 15 || axis.step == 30 ||
                                            axis.step == 45 || axis.step == 90);
        if (!IsRoundStep(axis.step) && !angle_step) {
          problems.push_back(std::string(which) + " tick step " + std::to_string(axis.step) +
                             " is not 1, 2 or 5 times a power of ten");
        }
        if (!IsMultiple(tick.value, axis.step)) {
          problems.push_back(std::string(which) + " tick " + tick.label +
                             " is not a multiple of the step");
        }
        if (integer && !IsMultiple(tick.value, 1.0)) {
          problems.push_back(std::string(which) + " tick " + tick.label +
                             " is not an integer on a count axis");
        }
      }
    }
  };
  check_axis(layout.x_axis, "x", false, layout.x_integer, false, false);
  check_axis(layout.y_axis, "y", layout.log_y, false, layout.y_categorical, layout.y_degrees);
  bool named = false;
  for (const Series& s : figure.series) named = named || !s.name.empty();
  bool have_legend = false;
  for (const Box& b : layout.texts) have_legend = have_legend || b.what == "legend";
  if (named != have_legend) problems.push_back("named series and the legend disagree");
  if (layout.data_points_outside != 0) {
    problems.push_back(std::to_string(layout.data_points_outside) +
                       " data points outside the plot area");
  }
  return problems;
}

namespace {

bool CheckingEnabled() {
  const char* value = std::getenv("COMPASSD_PLOT_CHECK");
  return value != nullptr && std::strcmp(value, "1") == 0;
}

bool ReportProblems(const std::string& path, const Layout& layout, const Figure& figure) {
  if (!CheckingEnabled()) return true;
  const std::vector<std::string> problems = CheckLayout(layout, figure);
  for (const std::string& p : problems) {
    std::fprintf(stderr, "plot %s ('%s'): %s\n", path.c_str(), figure.title.c_str(), p.c_str());
  }
  return problems.empty();
}

bool Write(const std::string& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, image);
  } catch (const cv::Exception& e) {
    std::fprintf(stderr, "plot %s: %s\n", path.c_str(), e.what());
    return false;
  }
  if (!ok) std::fprintf(stderr, "plot %s: cannot write the PNG\n", path.c_str());
  return ok;
}

}  // namespace

bool Figure::Save(const std::string& path) const {
  cv::Mat image;
  const Layout layout = Render(&image);
  const bool layout_ok = ReportProblems(path, layout, *this);
  return Write(path, image) && layout_ok;
}

bool SaveRow(const std::vector<Figure>& figures, const std::string& path) {
  std::vector<cv::Mat> images;
  bool layout_ok = true;
  for (const Figure& figure : figures) {
    cv::Mat image;
    const Layout layout = figure.Render(&image);
    layout_ok = ReportProblems(path, layout, figure) && layout_ok;
    images.push_back(image);
  }
  if (images.empty()) return false;
  int height = 0;
  for (const cv::Mat& m : images) height = std::max(height, m.rows);
  for (cv::Mat& m : images) {
    if (m.rows < height) {
      cv::copyMakeBorder(m, m, 0, height - m.rows, 0, 0, cv::BORDER_CONSTANT, kWhite);
    }
  }
  cv::Mat row;
  cv::hconcat(images, row);
  return Write(path, row) && layout_ok;
}

bool MakeDirectories(const std::string& directory, std::string* error) {
  if (directory.empty()) return true;
  std::string path;
  size_t start = 0;
  while (start <= directory.size()) {
    const size_t slash = directory.find('/', start);
    const size_t end = slash == std::string::npos ? directory.size() : slash;
    path = directory.substr(0, end);
    start = end + 1;
    if (path.empty() || path == "." || path == "..") continue;
    if (::mkdir(path.c_str(), 0755) != 0 && errno != EEXIST) {
      *error = "cannot create the directory " + path + ": " + std::strerror(errno);
      return false;
    }
    if (slash == std::string::npos) break;
  }
  struct stat st {};
  if (::stat(directory.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    *error = directory + " is not a directory";
    return false;
  }
  return true;
}

}  // namespace compassd::plot
