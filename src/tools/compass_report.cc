// compass-report — the picture after a field test: figures and a one-page
// summary from an LCM log of compassd's own channels.
//
//   compass-report LOG.lcmlog -o DIR
//
// Reads the log (io/lcm_log_reader.h; record one with `lcm-logger`) and
// writes into DIR (created with its parents):
//   offset.png       hard-iron offset x, y, z [µT] over time with ±σ
//                    (calibration_t.offset_uT, offset_sigma_uT)
//   field.png        the fitted field magnitude [µT] (calibration_t.field_uT)
//                    and |corrected sample| (heading_t.field_magnitude_uT)
//   residual.png     the fit's residual RMS [µT] (log axis)
//   state.png        calibration state timeline and the per-sample
//                    disturbance flag (heading_t.disturbed)
//   heading.png      true heading [deg]: filtered (heading_t.true_heading_deg)
//                    and per sample (magnetic_heading_raw_deg + the
//                    declination the daemon applied)
//   heading_sigma.png  the heading's σ [deg]
//   loop.png         loop rate [Hz] (status_t.loop_rate_hz)
//   cpu.png          the daemon's CPU [%] (status_t.cpu_percent)
//   samples.png      the 3-D samples in three projections (x–y, x–z, y–z):
//                    raw (raw_t, when recorded) around the fitted surface's
//                    centre, corrected (heading_t.mag_cal_device_uT) around
//                    the origin, each with its fitted surface's outline: the
//                    corrected ones on the sphere of radius R =
//                    calibration_t.field_uT, the raw ones on the same sphere
//                    moved to the offset c or, when soft_iron_correction W is
//                    not the identity, on the ellipsoid m = c + W⁻¹·R·u for
//                    unit u (the set W·(m − c) = R·u maps onto the sphere).
//                    Its projection onto axes (a, b) is the ellipse whose
//                    2×2 shape matrix is S = P·A·Aᵀ·Pᵀ (A = R·W⁻¹, P picks
//                    rows a and b): the outline is c_ab + L·(cos θ, sin θ)
//                    with L·Lᵀ = S (Cholesky)
//   summary.txt      one page: duration, messages, time to calibrated, time
//                    disturbed, final offset and σ, field, the fitted
//                    surface (sphere, or ellipsoid with its semi-axes
//                    R / singular values of W), residual, state,
//                    restarts, lost raw samples, headings, loop rate, CPU
// Time is seconds since the first compassd message in the log, on the
// logger's clock (the receive time it wrote with each event): one clock for
// every channel, whether the daemon read a sensor or replayed a recording. A restart of the daemon
// (status_t.uptime_s falls) is counted and marked by its time.
//
// Channels: the daemon's defaults (COMPASS_HEADING, COMPASS_CALIBRATION,
// COMPASS_STATUS, COMPASS_RAW); --channels H,C,S,R names others. Exit
// status: 0 ok, 2 bad command line or log (message naming the file and the
// event), 1 an output could not be written.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Dense>

#include "compassd/calibration_t.hpp"
#include "compassd/heading_t.hpp"
#include "compassd/raw_t.hpp"
#include "compassd/status_t.hpp"
#include "io/lcm_log_reader.h"
#include "tools/plot/plot.h"

namespace compassd {
namespace {

constexpr int kExitOk = 0, kExitWriteFailed = 1, kExitBadInput = 2;
constexpr const char kUsage[] =
    "usage: compass-report LOG.lcmlog -o DIR [--channels HEADING,CALIBRATION,STATUS,RAW]\n";

struct Log {
  std::vector<heading_t> headings;
  std::vector<calibration_t> calibrations;
  std::vector<status_t> statuses;
  std::vector<raw_t> raws;
  // Receive time of each message (the logger's clock, µs), in parallel.
  std::vector<int64_t> heading_us, calibration_us, status_us, raw_us;
  LcmLogRawStatistics counts;
  int64_t events = 0;
};

bool ReadLog(const std::string& path, const std::vector<std::string>& channels, Log* log,
             std::string* error) {
  LcmLogReader reader(path);
  if (!reader.Open(error)) return false;
  LcmLogEvent event;
  for (;;) {
    const LcmLogReader::Status status = reader.Next(&event, error);
    if (status == LcmLogReader::Status::kError) return false;
    if (status == LcmLogReader::Status::kEnd) break;
    ++log->events;
    ++log->counts.channels[event.channel];
    bool ok = true;
    if (event.channel == channels[0]) {
      heading_t m;
      ok = DecodeLcmLogEvent(path, event, "compassd.heading_t", &m, error);
      if (ok) log->headings.push_back(m), log->heading_us.push_back(event.log_time_us);
    } else if (event.channel == channels[1]) {
      calibration_t m;
      ok = DecodeLcmLogEvent(path, event, "compassd.calibration_t", &m, error);
      if (ok) log->calibrations.push_back(m), log->calibration_us.push_back(event.log_time_us);
      // calibration_t version 1 (before the soft_iron_* fields; its
      // fingerprint, as calibration_t.lcm states): say so.
      constexpr int64_t kCalibrationV1Fingerprint = static_cast<int64_t>(0xc3268cfbcf91b5a2ull);
      if (!ok && LcmLogFingerprint(event) == kCalibrationV1Fingerprint) {
        *error += " (a calibration_t of version 1, recorded from a compassd before the "
                  "soft-iron fields; this compass-report reads version 2: record the log again "
                  "with this compassd, or report it with the compass-report of its version)";
      }
    } else if (event.channel == channels[2]) {
      status_t m;
      ok = DecodeLcmLogEvent(path, event, "compassd.status_t", &m, error);
      if (ok) log->statuses.push_back(m), log->status_us.push_back(event.log_time_us);
    } else if (event.channel == channels[3]) {
      raw_t m;
      ok = DecodeLcmLogEvent(path, event, "compassd.raw_t", &m, error);
      if (ok) log->raws.push_back(m), log->raw_us.push_back(event.log_time_us);
    }
    if (!ok) return false;
  }
  if (log->headings.empty() && log->calibrations.empty() && log->statuses.empty()) {
    std::string held;
    for (const auto& [name, count] : log->counts.channels) {
      held += (held.empty() ? "" : ", ") + name + " (" + std::to_string(count) + ")";
    }
    *error = path + ": no compassd message (channels " + channels[0] + ", " + channels[1] +
             ", " + channels[2] + ") among its " + std::to_string(log->events) + " events" +
             (held.empty() ? std::string(" (the log is empty)") : "; it holds " + held);
    return false;
  }
  return true;
}

const char* StateName(int state) {
  switch (state) {
    case calibration_t::STATE_UNCALIBRATED: return "uncalibrated";
    case calibration_t::STATE_CONVERGING: return "converging";
    case calibration_t::STATE_CALIBRATED: return "calibrated";
    case calibration_t::STATE_DISTURBED: return "disturbed";
    default: return "unknown";
  }
}

double Wrap360(double deg) {
  double x = std::fmod(deg, 360.0);
  return x < 0 ? x + 360.0 : x;
}

// Breaks a line at 360→0 wraps (a jump of more than 180°) with a NaN point.
std::vector<cv::Point2d> WithWrapGaps(const std::vector<cv::Point2d>& points) {
  std::vector<cv::Point2d> out;
  for (const cv::Point2d& p : points) {
    if (!out.empty() && std::isfinite(out.back().y) && std::fabs(p.y - out.back().y) > 180.0) {
      out.push_back({p.x, NAN});
    }
    out.push_back(p);
  }
  return out;
}

// At most `limit` points, evenly picked (figures of long logs stay light).
template <typename T>
std::vector<size_t> Pick(const std::vector<T>& items, size_t limit) {
  std::vector<size_t> indices;
  if (items.empty()) return indices;
  const size_t stride = std::max<size_t>(1, items.size() / limit);
  for (size_t i = 0; i < items.size(); i += stride) indices.push_back(i);
  if (indices.back() != items.size() - 1) indices.push_back(items.size() - 1);
  return indices;
}

struct Summary {
  std::ostringstream text;
  template <typename V>
  void Line(const std::string& key, const V& value, const std::string& note = "") {
    text << key << ": " << value;
    if (!note.empty()) text << "  (" << note << ")";
    text << "\n";
  }
};

// calibration_t's soft-iron correction W, when it is a usable non-identity
// matrix (finite, invertible, not within 1e-9 of I): the raw samples'
// surface is then an ellipsoid. Logs of a daemon without the soft-iron stage
// carry the identity (or, from older daemons, zeros): a sphere.
bool SoftIronEllipsoid(const calibration_t& c, Eigen::Matrix3d* W) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) (*W)(i, j) = c.soft_iron_correction[i][j];
  }
  if (!W->allFinite() || (*W - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-9) {
    return false;
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(*W);
  const Eigen::Vector3d sv = svd.singularValues();
  return sv(2) > 1e-6 * sv(0) && sv(0) > 0.0;
}

std::string Fixed(double v, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, v);
  return text;
}

int Run(const std::string& path, const std::string& directory,
        const std::vector<std::string>& channels) {
  Log log;
  std::string error;
  if (!ReadLog(path, channels, &log, &error)) {
    std::cerr << "compass-report: " << error << "\n";
    return kExitBadInput;
  }
  if (!plot::MakeDirectories(directory, &error)) {
    std::cerr << "compass-report: " << error << "\n";
    return kExitWriteFailed;
  }
  // Time: when the logger received each message (one clock for every
  // channel: calibration_t and status_t carry the loop's monotonic time,
  // heading_t and raw_t the sample's, which for a replayed recording is the
  // recording's), from the first compassd message.
  int64_t t0 = INT64_MAX, t1 = INT64_MIN;
  for (const auto* times : {&log.heading_us, &log.calibration_us, &log.status_us, &log.raw_us}) {
    for (int64_t u : *times) t0 = std::min(t0, u), t1 = std::max(t1, u);
  }
  auto seconds = [&](int64_t u) { return 1e-6 * static_cast<double>(u - t0); };

  bool all_written = true;
  auto save = [&](const plot::Figure& figure, const std::string& file) {
    const std::string out = directory + "/" + file;
    if (!figure.Save(out)) {
      all_written = false;
    } else {
      std::printf("  plot: %s\n", out.c_str());
    }
  };
  const std::string time_label = "time since the first message [s]";
  const cv::Scalar axis_colors[3] = {plot::kRed, plot::kGreen, plot::kBlue};

  // offset.png
  {
    plot::Figure f;
    f.title = "Hard-iron offset estimate with its 1-sigma band";
    f.x_label = time_label;
    f.y_label = "offset [uT]";
    for (int i = 0; i < 3; ++i) {
      plot::Series mean{std::string("offset ") + "xyz"[i], axis_colors[i], {}, false, true, 2};
      plot::Series low{"", axis_colors[i], {}, false, true, 1};
      plot::Series high = low;
      for (size_t k : Pick(log.calibrations, 4000)) {
        const calibration_t& c = log.calibrations[k];
        const double x = seconds(log.calibration_us[k]);
        const bool known = c.state != calibration_t::STATE_UNCALIBRATED;
        mean.points.push_back({x, known ? c.offset_uT[i] : NAN});
        low.points.push_back({x, known ? c.offset_uT[i] - c.offset_sigma_uT[i] : NAN});
        high.points.push_back({x, known ? c.offset_uT[i] + c.offset_sigma_uT[i] : NAN});
      }
      f.series.push_back(mean);
      f.series.push_back(low);
      f.series.push_back(high);
    }
    f.series.push_back({"+/- 1 sigma (thin lines)", plot::kGrey, {}, false, true, 1});
    save(f, "offset.png");
  }
  // field.png
  {
    plot::Figure f;
    f.title = "Field magnitude: fitted and per corrected sample";
    f.x_label = time_label;
    f.y_label = "|B| [uT]";
    plot::Series samples{"|corrected sample|", plot::kGrey, {}, true, false, 1};
    for (size_t k : Pick(log.headings, 6000)) {
      const heading_t& h = log.headings[k];
      if (h.sensor_ok) samples.points.push_back({seconds(log.heading_us[k]), h.field_magnitude_uT});
    }
    plot::Series fitted{"fitted field", plot::kBlue, {}, false, true, 2};
    for (size_t k : Pick(log.calibrations, 4000)) {
      const calibration_t& c = log.calibrations[k];
      fitted.points.push_back(
          {seconds(log.calibration_us[k]), c.state != calibration_t::STATE_UNCALIBRATED ? c.field_uT : NAN});
    }
    f.series = {samples, fitted};
    save(f, "field.png");
  }
  // residual.png
  {
    plot::Figure f;
    f.title = "Residual RMS of the fit";
    f.x_label = time_label;
    f.y_label = "residual RMS [uT]";
    f.log_y = true;
    plot::Series r{"residual RMS", plot::kPurple, {}, false, true, 2};
    for (size_t k : Pick(log.calibrations, 4000)) {
      const calibration_t& c = log.calibrations[k];
      r.points.push_back({seconds(log.calibration_us[k]), c.residual_rms_uT > 0 ? c.residual_rms_uT : NAN});
    }
    f.series = {r};
    save(f, "residual.png");
  }
  // state.png
  {
    plot::Figure f;
    f.title = "Calibration state and disturbance flags";
    f.x_label = time_label;
    f.y_label = "state [-]";
    f.y_categories = {"uncalibrated", "converging", "calibrated", "disturbed", "sample flagged"};
    plot::Series state{"calibration state", plot::kBlue, {}, false, true, 2};
    for (size_t k = 0; k < log.calibrations.size(); ++k) {
      const calibration_t& c = log.calibrations[k];
      const double x = seconds(log.calibration_us[k]);
      if (!state.points.empty()) state.points.push_back({x, state.points.back().y});  // steps
      state.points.push_back({x, static_cast<double>(std::clamp<int>(c.state, 0, 3))});
    }
    plot::Series flags{"heading_t.disturbed", plot::kRed, {}, true, false, 1};
    for (size_t k = 0; k < log.headings.size(); ++k) {
      if (log.headings[k].disturbed) flags.points.push_back({seconds(log.heading_us[k]), 4.0});
    }
    f.series = {state};
    if (!flags.points.empty()) f.series.push_back(flags);
    f.x_min = 0.0;
    f.x_max = seconds(t1);
    save(f, "state.png");
  }
  // heading.png, heading_sigma.png
  {
    plot::Figure f;
    f.title = "True heading: filtered and per sample";
    f.x_label = time_label;
    f.y_label = "heading [deg]";
    f.y_min = 0.0;
    f.y_max = 360.0;
    f.y_step = 90.0;
    plot::Series raw{"per sample", plot::kGrey, {}, true, false, 1};
    plot::Series filtered{"filtered", plot::kBlue, {}, false, true, 2};
    plot::Series sigma{"heading sigma", plot::kOrange, {}, false, true, 2};
    for (size_t k : Pick(log.headings, 6000)) {
      const heading_t& h = log.headings[k];
      const double x = seconds(log.heading_us[k]);
      if (h.quality == heading_t::QUALITY_INVALID) {
        filtered.points.push_back({x, NAN});
        sigma.points.push_back({x, NAN});
        continue;
      }
      const double declination = h.true_heading_deg - h.magnetic_heading_deg;
      raw.points.push_back({x, Wrap360(h.magnetic_heading_raw_deg + declination)});
      filtered.points.push_back({x, Wrap360(h.true_heading_deg)});
      sigma.points.push_back({x, h.heading_sigma_deg});
    }
    filtered.points = WithWrapGaps(filtered.points);
    f.series = {raw, filtered};
    save(f, "heading.png");
    plot::Figure s;
    s.title = "Heading uncertainty";
    s.x_label = time_label;
    s.y_label = "heading sigma [deg]";
    s.y_min = 0.0;
    s.series = {sigma};
    save(s, "heading_sigma.png");
  }
  // loop.png, cpu.png
  {
    plot::Figure rate, cpu;
    rate.title = "Realtime loop rate";
    rate.x_label = time_label;
    rate.y_label = "loop rate [Hz]";
    rate.y_min = 0.0;
    cpu.title = "Daemon CPU use";
    cpu.x_label = time_label;
    cpu.y_label = "CPU [%]";
    cpu.y_min = 0.0;
    plot::Series r{"status_t.loop_rate_hz", plot::kBlue, {}, true, true, 2};
    plot::Series c{"status_t.cpu_percent", plot::kOrange, {}, true, true, 2};
    for (size_t k = 0; k < log.statuses.size(); ++k) {
      r.points.push_back({seconds(log.status_us[k]), log.statuses[k].loop_rate_hz});
      c.points.push_back({seconds(log.status_us[k]), log.statuses[k].cpu_percent});
    }
    rate.series = {r};
    cpu.series = {c};
    save(rate, "loop.png");
    save(cpu, "cpu.png");
  }
  // samples.png: three projections.
  const calibration_t* last_cal = log.calibrations.empty() ? nullptr : &log.calibrations.back();
  {
    const char* axes = "xyz";
    const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    std::vector<plot::Figure> panels;
    for (const auto& pair : pairs) {
      const int a = pair[0], b = pair[1];
      plot::Figure f;
      f.title = std::string("Samples, ") + axes[a] + "-" + axes[b] + " projection";
      f.x_label = std::string("mag ") + axes[a] + " [uT]";
      f.y_label = std::string("mag ") + axes[b] + " [uT]";
      f.equal_aspect = true;
      f.width = 640;
      f.height = 560;
      plot::Series raw{"raw", plot::kRed, {}, true, false, 1};
      for (size_t k : Pick(log.raws, 3000)) {
        raw.points.push_back({log.raws[k].mag_device_uT[a], log.raws[k].mag_device_uT[b]});
      }
      plot::Series corrected{"corrected", plot::kBlue, {}, true, false, 1};
      for (size_t k : Pick(log.headings, 3000)) {
        const heading_t& h = log.headings[k];
        // Corrected by an estimate worth the name (before, it is the raw).
        if (!h.sensor_ok || h.calibration_state < calibration_t::STATE_CALIBRATED) continue;
        corrected.points.push_back({h.mag_cal_device_uT[a], h.mag_cal_device_uT[b]});
      }
      if (!raw.points.empty()) f.series.push_back(raw);
      if (!corrected.points.empty()) f.series.push_back(corrected);
      if (last_cal != nullptr && last_cal->field_uT > 0) {
        const double R = last_cal->field_uT;
        Eigen::Matrix3d W;
        const bool ellipsoid = SoftIronEllipsoid(*last_cal, &W);
        // The raw samples' outline: c_ab + L·(cos θ, sin θ), L·Lᵀ = P·A·Aᵀ·Pᵀ
        // with A = R·W⁻¹ (the identity W gives L = R·I: the sphere's circle).
        Eigen::Matrix2d L = R * Eigen::Matrix2d::Identity();
        if (ellipsoid) {
          const Eigen::Matrix3d A = R * W.inverse();
          Eigen::Matrix<double, 2, 3> PA;
          PA.row(0) = A.row(a);
          PA.row(1) = A.row(b);
          L = Eigen::LLT<Eigen::Matrix2d>(PA * PA.transpose()).matrixL();
        }
        plot::Series surface_raw{ellipsoid ? "fitted ellipsoid" : "fitted sphere", plot::kBlack,
                                 {}, false, true, 1};
        plot::Series sphere_cal{"", plot::kBlack, {}, false, true, 1};
        for (int k = 0; k <= 120; ++k) {
          const double angle = 2 * M_PI * k / 120.0;
          const Eigen::Vector2d unit(std::cos(angle), std::sin(angle));
          const Eigen::Vector2d on_raw = L * unit;
          surface_raw.points.push_back(
              {last_cal->offset_uT[a] + on_raw.x(), last_cal->offset_uT[b] + on_raw.y()});
          sphere_cal.points.push_back({R * unit.x(), R * unit.y()});
        }
        if (!raw.points.empty()) f.series.push_back(surface_raw);
        if (!corrected.points.empty()) {
          if (raw.points.empty() || ellipsoid) sphere_cal.name = "fitted sphere";
          f.series.push_back(sphere_cal);
        }
      }
      panels.push_back(f);
    }
    const std::string out = directory + "/samples.png";
    if (plot::SaveRow(panels, out)) {
      std::printf("  plot: %s\n", out.c_str());
    } else {
      all_written = false;
    }
  }

  // summary.txt
  Summary s;
  s.text << "compass-report of " << path << "\n\n";
  s.Line("duration_s", Fixed(seconds(t1), 3), "first to last compassd message");
  s.Line("events", log.events);
  s.Line("heading_messages", log.headings.size());
  s.Line("calibration_messages", log.calibrations.size());
  s.Line("status_messages", log.statuses.size());
  s.Line("raw_messages", log.raws.size());
  int64_t lost = 0, sequence_restarts = 0;
  for (size_t k = 1; k < log.raws.size(); ++k) {
    const int64_t step = log.raws[k].sequence - log.raws[k - 1].sequence;
    if (step > 0) {
      lost += step - 1;
    } else {
      ++sequence_restarts;
    }
  }
  s.Line("raw_samples_lost", lost, "raw_t.sequence gaps");
  double time_to_calibrated = NAN;
  for (size_t k = 0; k < log.calibrations.size(); ++k) {
    if (log.calibrations[k].state == calibration_t::STATE_CALIBRATED) {
      time_to_calibrated = seconds(log.calibration_us[k]);
      break;
    }
  }
  s.Line("time_to_calibrated_s",
         std::isfinite(time_to_calibrated) ? Fixed(time_to_calibrated, 3) : std::string("never"),
         "first calibration_t in state calibrated");
  // Time disturbed: heading intervals whose sample was flagged; and time in
  // state disturbed between calibration messages.
  double flagged_s = 0.0, state_disturbed_s = 0.0;
  for (size_t k = 1; k < log.headings.size(); ++k) {
    // Sample intervals on the sample clock.
    const double dt = 1e-6 * static_cast<double>(log.headings[k].utime - log.headings[k - 1].utime);
    if (log.headings[k].disturbed && dt > 0 && dt < 1.0) flagged_s += dt;
  }
  for (size_t k = 1; k < log.calibrations.size(); ++k) {
    const double dt =
        1e-6 * static_cast<double>(log.calibration_us[k] - log.calibration_us[k - 1]);
    if (log.calibrations[k - 1].state == calibration_t::STATE_DISTURBED && dt > 0) {
      state_disturbed_s += dt;
    }
  }
  s.Line("time_disturbed_samples_s", Fixed(flagged_s, 3),
         "heading_t.disturbed, sum of the sample intervals (gaps over 1 s not counted)");
  s.Line("time_in_state_disturbed_s", Fixed(state_disturbed_s, 3));
  if (last_cal != nullptr) {
    s.Line("final_offset_uT", Fixed(last_cal->offset_uT[0], 3) + " " +
                                  Fixed(last_cal->offset_uT[1], 3) + " " +
                                  Fixed(last_cal->offset_uT[2], 3));
    s.Line("final_offset_sigma_uT", Fixed(last_cal->offset_sigma_uT[0], 3) + " " +
                                        Fixed(last_cal->offset_sigma_uT[1], 3) + " " +
                                        Fixed(last_cal->offset_sigma_uT[2], 3));
    s.Line("final_field_uT", Fixed(last_cal->field_uT, 3));
    Eigen::Matrix3d W;
    if (SoftIronEllipsoid(*last_cal, &W)) {
      // Semi-axes of {c + R·W⁻¹·u}: R / the singular values of W.
      const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(W).singularValues();
      s.Line("fitted_surface", "ellipsoid " + Fixed(last_cal->field_uT / sv(2), 3) + " " +
                                   Fixed(last_cal->field_uT / sv(1), 3) + " " +
                                   Fixed(last_cal->field_uT / sv(0), 3),
             "semi-axes [uT], largest first: the raw samples' surface "
             "(calibration_t.soft_iron_correction is not the identity)");
    } else {
      s.Line("fitted_surface", "sphere " + Fixed(last_cal->field_uT, 3),
             "radius [uT] (no soft-iron correction)");
    }
    s.Line("final_residual_rms_uT", Fixed(last_cal->residual_rms_uT, 3));
    s.Line("final_state", StateName(last_cal->state));
    s.Line("accepted_samples", last_cal->accepted_samples);
  } else {
    s.Line("final_offset_uT", "none", "no calibration_t in the log");
  }
  int restarts = 0;
  std::string restart_times;
  for (size_t k = 1; k < log.statuses.size(); ++k) {
    if (log.statuses[k].uptime_s < log.statuses[k - 1].uptime_s) {
      ++restarts;
      restart_times += (restart_times.empty() ? "" : " ") + Fixed(seconds(log.status_us[k]), 1);
    }
  }
  s.Line("restarts", std::max<int64_t>(restarts, sequence_restarts),
         restart_times.empty() ? "status_t.uptime_s falls, or raw_t.sequence"
                               : "at " + restart_times + " s");
  int64_t valid = 0;
  for (const heading_t& h : log.headings) valid += h.quality != heading_t::QUALITY_INVALID;
  s.Line("valid_headings", valid);
  if (!log.statuses.empty()) {
    double rate = 0, cpu_max = 0, cpu_mean = 0;
    for (const status_t& st : log.statuses) {
      rate += st.loop_rate_hz;
      cpu_mean += st.cpu_percent;
      cpu_max = std::max(cpu_max, st.cpu_percent);
    }
    const double n = static_cast<double>(log.statuses.size());
    s.Line("mean_loop_rate_hz", Fixed(rate / n, 2));
    s.Line("mean_cpu_percent", Fixed(cpu_mean / n, 2));
    s.Line("max_cpu_percent", Fixed(cpu_max, 2));
    s.Line("daemon_version", log.statuses.back().version);
  }
  const std::string summary_path = directory + "/summary.txt";
  std::ofstream summary(summary_path, std::ios::trunc);
  summary << s.text.str();
  summary.close();
  if (!summary) {
    std::cerr << "compass-report: " << summary_path << ": cannot write\n";
    return kExitWriteFailed;
  }
  std::printf("  summary: %s\n", summary_path.c_str());
  std::fputs(s.text.str().c_str(), stdout);
  return all_written ? kExitOk : kExitWriteFailed;
}

}  // namespace
}  // namespace compassd

int main(int argc, char** argv) {
  std::string log, directory;
  std::vector<std::string> channels = {"COMPASS_HEADING", "COMPASS_CALIBRATION", "COMPASS_STATUS",
                                       "COMPASS_RAW"};
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << compassd::kUsage
                << "\nFigures (PNG) and summary.txt of a log of compassd's channels into DIR\n"
                   "(created if missing). See the header of src/tools/compass_report.cc.\n";
      return compassd::kExitOk;
    } else if ((arg == "-o" || arg == "--output") && i + 1 < argc) {
      directory = argv[++i];
    } else if (arg == "--channels" && i + 1 < argc) {
      std::vector<std::string> names;
      std::stringstream list(argv[++i]);
      std::string name;
      while (std::getline(list, name, ',')) names.push_back(name);
      if (names.size() != 4) {
        std::cerr << "compass-report: --channels needs 4 names: HEADING,CALIBRATION,STATUS,RAW\n"
                  << compassd::kUsage;
        return compassd::kExitBadInput;
      }
      channels = names;
    } else if (!arg.empty() && arg[0] == '-') {
      std::cerr << "compass-report: unknown option or missing value: " << arg << "\n"
                << compassd::kUsage;
      return compassd::kExitBadInput;
    } else if (log.empty()) {
      log = std::string(arg);
    } else {
      std::cerr << "compass-report: more than one log given\n" << compassd::kUsage;
      return compassd::kExitBadInput;
    }
  }
  if (log.empty() || directory.empty()) {
    std::cerr << "compass-report: " << (log.empty() ? "no log given" : "no -o DIR given") << "\n"
              << compassd::kUsage;
    return compassd::kExitBadInput;
  }
  try {
    return compassd::Run(log, directory, channels);
  } catch (const std::exception& e) {
    std::cerr << "compass-report: " << e.what() << "\n";
    return compassd::kExitWriteFailed;
  }
}
