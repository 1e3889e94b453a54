// compass-report on a log with known content (written with LCM's own log
// writer): every figure is a readable PNG, the layout rules hold
// (COMPASSD_PLOT_CHECK=1), and the summary's numbers are the log's.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "compassd/calibration_t.hpp"
#include "compassd/heading_t.hpp"
#include "compassd/raw_t.hpp"
#include "compassd/status_t.hpp"
#include "lcm_log_test_util.h"

namespace compassd {
namespace {

constexpr int64_t kBase = 1'700'000'000'000'000;  // µs since the epoch
int64_t At(double t_s) { return kBase + static_cast<int64_t>(std::llround(t_s * 1e6)); }

// Logged at the messages' times (the report's clock is the log's receive
// time). 20 s: uncalibrated < 2 s, converging < 5 s, calibrated, disturbed 10–13 s,
// calibrated; samples flagged disturbed 10–11 s; 3 raw samples lost at 7 s; a
// daemon restart (uptime falls) at 12 s.
// `soft_iron_diagonal`: calibration_t.soft_iron_correction = diag(these)
// and the raw samples on its ellipsoid m = c + W⁻¹·R·u (all zeros: the
// zero-initialised matrix, as a log without soft iron has, and the sphere).
std::string WriteKnownLog(const double (&soft_iron_diagonal)[3] = {0.0, 0.0, 0.0},
                          const std::string& name = "report") {
  const bool ellipsoid = soft_iron_diagonal[0] != 0.0;
  const double inverse[3] = {ellipsoid ? 1.0 / soft_iron_diagonal[0] : 1.0,
                             ellipsoid ? 1.0 / soft_iron_diagonal[1] : 1.0,
                             ellipsoid ? 1.0 / soft_iron_diagonal[2] : 1.0};
  std::vector<testing::LogEvent> events;
  int64_t sequence = 0;
  for (int i = 0; i <= 1000; ++i) {  // 50 Hz
    const double t = 0.02 * i;
    if (i % 5 == 0) {  // 10 Hz calibration
      calibration_t c{};
      c.utime = At(t);
      c.state = t < 2 ? 0 : t < 5 ? 1 : (t >= 10 && t < 13) ? 3 : 2;
      c.offset_uT[0] = 10.0, c.offset_uT[1] = -20.0, c.offset_uT[2] = 30.5;
      c.offset_sigma_uT[0] = 0.1, c.offset_sigma_uT[1] = 0.2, c.offset_sigma_uT[2] = 0.3;
      c.field_uT = 48.0;
      c.residual_rms_uT = 0.5 + 5.0 / (1 + t);
      for (int k = 0; k < 3; ++k) c.soft_iron_correction[k][k] = soft_iron_diagonal[k];
      c.accepted_samples = i;
      events.push_back(testing::Encoded("COMPASS_CALIBRATION", c, At(t)));
    }
    if (i % 50 == 0) {  // 1 Hz status
      status_t s{};
      s.utime = At(t);
      s.uptime_s = t < 12 ? t : t - 12;
      s.loop_rate_hz = 50.0;
      s.cpu_percent = 1.5;
      s.version = "test";
      events.push_back(testing::Encoded("COMPASS_STATUS", s, At(t)));
    }
    const double angle = 0.3 * t;
    raw_t r{};
    r.utime = At(t);
    r.sequence = sequence;
    sequence += (i == 350) ? 4 : 1;
    // On the surface: a circle of the sphere / ellipsoid, tilted 30° out of
    // the x-y plane so that every projection shows its extent.
    const double u[3] = {std::cos(angle), std::sin(angle) * std::cos(0.5236),
                         std::sin(angle) * std::sin(0.5236)};
    r.mag_device_uT[0] = 10 + 48 * inverse[0] * u[0];
    r.mag_device_uT[1] = -20 + 48 * inverse[1] * u[1];
    r.mag_device_uT[2] = 30.5 + (ellipsoid ? 48 * inverse[2] * u[2] : 0.0);
    r.accel_device_mps2[2] = 9.81;
    events.push_back(testing::Encoded("COMPASS_RAW", r, At(t)));
    heading_t h{};
    h.utime = At(t);
    h.sensor_ok = true;
    h.quality = t < 5 ? 0 : 2;
    h.magnetic_heading_deg = std::fmod(17.2 * t, 360.0);
    h.true_heading_deg = std::fmod(17.2 * t + 3.0, 360.0);
    h.magnetic_heading_raw_deg = h.magnetic_heading_deg;
    h.heading_sigma_deg = 1.0;
    h.mag_cal_device_uT[0] = 48 * std::cos(angle);
    h.mag_cal_device_uT[1] = 48 * std::sin(angle);
    h.field_magnitude_uT = 48.0;
    h.disturbed = t >= 10 && t < 11 - 1e-9;
    events.push_back(testing::Encoded("COMPASS_HEADING", h, At(t)));
  }
  const std::string path = ::testing::TempDir() + "/" + name + "_" + std::to_string(::getpid()) +
                           ".lcmlog";
  EXPECT_TRUE(testing::WriteLog(path, events));
  return path;
}

std::map<std::string, std::string> ReadSummary(const std::string& path) {
  std::map<std::string, std::string> values;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const size_t colon = line.find(": ");
    if (colon == std::string::npos) continue;
    std::string value = line.substr(colon + 2);
    const size_t note = value.find("  (");
    if (note != std::string::npos) value.resize(note);
    values[line.substr(0, colon)] = value;
  }
  return values;
}

int Shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(CompassReport, FiguresAndSummaryOfAKnownLog) {
  const std::string log = WriteKnownLog();
  const std::string dir = ::testing::TempDir() + "/report_" + std::to_string(::getpid()) +
                          "/new/folder";
  ASSERT_EQ(Shell("COMPASSD_PLOT_CHECK=1 " COMPASS_REPORT " " + log + " -o " + dir +
                " > " + dir.substr(0, dir.size() - 11) + ".out 2>&1 || { cat " +
                dir.substr(0, dir.size() - 11) + ".out; exit 3; }"),
            0);
  for (const char* file : {"offset.png", "field.png", "residual.png", "state.png", "heading.png",
                           "heading_sigma.png", "loop.png", "cpu.png", "samples.png"}) {
    const cv::Mat image = cv::imread(dir + "/" + file);
    EXPECT_FALSE(image.empty()) << file;
    EXPECT_GE(image.cols, 640) << file;
  }
  const auto s = ReadSummary(dir + "/summary.txt");
  EXPECT_EQ(s.at("duration_s"), "20.000");
  EXPECT_EQ(s.at("time_to_calibrated_s"), "5.000");
  EXPECT_EQ(s.at("time_in_state_disturbed_s"), "3.000");
  EXPECT_EQ(s.at("time_disturbed_samples_s"), "1.000");
  EXPECT_EQ(s.at("final_offset_uT"), "10.000 -20.000 30.500");
  EXPECT_EQ(s.at("final_offset_sigma_uT"), "0.100 0.200 0.300");
  EXPECT_EQ(s.at("final_field_uT"), "48.000");
  EXPECT_EQ(s.at("fitted_surface"), "sphere 48.000");
  EXPECT_EQ(s.at("final_state"), "calibrated");
  EXPECT_EQ(s.at("restarts"), "1");
  EXPECT_EQ(s.at("raw_samples_lost"), "3");
  EXPECT_EQ(s.at("raw_messages"), "1001");
  EXPECT_EQ(s.at("valid_headings"), "751");  // t = 5.00 s to 20.00 s at 50 Hz
  EXPECT_EQ(s.at("mean_loop_rate_hz"), "50.00");
  ::unlink(log.c_str());
}

// With a soft-iron correction W = diag(0.8, 1.25, 1) the raw samples lie on
// the ellipsoid m = c + W⁻¹·R·u: samples.png draws its outline ("fitted
// ellipsoid", layout rules checked) and the summary gives its semi-axes
// R / singular values of W, largest first: 60, 48, 38.4 µT.
TEST(CompassReport, TheSoftIronEllipsoid) {
  const std::string log = WriteKnownLog({0.8, 1.25, 1.0}, "ellipsoid");
  const std::string dir = ::testing::TempDir() + "/ellipsoid_" + std::to_string(::getpid());
  ASSERT_EQ(Shell("COMPASSD_PLOT_CHECK=1 " COMPASS_REPORT " " + log + " -o " + dir + " > " + dir +
                  ".out 2>&1 || { cat " + dir + ".out; exit 3; }"),
            0);
  const cv::Mat image = cv::imread(dir + "/samples.png");
  EXPECT_FALSE(image.empty());
  const auto s = ReadSummary(dir + "/summary.txt");
  EXPECT_EQ(s.at("fitted_surface"), "ellipsoid 60.000 48.000 38.400");
  // Rendered differently from the sphere it would be without W.
  const std::string sphere_log = WriteKnownLog({0.0, 0.0, 0.0}, "sphere");
  ASSERT_EQ(Shell(COMPASS_REPORT " " + sphere_log + " -o " + dir + "/sphere > /dev/null 2>&1"), 0);
  const cv::Mat sphere = cv::imread(dir + "/sphere/samples.png");
  ASSERT_EQ(sphere.size(), image.size());
  EXPECT_GT(cv::norm(sphere, image, cv::NORM_L1), 0.0);
  ::unlink(log.c_str());
  ::unlink(sphere_log.c_str());
}

TEST(CompassReport, BadLogAndMissingArguments) {
  const std::string bad = ::testing::TempDir() + "/report_bad_" + std::to_string(::getpid());
  testing::WriteBytes(bad, "not a log");
  EXPECT_EQ(Shell(COMPASS_REPORT " " + bad + " -o " + bad + ".d 2>/dev/null"), 2);
  EXPECT_EQ(Shell(COMPASS_REPORT " 2>/dev/null"), 2);
  EXPECT_EQ(Shell(COMPASS_REPORT " " + bad + " 2>/dev/null"), 2);
  // A log without compassd's channels.
  heading_t h{};
  ASSERT_TRUE(testing::WriteLog(bad, {testing::Encoded("SOMETHING_ELSE", h)}));
  EXPECT_EQ(Shell(COMPASS_REPORT " " + bad + " -o " + bad + ".d 2>" + bad + ".err"), 2);
  const std::string err = testing::ReadBytes(bad + ".err");
  EXPECT_NE(err.find(bad + ": no compassd message"), std::string::npos) << err;
  EXPECT_NE(err.find("SOMETHING_ELSE (1)"), std::string::npos) << err;
  // A calibration_t of version 1 (before the soft_iron_* fields): its
  // fingerprint is named as such.
  testing::LogEvent old_calibration = testing::Encoded("COMPASS_CALIBRATION", calibration_t{});
  const uint64_t v1 = 0xc3268cfbcf91b5a2ull;
  for (int i = 0; i < 8; ++i) old_calibration.data[static_cast<size_t>(i)] =
      static_cast<uint8_t>(v1 >> (56 - 8 * i));
  ASSERT_TRUE(testing::WriteLog(bad, {old_calibration}));
  EXPECT_EQ(Shell(COMPASS_REPORT " " + bad + " -o " + bad + ".d 2>" + bad + ".err"), 2);
  const std::string old_err = testing::ReadBytes(bad + ".err");
  EXPECT_NE(old_err.find("a calibration_t of version 1"), std::string::npos) << old_err;
  ::unlink(bad.c_str());
}

}  // namespace
}  // namespace compassd
