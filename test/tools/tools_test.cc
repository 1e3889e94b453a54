// Tests of compass-sim and compass-replay: the built binaries are run as a
// user would run them (through /bin/sh), their files parsed back.
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "io/replay_reader.h"

namespace compassd {
namespace {

namespace fs = std::filesystem;

struct Result {
  int exit_status = -1;
  std::string out;
  std::string err;
};

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

class ToolsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "compassd-tools-XXXXXX").string();
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }

  // Runs `command` in the test directory; stdout/stderr captured.
  Result Run(const std::string& command) {
    const std::string full = "cd '" + dir_.string() + "' && " + command + " >'" +
                             (dir_ / "stdout").string() + "' 2>'" + (dir_ / "stderr").string() +
                             "'";
    const int status = std::system(full.c_str());
    Result result;
    result.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    result.out = ReadAll(dir_ / "stdout");
    result.err = ReadAll(dir_ / "stderr");
    return result;
  }
  fs::path Path(const std::string& name) const { return dir_ / name; }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name, std::ios::binary) << text;
  }

  static std::string Sim() { return COMPASS_SIM; }
  static std::string Replay() { return COMPASS_REPLAY; }

  fs::path dir_;
};

// The replay output as rows of named numbers.
struct Output {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  int Column(const std::string& name) const {
    for (size_t i = 0; i < columns.size(); ++i) {
      if (columns[i] == name) return static_cast<int>(i);
    }
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
  double Number(size_t row, const std::string& name) const {
    const std::string& cell = rows[row][static_cast<size_t>(Column(name))];
    return cell.empty() ? std::nan("") : std::stod(cell);
  }
};

Output ParseOutput(const std::string& text) {
  Output output;
  std::istringstream in(text);
  std::string line;
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream fields(s);
    while (std::getline(fields, cell, ',')) cells.push_back(cell);
    if (!s.empty() && s.back() == ',') cells.emplace_back();
    return cells;
  };
  if (std::getline(in, line)) output.columns = split(line);
  while (std::getline(in, line)) output.rows.push_back(split(line));
  return output;
}

double AngleDiffDeg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d < -180.0) d += 360.0;
  return d;
}

TEST_F(ToolsTest, ReplayOfASimulatedPaperExperimentConverges) {
  ASSERT_EQ(Run(Sim() + " --scenario paper_a --repetitions 5 --seed 3 --offset-uT 120,-75,210"
                        " --no-linear-accel -o in.csv").exit_status, 0);
  ReplayRecording input;
  std::string error;
  ASSERT_TRUE(ReadReplayFile(Path("in.csv").string(), &input, &error)) << error;
  const Result result = Run(Replay() + " --mode rls in.csv -o out.csv");
  ASSERT_EQ(result.exit_status, 0) << result.err;
  EXPECT_NE(result.err.find("1700 rows"), std::string::npos) << result.err;
  const Output output = ParseOutput(ReadAll(Path("out.csv")));
  ASSERT_EQ(output.rows.size(), input.rows.size());
  const std::vector<std::string> required = {
      "time_s",       "offset_x_uT",  "offset_y_uT", "offset_z_uT", "field_uT",
      "mag_cal_x_uT", "mag_cal_y_uT", "mag_cal_z_uT", "heading_deg", "pitch_deg",
      "roll_deg",     "state",        "confidence",  "disturbed",   "heading_valid",
      "heading_raw_deg", "true_heading_deg", "declination_deg"};
  for (const std::string& column : required) output.Column(column);
  // During the coil rest (the paper's check) the estimate is the offset.
  const size_t last = output.rows.size() - 1;
  EXPECT_NEAR(output.Number(last, "offset_x_uT"), 120.0, 0.5);
  EXPECT_NEAR(output.Number(last, "offset_y_uT"), -75.0, 0.5);
  EXPECT_NEAR(output.Number(last, "offset_z_uT"), 210.0, 0.5);
  EXPECT_NEAR(output.Number(last, "field_uT"), 48.0, 0.5);
  // After the first figure, undisturbed headings match the truth (the
  // accelerometer sees gravity only: --no-linear-accel).
  int compared = 0;
  double sum_squared_error = 0.0;
  for (size_t i = 0; i < output.rows.size(); ++i) {
    const ReplayRow& row = input.rows[i];
    EXPECT_DOUBLE_EQ(output.Number(i, "time_s"), row.time_s);
    // mag_cal = raw − offset estimate.
    EXPECT_NEAR(output.Number(i, "mag_cal_x_uT"),
                row.sample.mag_device_uT.x() - output.Number(i, "offset_x_uT"), 2e-4);
    if (row.time_s < 3.0 || row.truth.disturbed == 1.0) continue;
    if (output.Number(i, "heading_valid") != 1.0) continue;
    EXPECT_EQ(output.rows[i][static_cast<size_t>(output.Column("state"))], "calibrated");
    // Heading is ill-conditioned as +Y nears the vertical.
    if (std::abs(row.truth.y_up) > 0.9) continue;
    const double error_deg = AngleDiffDeg(output.Number(i, "heading_deg"), row.truth.heading_deg);
    EXPECT_LT(std::abs(error_deg), 10.0) << "t = " << row.time_s;
    sum_squared_error += error_deg * error_deg;
    ++compared;
  }
  EXPECT_GT(compared, 800);
  // 0.4 µT noise on a ~20 µT horizontal field: about 1° (more when tilted).
  EXPECT_LT(std::sqrt(sum_squared_error / compared), 2.0);
  std::cout << "heading RMS error " << std::sqrt(sum_squared_error / compared) << " deg over "
            << compared << " samples\n";
}

TEST_F(ToolsTest, ReplayMalformedRowExits2WithLineAndColumn) {
  Write("bad.csv",
        "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n"
        "0.00,10,20,30,0,0,9.81\n"
        "0.01,10,20,30,0,0,9.81\n"
        "0.02,10,20,30,oops,0,9.81\n"
        "0.03,10,20,30,0,0,9.81\n");
  const Result result = Run(Replay() + " bad.csv -o out.csv");
  EXPECT_EQ(result.exit_status, 2);
  EXPECT_NE(result.err.find("bad.csv:4:15: accel_x_mps2: 'oops' is not a number"),
            std::string::npos)
      << result.err;
  EXPECT_NE(result.err.find("--skip-bad"), std::string::npos);
  EXPECT_FALSE(fs::exists(Path("out.csv")));
  EXPECT_FALSE(fs::exists(Path("out.csv.tmp")));

  const Result missing = Run(Replay() + " nothere.csv -o out.csv");
  EXPECT_EQ(missing.exit_status, 2);
  EXPECT_NE(missing.err.find("nothere.csv: cannot open"), std::string::npos) << missing.err;

  Write("nocolumn.csv", "time_s,mag_x_uT,mag_y_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n");
  const Result header = Run(Replay() + " nocolumn.csv -o out.csv");
  EXPECT_EQ(header.exit_status, 2);
  EXPECT_NE(header.err.find("nocolumn.csv:1:1: missing required column 'mag_z_uT'"),
            std::string::npos)
      << header.err;
}

TEST_F(ToolsTest, ReplaySkipBadCountsAndReports) {
  Write("bad.csv",
        "time_s,mag_x_uT,mag_y_uT,mag_z_uT,accel_x_mps2,accel_y_mps2,accel_z_mps2\n"
        "0.00,10,20,30,0,0,9.81\n"
        "0.01,10,20,nan,0,0,9.81\n"
        "0.02,10,20,30,0,0\n"
        "0.015,10,20,30,0,0,9.81\n"
        "0.03,10,20,30,0,0,9.81\n");
  const Result result = Run(Replay() + " --skip-bad bad.csv -o out.csv");
  ASSERT_EQ(result.exit_status, 0) << result.err;
  EXPECT_NE(result.err.find("skipped: bad.csv:3:12: mag_z_uT: 'nan' is not a finite number"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("skipped: bad.csv:4:"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("3 rows, 2 malformed rows skipped"), std::string::npos)
      << result.err;
  const Output output = ParseOutput(ReadAll(Path("out.csv")));
  ASSERT_EQ(output.rows.size(), 3u);
  EXPECT_DOUBLE_EQ(output.Number(1, "time_s"), 0.015);
}

TEST_F(ToolsTest, ReplayStdinToStdout) {
  ASSERT_EQ(Run(Sim() + " --scenario flat_turns --repetitions 1 -o in.csv").exit_status, 0);
  ASSERT_EQ(Run(Replay() + " --quiet in.csv -o file.csv").exit_status, 0);
  const Result piped = Run("cat in.csv | " + Replay() + " --quiet - -o -");
  ASSERT_EQ(piped.exit_status, 0) << piped.err;
  EXPECT_TRUE(piped.err.empty()) << piped.err;
  EXPECT_EQ(piped.out, ReadAll(Path("file.csv")));
  EXPECT_GT(piped.out.size(), 1000u);
  // compass-sim to stdout, straight into replay.
  const Result chain = Run(Sim() + " --scenario rest --rest-s 2 -o - | " + Replay() +
                           " - -o -");
  ASSERT_EQ(chain.exit_status, 0) << chain.err;
  EXPECT_NE(chain.err.find("<stdin>: 200 rows"), std::string::npos) << chain.err;
}

TEST_F(ToolsTest, ReplayUsageErrors) {
  for (const std::string& args :
       {std::string(""), std::string("in.csv"), std::string("-o out.csv"),
        std::string("--mode kalman in.csv -o out.csv"), std::string("--frobnicate in.csv -o x"),
        std::string("a.csv b.csv -o x"), std::string("in.csv -o")}) {
    const Result result = Run(Replay() + " " + args);
    EXPECT_EQ(result.exit_status, 2) << args;
    EXPECT_NE(result.err.find("usage: compass-replay"), std::string::npos) << args << result.err;
  }
  const Result help = Run(Replay() + " --help");
  EXPECT_EQ(help.exit_status, 0);
  EXPECT_NE(help.out.find("--skip-bad"), std::string::npos);
}

// The soft-iron stage in compass-replay (issue 10): --soft-iron on|off,
// --soft-iron-correction, and W / its source / coverage / deviation in
// every output row.
TEST_F(ToolsTest, ReplaySoftIronFlagsAndColumns) {
  // A device with a symmetric soft iron S (m = S B + c); its correction is
  // S^-1 (scaled to det 1 by the stage).
  const std::string s = "1.06,0.03,-0.02,0.03,0.95,0.04,-0.02,0.04,1.0";
  ASSERT_EQ(Run(Sim() + " --scenario paper_a --repetitions 3 --seed 4 --soft-iron " + s +
                " --no-linear-accel -o in.csv").exit_status, 0);
  Eigen::Matrix3d soft;
  soft << 1.06, 0.03, -0.02, 0.03, 0.95, 0.04, -0.02, 0.04, 1.0;
  Eigen::Matrix3d w = soft.inverse();
  w /= std::cbrt(w.determinant());
  ReplayRecording input;
  std::string error;
  ASSERT_TRUE(ReadReplayFile(Path("in.csv").string(), &input, &error)) << error;
  const char* kW[9] = {"soft_iron_xx", "soft_iron_xy", "soft_iron_xz", "soft_iron_yx",
                       "soft_iron_yy", "soft_iron_yz", "soft_iron_zx", "soft_iron_zy",
                       "soft_iron_zz"};

  // Off: the sphere alone; W is the identity in every row.
  const Result off = Run(Replay() + " --soft-iron off in.csv -o off.csv");
  ASSERT_EQ(off.exit_status, 0) << off.err;
  EXPECT_EQ(off.err.find("soft iron"), std::string::npos) << off.err;
  const Output out_off = ParseOutput(ReadAll(Path("off.csv")));
  ASSERT_EQ(out_off.rows.size(), input.rows.size());
  for (size_t i = 0; i < out_off.rows.size(); i += 97) {
    EXPECT_EQ(out_off.rows[i][static_cast<size_t>(out_off.Column("soft_iron_source"))], "off");
    EXPECT_EQ(out_off.Number(i, "soft_iron_deviation"), 0.0);
    for (int k = 0; k < 9; ++k) EXPECT_EQ(out_off.Number(i, kW[k]), k % 4 == 0 ? 1.0 : 0.0);
  }

  // A known W: used as given from the first row; mag_cal = W (m - offset).
  char known_arg[256];
  std::snprintf(known_arg, sizeof known_arg, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g",
                w(0, 0), w(0, 1), w(0, 2), w(1, 0), w(1, 1), w(1, 2), w(2, 0), w(2, 1), w(2, 2));
  const Result known =
      Run(Replay() + " --soft-iron-correction " + known_arg + " in.csv -o known.csv");
  ASSERT_EQ(known.exit_status, 0) << known.err;
  EXPECT_NE(known.err.find("soft iron known"), std::string::npos) << known.err;
  const Output out_known = ParseOutput(ReadAll(Path("known.csv")));
  ASSERT_EQ(out_known.rows.size(), input.rows.size());
  for (size_t i = 0; i < out_known.rows.size(); i += 97) {
    EXPECT_EQ(out_known.rows[i][static_cast<size_t>(out_known.Column("soft_iron_source"))],
              "known");
    Eigen::Matrix3d row_w;
    for (int k = 0; k < 9; ++k) row_w(k / 3, k % 3) = out_known.Number(i, kW[k]);
    EXPECT_LT((row_w - w).norm(), 1e-5) << i;
    EXPECT_NEAR(out_known.Number(i, "soft_iron_deviation"), (w - Eigen::Matrix3d::Identity()).norm(),
                1e-5);
    EXPECT_EQ(out_known.Number(i, "soft_iron_coverage"), 0.0);
    const Eigen::Vector3d offset(out_known.Number(i, "offset_x_uT"),
                                 out_known.Number(i, "offset_y_uT"),
                                 out_known.Number(i, "offset_z_uT"));
    const Eigen::Vector3d cal = row_w * (input.rows[i].sample.mag_device_uT - offset);
    EXPECT_NEAR(out_known.Number(i, "mag_cal_x_uT"), cal.x(), 2e-3) << i;
    EXPECT_NEAR(out_known.Number(i, "mag_cal_z_uT"), cal.z(), 2e-3) << i;
  }
  // The known correction makes the heading better than the sphere does.
  auto heading_rms = [&](const Output& output) {
    double sum = 0.0;
    int n = 0;
    for (size_t i = 0; i < output.rows.size(); ++i) {
      const ReplayRow& row = input.rows[i];
      if (row.time_s < 3.0 || row.truth.disturbed == 1.0 || std::abs(row.truth.y_up) > 0.9) continue;
      if (output.Number(i, "heading_valid") != 1.0) continue;
      const double e = AngleDiffDeg(output.Number(i, "heading_raw_deg"), row.truth.heading_deg);
      sum += e * e;
      ++n;
    }
    return n > 100 ? std::sqrt(sum / n) : 1e9;
  };
  const double rms_off = heading_rms(out_off), rms_known = heading_rms(out_known);
  std::cout << "per-sample heading RMS: sphere " << rms_off << " deg, known W " << rms_known
            << " deg\n";
  EXPECT_LT(rms_known, rms_off);

  // On: the stage learns (identity until it adopts a W); the same numbers
  // run after run (the fits run inline at fixed sample counts).
  const Result on = Run(Replay() + " --soft-iron on in.csv -o on.csv");
  ASSERT_EQ(on.exit_status, 0) << on.err;
  EXPECT_NE(on.err.find("; soft iron "), std::string::npos) << on.err;
  const Output out_on = ParseOutput(ReadAll(Path("on.csv")));
  const std::string last_source =
      out_on.rows.back()[static_cast<size_t>(out_on.Column("soft_iron_source"))];
  EXPECT_TRUE(last_source == "identity" || last_source == "learnt") << last_source;
  EXPECT_GT(out_on.Number(out_on.rows.size() - 1, "soft_iron_coverage"), 0.0);
  ASSERT_EQ(Run(Replay() + " --quiet --soft-iron on in.csv -o on2.csv").exit_status, 0);
  EXPECT_EQ(ReadAll(Path("on.csv")), ReadAll(Path("on2.csv")));

  // Usage errors name the flag.
  for (const std::string& args :
       {std::string("--soft-iron maybe in.csv -o x.csv"),
        std::string("--soft-iron-correction 1,2 in.csv -o x.csv"),
        std::string("--soft-iron-correction 1,x,1 in.csv -o x.csv"),
        std::string("--soft-iron off --soft-iron-correction 1,1,1 in.csv -o x.csv")}) {
    const Result result = Run(Replay() + " " + args);
    EXPECT_EQ(result.exit_status, 2) << args;
    EXPECT_NE(result.err.find("--soft-iron"), std::string::npos) << args << result.err;
  }
  const Result not_spd = Run(Replay() + " --soft-iron-correction 1,0,0,0,-1,0,0,0,1 in.csv -o x.csv");
  EXPECT_EQ(not_spd.exit_status, 2);
  EXPECT_NE(not_spd.err.find("calibration.soft_iron.correction"), std::string::npos) << not_spd.err;
}

TEST_F(ToolsTest, ReplayUsesTheConfigFile) {
  ASSERT_EQ(Run(Sim() + " --scenario flat_turns --repetitions 1 -o in.csv").exit_status, 0);
  Write("east.toml", "[heading]\ndeclination_deg = 10.0\n\n[calibration]\nmode = \"rls\"\n");
#ifndef COMPASSD_TOOLS_HAVE_CONFIG
  // A build without the config module refuses --config and says why.
  const Result refused = Run(Replay() + " --config east.toml in.csv -o east.csv");
  EXPECT_EQ(refused.exit_status, 2);
  EXPECT_NE(refused.err.find("built without the config module"), std::string::npos)
      << refused.err;
  GTEST_SKIP() << "compass-replay built without the config module";
#endif
  ASSERT_EQ(Run(Replay() + " --quiet in.csv -o plain.csv").exit_status, 0);
  const Result result = Run(Replay() + " --config east.toml in.csv -o east.csv");
  ASSERT_EQ(result.exit_status, 0) << result.err;
  const Output plain = ParseOutput(ReadAll(Path("plain.csv")));
  const Output east = ParseOutput(ReadAll(Path("east.csv")));
  ASSERT_EQ(plain.rows.size(), east.rows.size());
  const size_t last = plain.rows.size() - 1;
  // heading_deg stays magnetic; true_heading_deg = heading_deg + declination_deg.
  EXPECT_NEAR(AngleDiffDeg(east.Number(last, "heading_deg"), plain.Number(last, "heading_deg")),
              0.0, 1e-6);
  EXPECT_NEAR(AngleDiffDeg(east.Number(last, "true_heading_deg"),
                           plain.Number(last, "true_heading_deg")),
              10.0, 1e-6);
  EXPECT_NEAR(AngleDiffDeg(east.Number(last, "true_heading_deg"), east.Number(last, "heading_deg")),
              10.0, 2e-3);
  EXPECT_EQ(east.Number(last, "declination_deg"), 10.0);
  EXPECT_EQ(plain.Number(last, "declination_deg"), 0.0);
  // declination_source = "wmm": the World Magnetic Model's declination at the
  // place and date (Munich, 2026-01-01: about 4.3 deg east).
  Write("wmm.toml", "[heading]\ndeclination_source = \"wmm\"\nlatitude_deg = 48.137\n"
                    "longitude_deg = 11.575\naltitude_m = 520\ndate = \"2026-01-01\"\n"
                    "wmm_file = \"" COMPASSD_SOURCE_DIR "/config/wmm/WMM2025.COF\"\n");
  const Result wmm_run = Run(Replay() + " --config wmm.toml in.csv -o wmm.csv");
  ASSERT_EQ(wmm_run.exit_status, 0) << wmm_run.err;
  EXPECT_NE(wmm_run.err.find("World Magnetic Model WMM-2025"), std::string::npos) << wmm_run.err;
  const Output wmm = ParseOutput(ReadAll(Path("wmm.csv")));
  const double declination = wmm.Number(last, "declination_deg");
  EXPECT_GT(declination, 3.5);
  EXPECT_LT(declination, 5.5);
  EXPECT_NEAR(AngleDiffDeg(wmm.Number(last, "true_heading_deg"), wmm.Number(last, "heading_deg")),
              declination, 2e-3);
  // A missing coefficient file stops the run naming it.
  Write("nofile.toml", "[heading]\ndeclination_source = \"wmm\"\nwmm_file = \"/nonexistent/W.COF\"\n");
  const Result nofile = Run(Replay() + " --config nofile.toml in.csv -o x.csv");
  EXPECT_EQ(nofile.exit_status, 2);
  EXPECT_NE(nofile.err.find("/nonexistent/W.COF: cannot open the WMM coefficient file"),
            std::string::npos) << nofile.err;
  Write("bad.toml", "[heading]\ndeclination_deg = 500.0\n");
  const Result bad = Run(Replay() + " --config bad.toml in.csv -o x.csv");
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_NE(bad.err.find("bad.toml:2"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("declination_deg"), std::string::npos) << bad.err;
  // --mode overrides the file.
  Write("buffered.toml", "[calibration]\nmode = \"buffered\"\n");
  const Result mode = Run(Replay() + " --config buffered.toml --mode rls in.csv -o m.csv");
  EXPECT_NE(mode.err.find("mode rls"), std::string::npos) << mode.err;
  const Result file_mode = Run(Replay() + " --config buffered.toml in.csv -o m.csv");
  EXPECT_NE(file_mode.err.find("mode buffered"), std::string::npos) << file_mode.err;
}

// heading_deg is the filtered heading (default on, as in the daemon),
// heading_raw_deg the per-sample one; [heading.filter] enabled = false makes
// them equal.
TEST_F(ToolsTest, ReplayFiltersTheHeading) {
  // Lying still for 20 s with no offset (so the start estimate is right):
  // 0.4 µT noise on the 20 µT horizontal field, about 1.1° per sample.
  ASSERT_EQ(Run(Sim() + " --scenario rest --rest-s 20 --offset-uT 0,0,0 -o in.csv").exit_status,
            0);
  ReplayRecording input;
  std::string error;
  ASSERT_TRUE(ReadReplayFile(Path("in.csv").string(), &input, &error)) << error;
  const Result result = Run(Replay() + " in.csv -o out.csv");
  ASSERT_EQ(result.exit_status, 0) << result.err;
  EXPECT_NE(result.err.find("(filtered)"), std::string::npos) << result.err;
  const Output out = ParseOutput(ReadAll(Path("out.csv")));
  ASSERT_EQ(out.rows.size(), input.rows.size());
  double filtered2 = 0, raw2 = 0;
  int n = 0;
  for (size_t i = 0; i < out.rows.size(); ++i) {
    if (input.rows[i].time_s < 2.0) continue;
    ASSERT_EQ(out.Number(i, "heading_valid"), 1.0);
    const double truth = input.rows[i].truth.heading_deg;
    filtered2 += std::pow(AngleDiffDeg(out.Number(i, "heading_deg"), truth), 2);
    raw2 += std::pow(AngleDiffDeg(out.Number(i, "heading_raw_deg"), truth), 2);
    ++n;
  }
  ASSERT_GT(n, 1000);
  const double filtered_rms = std::sqrt(filtered2 / n), raw_rms = std::sqrt(raw2 / n);
  std::cout << "still heading RMS: raw " << raw_rms << " deg, filtered " << filtered_rms << " deg\n";
  EXPECT_GT(raw_rms, 0.8);
  EXPECT_LT(filtered_rms, 0.5 * raw_rms);

#ifndef COMPASSD_TOOLS_HAVE_CONFIG
  GTEST_SKIP() << "the [heading.filter] part needs --config (no config module in this build)";
#endif
  Write("off.toml", "[heading.filter]\nenabled = false\n");
  const Result off = Run(Replay() + " --config off.toml in.csv -o off.csv");
  ASSERT_EQ(off.exit_status, 0) << off.err;
  EXPECT_NE(off.err.find("(heading filter off)"), std::string::npos) << off.err;
  const Output unfiltered = ParseOutput(ReadAll(Path("off.csv")));
  ASSERT_EQ(unfiltered.rows.size(), out.rows.size());
  for (size_t i = 0; i < unfiltered.rows.size(); ++i) {
    EXPECT_EQ(unfiltered.rows[i][static_cast<size_t>(unfiltered.Column("heading_deg"))],
              unfiltered.rows[i][static_cast<size_t>(unfiltered.Column("heading_raw_deg"))]);
    EXPECT_EQ(unfiltered.rows[i][static_cast<size_t>(unfiltered.Column("heading_raw_deg"))],
              out.rows[i][static_cast<size_t>(out.Column("heading_raw_deg"))]);
  }
  Write("bad_filter.toml", "[heading.filter]\nmax_gap_s = 0\n");
  const Result bad = Run(Replay() + " --config bad_filter.toml in.csv -o x.csv");
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_NE(bad.err.find("bad_filter.toml:2: heading.filter.max_gap_s"), std::string::npos)
      << bad.err;
}

TEST_F(ToolsTest, SimListAllAndDeterminism) {
  const Result list = Run(Sim() + " --list");
  ASSERT_EQ(list.exit_status, 0);
  for (const char* name : {"paper_a", "paper_b", "flat_turns", "tilted_turn", "rest",
                           "offset_step", "passing_magnet", "handheld"}) {
    EXPECT_NE(list.out.find(name), std::string::npos) << name;
  }
  ASSERT_EQ(Run("mkdir all && " + Sim() + " --all all --seed 5").exit_status, 0);
  int files = 0;
  for (const auto& entry : fs::directory_iterator(Path("all"))) {
    ReplayRecording recording;
    std::string error;
    ASSERT_TRUE(ReadReplayFile(entry.path().string(), &recording, &error)) << error;
    EXPECT_FALSE(recording.rows.empty());
    EXPECT_TRUE(recording.rows[0].truth.has_offset());
    EXPECT_TRUE(recording.rows[0].truth.has_heading());
    ++files;
  }
  EXPECT_EQ(files, 8);
  ASSERT_EQ(Run(Sim() + " --scenario passing_magnet --seed 9 --noise-uT 0.2 --soft-iron "
                        "1.05,0.98,1.0 -o a.csv").exit_status, 0);
  ASSERT_EQ(Run(Sim() + " --scenario passing_magnet --seed 9 --noise-uT 0.2 --soft-iron "
                        "1.05,0.98,1.0 -o b.csv").exit_status, 0);
  ASSERT_EQ(Run(Sim() + " --scenario passing_magnet --seed 10 --noise-uT 0.2 -o c.csv").exit_status, 0);
  EXPECT_EQ(ReadAll(Path("a.csv")), ReadAll(Path("b.csv")));
  EXPECT_NE(ReadAll(Path("a.csv")), ReadAll(Path("c.csv")));
}

TEST_F(ToolsTest, SimOptionsAreApplied) {
  ASSERT_EQ(Run(Sim() + " --scenario rest --rest-s 3 --rate-hz 50 --offset-uT 1,2,3 "
                        "--noise-uT 0 --accel-noise-mps2 0 --field-uT 30 -o r.csv").exit_status, 0);
  ReplayRecording recording;
  std::string error;
  ASSERT_TRUE(ReadReplayFile(Path("r.csv").string(), &recording, &error)) << error;
  ASSERT_EQ(recording.rows.size(), 150u);
  EXPECT_NEAR(recording.rows[1].time_s, 0.02, 1e-9);
  const ReplayRow& row = recording.rows[0];
  EXPECT_EQ(row.truth.offset_uT, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR((row.sample.mag_device_uT - row.truth.offset_uT).norm(), 30.0, 1e-3);
  EXPECT_EQ(row.truth.still, 1.0);
}

// compass-sim's soft iron (issue 10): a full 9-value matrix is applied
// (m − c = S B), and --soft-iron-random draws the model from the
// seed, prints S and W, and is reproducible.
TEST_F(ToolsTest, SimSoftIronMatrixAndRandomModel) {
  ASSERT_EQ(Run(Sim() + " --scenario tilted_turn --seed 2 --noise-uT 0 --no-linear-accel "
                        "--soft-iron 1.1,0.05,0,0.05,0.9,0,0,0,1 -o s.csv").exit_status, 0);
  ReplayRecording recording;
  std::string error;
  ASSERT_TRUE(ReadReplayFile(Path("s.csv").string(), &recording, &error)) << error;
  double lo = 1e9, hi = 0.0;
  for (const ReplayRow& row : recording.rows) {
    const double r = (row.sample.mag_device_uT - row.truth.offset_uT).norm();
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  EXPECT_GT(hi / lo, 1.05) << "an ellipsoid, not the sphere (" << lo << ".." << hi << ")";

  const Result a = Run(Sim() + " --scenario tilted_turn --seed 7 --soft-iron-random 0.15 -o a.csv");
  ASSERT_EQ(a.exit_status, 0) << a.err;
  EXPECT_NE(a.err.find("soft iron S (a = 0.15, seed 7), row major: "), std::string::npos) << a.err;
  EXPECT_NE(a.err.find("its correction W = S^-1 / cbrt(det S^-1), row major: "), std::string::npos);
  const Result b = Run(Sim() + " --scenario tilted_turn --seed 7 --soft-iron-random 0.15 -o b.csv");
  EXPECT_EQ(a.err, b.err);
  EXPECT_EQ(ReadAll(Path("a.csv")), ReadAll(Path("b.csv")));
  const Result c = Run(Sim() + " --scenario tilted_turn --seed 8 --soft-iron-random 0.15 -o c.csv");
  EXPECT_NE(a.err, c.err) << "another seed, another matrix";
  // The printed S is symmetric, within a of the identity, and is the one applied.
  const std::string key = "row major: ";
  const std::string line = a.err.substr(a.err.find(key) + key.size());
  std::vector<double> v;
  std::istringstream cells(line.substr(0, line.find('\n')));
  for (std::string cell; std::getline(cells, cell, ',');) v.push_back(std::stod(cell));
  ASSERT_EQ(v.size(), 9u);
  Eigen::Matrix3d sm;
  for (int k = 0; k < 9; ++k) sm(k / 3, k % 3) = v[static_cast<size_t>(k)];
  EXPECT_LT((sm - sm.transpose()).norm(), 1e-5);
  EXPECT_LE((sm - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 0.15 + 1e-6);
  ASSERT_EQ(Run(Sim() + " --scenario tilted_turn --seed 7 --soft-iron " + line.substr(0, line.find('\n')) +
                " -o d.csv").exit_status, 0);
  ReplayRecording random_run, explicit_run;
  ASSERT_TRUE(ReadReplayFile(Path("a.csv").string(), &random_run, &error)) << error;
  ASSERT_TRUE(ReadReplayFile(Path("d.csv").string(), &explicit_run, &error)) << error;
  ASSERT_EQ(random_run.rows.size(), explicit_run.rows.size());
  EXPECT_LT((random_run.rows[500].sample.mag_device_uT - explicit_run.rows[500].sample.mag_device_uT)
                .norm(), 1e-3);

  for (const std::string& args : {std::string("--scenario rest --soft-iron-random 0.5 -o x"),
                                  std::string("--scenario rest --soft-iron-random -1 -o x"),
                                  std::string("--scenario rest --soft-iron-random 0.1 "
                                              "--soft-iron 1,1,1 -o x")}) {
    const Result result = Run(Sim() + " " + args);
    EXPECT_EQ(result.exit_status, 2) << args;
    EXPECT_NE(result.err.find("--soft-iron-random"), std::string::npos) << args << result.err;
  }
}

TEST_F(ToolsTest, SimUsageErrors) {
  for (const std::string& args :
       {std::string(""), std::string("--scenario nope -o x.csv"),
        std::string("--scenario paper_a"), std::string("--scenario paper_a --repetitions 9 -o x"),
        std::string("--scenario rest --rate-hz abc -o x"),
        std::string("--scenario rest --offset-uT 1,2 -o x"), std::string("--bogus 1")}) {
    const Result result = Run(Sim() + " " + args);
    EXPECT_EQ(result.exit_status, 2) << args;
    EXPECT_NE(result.err.find("usage: compass-sim"), std::string::npos) << args << result.err;
  }
  const Result repetitions = Run(Sim() + " --scenario paper_a --repetitions 9 -o x");
  EXPECT_NE(repetitions.err.find("1 to 5"), std::string::npos) << repetitions.err;
}

}  // namespace
}  // namespace compassd
