// compass-replay — run a calibrator and the heading solver over a recorded
// CSV file or LCM log, exactly as the daemon would, and write one output row
// per input sample.
//
//   compass-replay [--mode rls|buffered] [--config FILE] [--skip-bad] [--quiet]
//                  [--channel NAME] INPUT -o OUTPUT.csv   ("-" = stdin / stdout)
//
// Input: the replay format (src/io/replay_format.h), or an LCM log as
// lcm-logger writes it (src/io/lcm_log_reader.h; told apart by its sync
// word): its raw_t messages on --channel (default COMPASS_RAW, the daemon's
// [lcm] raw_channel), time_s = raw_t.utime / 1e6. A bad log (truncated
// event, wrong type fingerprint, no such channel) is an error naming the
// file and the event, whatever --skip-bad says. Output columns:
//   time_s                          as in the input row
//   offset_{x,y,z}_uT, field_uT     the calibrator's estimate after consuming the row
//   mag_cal_{x,y,z}_uT              the row's magnetometer corrected by that estimate
//   heading_deg                     magnetic heading after the heading filter
//                                   ([heading.filter], compassd/heading_filter.h;
//                                   on by default, as in the daemon), [0, 360);
//                                   empty when invalid
//   pitch_deg, roll_deg             eq. 3 of the paper (compassd/heading_solver.h)
//   state                           uncalibrated / converging / calibrated / disturbed
//   confidence                      [0, 1]
//   disturbed                       1 if the calibrator found the row inconsistent,
//                                   or the vertical field check kept it from the
//                                   calibrator ([calibration.vertical_check])
//   heading_valid                   1 if heading_deg is present
//   accepted                        1 if the row updated the estimate
//   heading_raw_deg                 the per-sample magnetic heading before the
//                                   filter (= heading_deg when the filter is
//                                   disabled); empty when invalid
//   true_heading_deg                heading_deg + the declination, [0, 360);
//                                   empty when invalid
//   declination_deg                 the declination used (east positive): [heading]
//                                   declination_deg, or the World Magnetic Model's
//                                   with declination_source = "wmm" (at [heading]
//                                   date, else today; geomag/true_north.h)
//   soft_iron_source                the soft-iron correction W after the row
//                                   (compassd/soft_iron_status.h): off (no stage),
//                                   identity (learning, none adopted), learnt, known
//   soft_iron_coverage              share of the stage's direction bins holding
//                                   samples, [0, 1] (0 when off or known)
//   soft_iron_deviation             ||W / cbrt(det W) - I||_F
//   soft_iron_{xx,xy,xz,yx,yy,yz,zx,zy,zz}
//                                   W, row major (the identity without a stage);
//                                   mag_cal = W (mag - offset)
// --soft-iron on|off overrides [calibration.soft_iron] enabled (off also
// drops a configured correction: the sphere alone); --soft-iron-correction
// gives a known W (3 diagonal or 9 row-major values, scaled to det W = 1),
// as [calibration.soft_iron] correction with use_known_correction = true.
// The stage fits inline at fixed sample counts, so a replay gives the same
// numbers run after run.
// Options come from the same TOML file and defaults as the daemon
// ([calibration], [calibration.vertical_check], [heading], [heading.filter]);
// as in the daemon, each row passes the vertical field check
// (compassd/vertical_field_monitor.h) before the calibrator; --mode overrides
// calibration.mode.
//
// Exit status: 0 success; 2 the command line, config file or input is wrong
// (usage, unreadable input, a malformed row without --skip-bad); 1 the output
// could not be written. The output file is written beside its final name
// and renamed into place only on success: a failed run never leaves a
// truncated file that looks complete.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "compassd/calibration.h"
#include "compassd/calibrator.h"
#include "compassd/calibrator_options.h"
#include "compassd/heading_filter.h"
#include "compassd/heading_solver.h"
#include "compassd/soft_iron_status.h"
#include "compassd/vertical_field_monitor.h"
#include "io/csv_writer.h"
#ifdef COMPASSD_REPLAY_HAS_LCMLOG
#include "io/lcm_log_reader.h"
#endif
#include "io/replay_reader.h"
#ifdef COMPASSD_REPLAY_HAS_CONFIG
#include "config/config_loader.h"
#include "geomag/apply_true_north.h"
#endif

namespace compassd {
namespace {

constexpr const char kUsage[] =
    "usage: compass-replay [--mode rls|buffered] [--config FILE] [--skip-bad] [--quiet]\n"
    "                      [--soft-iron on|off] [--soft-iron-correction W]\n"
    "                      [--channel NAME] INPUT.csv|INPUT.lcmlog -o OUTPUT.csv\n"
    "                      (\"-\" = stdin / stdout)\n";

constexpr const char kHelp[] =
    "\n"
    "Runs the hard-iron calibrator and the tilt-compensated heading solver over a\n"
    "recorded CSV file (columns time_s, mag_{x,y,z}_uT, accel_{x,y,z}_mps2; other\n"
    "columns ignored) and writes one row per input row: the offset estimate after\n"
    "that row, the corrected field, heading, pitch, roll, calibration state.\n"
    "An LCM log (lcm-logger) of the daemon's raw_t channel is read as well.\n"
    "\n"
    "  --mode rls|buffered  calibrator (default: calibration.mode of the config, rls)\n"
    "  --config FILE        the daemon's TOML config ([calibration], [heading],\n"
    "                       [heading.filter] are used)\n"
    "  -o, --output FILE    output CSV (required; - = stdout)\n"
    "  --soft-iron on|off   the soft-iron stage (default: [calibration.soft_iron]\n"
    "                       enabled of the config; off = the sphere alone)\n"
    "  --soft-iron-correction a,b,c | w11,...,w33\n"
    "                       a known soft-iron correction W (diagonal or row major,\n"
    "                       symmetric positive definite), used as given\n"
    "  --channel NAME       raw_t channel of an LCM log input (default COMPASS_RAW)\n"
    "  --skip-bad           skip malformed rows (reported on stderr) instead of failing\n"
    "  --quiet              no summary on stderr\n"
    "  -h, --help           this text\n"
    "\n"
    "Exit status: 0 ok, 1 output not writable, 2 bad command line, config or input.\n";

constexpr int kExitOk = 0;
constexpr int kExitWriteFailed = 1;
constexpr int kExitBadInput = 2;
constexpr int kMaxReportedBadRows = 20;

int UsageError(const std::string& message) {
  std::cerr << "compass-replay: " << message << "\n" << kUsage;
  return kExitBadInput;
}

const std::vector<std::string> kOutputColumns = {
    "time_s",        "offset_x_uT",  "offset_y_uT",   "offset_z_uT", "field_uT",
    "mag_cal_x_uT",  "mag_cal_y_uT", "mag_cal_z_uT",  "heading_deg", "pitch_deg",
    "roll_deg",      "state",        "confidence",    "disturbed",   "heading_valid",
    "accepted",      "heading_raw_deg", "true_heading_deg", "declination_deg",
    "soft_iron_source", "soft_iron_coverage", "soft_iron_deviation",
    "soft_iron_xx",  "soft_iron_xy", "soft_iron_xz",  "soft_iron_yx", "soft_iron_yy",
    "soft_iron_yz",  "soft_iron_zx", "soft_iron_zy",  "soft_iron_zz"};

struct Arguments {
  std::string input;
  std::string output;
  std::string config_path;
  std::string channel = "COMPASS_RAW";
  bool mode_given = false;
  CalibratorMode mode = CalibratorMode::kRls;
  bool skip_bad = false;
  bool quiet = false;
  int soft_iron = -1;  // --soft-iron: -1 = as configured, 0 = off, 1 = on
  bool correction_given = false;
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();  // --soft-iron-correction
};

// "a,b,c" (diagonal) or nine row-major values.
bool ParseCorrection(const std::string& text, Eigen::Matrix3d* w) {
  std::vector<double> values;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    const std::string cell =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    char* end = nullptr;
    const double value = std::strtod(cell.c_str(), &end);
    if (cell.empty() || end != cell.c_str() + cell.size() || !std::isfinite(value)) return false;
    values.push_back(value);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (values.size() == 3) {
    *w = Eigen::Vector3d(values[0], values[1], values[2]).asDiagonal();
    return true;
  }
  if (values.size() != 9) return false;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) (*w)(r, c) = values[static_cast<std::size_t>(3 * r + c)];
  }
  return true;
}

// Returns -1 to continue, else an exit status.
int ParseArguments(int argc, char** argv, Arguments* args) {
  bool have_input = false, have_output = false;
  for (int i = 1; i < argc; ++i) {
    std::string_view arg = argv[i];
    std::string value;
    auto take_value = [&](std::string_view name) -> bool {
      // --name=value or --name value
      if (arg.size() > name.size() && arg.substr(0, name.size()) == name &&
          arg[name.size()] == '=') {
        value = std::string(arg.substr(name.size() + 1));
        return true;
      }
      if (arg != name) return false;
      if (i + 1 >= argc) {
        value.clear();
        throw std::string(std::string(name) + " needs a value");
      }
      value = argv[++i];
      return true;
    };
    try {
      if (arg == "-h" || arg == "--help") {
        std::cout << kUsage << kHelp;
        return kExitOk;
      } else if (take_value("--mode")) {
        if (!ParseCalibratorMode(value, &args->mode)) {
          return UsageError("--mode: '" + value + "' is not a calibrator (rls or buffered)");
        }
        args->mode_given = true;
      } else if (take_value("--soft-iron")) {
        if (value != "on" && value != "off") {
          return UsageError("--soft-iron: '" + value + "' is neither on nor off");
        }
        args->soft_iron = value == "on" ? 1 : 0;
      } else if (take_value("--soft-iron-correction")) {
        if (!ParseCorrection(value, &args->correction)) {
          return UsageError("--soft-iron-correction: '" + value +
                            "' is not 3 (diagonal) or 9 (row-major) numbers separated by commas");
        }
        args->correction_given = true;
      } else if (take_value("--channel")) {
        if (value.empty()) return UsageError("--channel: empty channel name");
        args->channel = value;
      } else if (take_value("--config")) {
        args->config_path = value;
      } else if (take_value("--output") || take_value("-o")) {
        if (have_output) return UsageError("the output is given twice");
        args->output = value;
        have_output = true;
      } else if (arg == "--skip-bad") {
        args->skip_bad = true;
      } else if (arg == "--quiet") {
        args->quiet = true;
      } else if (arg.size() > 1 && arg[0] == '-') {
        return UsageError("unknown option '" + std::string(arg) + "'");
      } else {
        if (have_input) return UsageError("more than one input file ('" + args->input +
                                          "' and '" + std::string(arg) + "')");
        args->input = std::string(arg);
        have_input = true;
      }
    } catch (const std::string& message) {
      return UsageError(message);
    }
  }
  if (!have_input) return UsageError("no input file (use - for stdin)");
  if (!have_output) return UsageError("no output file: -o OUTPUT.csv (use -o - for stdout)");
  if (args->output.empty()) return UsageError("-o: empty file name");
  return -1;
}

int Run(const Arguments& args) {
  CalibratorOptions calibrator_options;
  HeadingOptions heading_options;
  HeadingFilterOptions filter_options;
  VerticalFieldMonitorOptions vertical_check_options;
  if (!args.config_path.empty()) {
#ifdef COMPASSD_REPLAY_HAS_CONFIG
    DaemonConfig config;
    std::string error;
    if (!LoadConfigFile(args.config_path, &config, &error)) {
      std::cerr << "compass-replay: config rejected:\n" << error << "\n";
      return kExitBadInput;
    }
    calibrator_options = config.calibration;
    heading_options = config.heading;
    filter_options = config.heading_filter;
    vertical_check_options = config.vertical_check;
    // The declination ([heading] declination_source): a replay has no saved
    // calibration, so the date is [heading] date or today.
    TrueNorth true_north;
    const double now_unix_s = static_cast<double>(std::time(nullptr));
    if (!ApplyTrueNorth(config.true_north, now_unix_s, 0.0, &heading_options, &calibrator_options,
                        &true_north, &error)) {
      std::cerr << "compass-replay: " << args.config_path << ": " << error << "\n";
      return kExitBadInput;
    }
    for (const std::string& warning : true_north.warnings) {
      std::cerr << "compass-replay: warning: " << warning << "\n";
    }
    if (!args.quiet) std::cerr << "compass-replay: " << true_north.summary << "\n";
#else
    std::cerr << "compass-replay: built without the config module; --config is unavailable\n";
    return kExitBadInput;
#endif
  }
  if (args.mode_given) calibrator_options.mode = args.mode;
  if (args.soft_iron == 0) {
    calibrator_options.soft_iron.enabled = false;
    calibrator_options.soft_iron.use_known_correction = false;
  } else if (args.soft_iron == 1) {
    calibrator_options.soft_iron.enabled = true;
  }
  if (args.correction_given) {
    if (args.soft_iron == 0) {
      return UsageError("--soft-iron-correction with --soft-iron off: the stage is off");
    }
    calibrator_options.soft_iron.use_known_correction = true;
    calibrator_options.soft_iron.known_correction = args.correction;
  }
  std::string error;
  if (!calibrator_options.Validate(&error) || !heading_options.Validate(&error) ||
      !filter_options.Validate(&error) || !vertical_check_options.Validate(&error)) {
    std::cerr << "compass-replay: invalid options: " << error << "\n";
    return kExitBadInput;
  }
  std::unique_ptr<Calibrator> calibrator = MakeCalibrator(calibrator_options);
  if (!calibrator) {
    std::cerr << "compass-replay: no calibrator for mode " << ToString(calibrator_options.mode)
              << "\n";
    return kExitBadInput;
  }

  // Input: an LCM log (read whole) or CSV (streamed).
  std::ifstream input_file;
  std::istream* input = &std::cin;
  std::string input_name = "<stdin>";
  ReplayRecording log_recording;
#ifdef COMPASSD_REPLAY_HAS_LCMLOG
  const bool from_log = args.input != "-" && IsLcmLogFile(args.input);
#else
  const bool from_log = false;
#endif
  if (from_log) {
#ifdef COMPASSD_REPLAY_HAS_LCMLOG
    LcmLogRawStatistics log_statistics;
    if (!ReadLcmLogRecording(args.input, args.channel, &log_recording, &log_statistics,
                             &error)) {
      std::cerr << "compass-replay: " << error << "\n";
      return kExitBadInput;
    }
    input_name = args.input;
    if (!args.quiet && (log_statistics.lost_samples > 0 || log_statistics.restarts > 0)) {
      std::cerr << "compass-replay: " << input_name << ": " << log_statistics.lost_samples
                << " raw samples missing (raw_t.sequence gaps), " << log_statistics.restarts
                << " daemon restarts in the log\n";
    }
#endif
  } else if (args.input != "-") {
    input_file.open(args.input, std::ios::binary);
    if (!input_file) {
      std::cerr << "compass-replay: " << args.input << ": cannot open: " << std::strerror(errno)
                << "\n";
      return kExitBadInput;
    }
    input = &input_file;
    input_name = args.input;
  }
  ReplayReader reader(*input, input_name);
  if (!from_log && !reader.Open(&error)) {
    std::cerr << "compass-replay: " << error << "\n";
    return kExitBadInput;
  }

  // Output (a temporary beside the final name, renamed on success).
  const bool to_stdout = args.output == "-";
  const std::string temporary = args.output + ".tmp";
  std::ofstream output_file;
  std::ostream* output = &std::cout;
  if (!to_stdout) {
    output_file.open(temporary, std::ios::binary | std::ios::trunc);
    if (!output_file) {
      std::cerr << "compass-replay: " << temporary << ": cannot create: " << std::strerror(errno)
                << "\n";
      return kExitWriteFailed;
    }
    output = &output_file;
  }
  auto discard_output = [&] {
    if (!to_stdout) {
      output_file.close();
      std::remove(temporary.c_str());
    }
  };
  CsvWriter writer(*output, to_stdout ? "<stdout>" : args.output, kOutputColumns);
  if (!writer.WriteHeader(&error)) {
    std::cerr << "compass-replay: " << error << "\n";
    discard_output();
    return kExitWriteFailed;
  }

  HeadingFilter heading_filter(filter_options);
  VerticalFieldMonitor vertical_check(vertical_check_options);
  int64_t rows = 0, bad_rows = 0, valid_headings = 0;
  ReplayRow row;
  size_t next_log_row = 0;
  auto next_row = [&]() {
    if (!from_log) return reader.Next(&row, &error);
    if (next_log_row >= log_recording.rows.size()) return ReplayReader::Status::kEnd;
    row = log_recording.rows[next_log_row++];
    return ReplayReader::Status::kRow;
  };
  while (true) {
    const ReplayReader::Status status = next_row();
    if (status == ReplayReader::Status::kEnd) break;
    if (status == ReplayReader::Status::kError ||
        (status == ReplayReader::Status::kBadRow && !args.skip_bad)) {
      std::cerr << "compass-replay: " << error << "\n";
      if (status == ReplayReader::Status::kBadRow) {
        std::cerr << "compass-replay: (use --skip-bad to skip malformed rows)\n";
      }
      discard_output();
      return kExitBadInput;
    }
    if (status == ReplayReader::Status::kBadRow) {
      ++bad_rows;
      if (bad_rows <= kMaxReportedBadRows) {
        std::cerr << "compass-replay: skipped: " << error << "\n";
      } else if (bad_rows == kMaxReportedBadRows + 1) {
        std::cerr << "compass-replay: (further malformed rows are counted, not shown)\n";
      }
      continue;
    }
    ++rows;
    const SampleVerdict verdict =
        AddMonitored(calibrator.get(), &vertical_check, row.time_s, row.sample.mag_device_uT,
                     row.sample.accel_device_mps2);
    const CalibrationEstimate& estimate = calibrator->estimate();
    const Eigen::Vector3d mag_cal_uT = estimate.Correct(row.sample.mag_device_uT);
    const HeadingSolution heading =
        SolveHeading(mag_cal_uT, row.sample.accel_device_mps2, heading_options);
    const FilteredHeading filtered = heading_filter.Update(row.time_s, heading, mag_cal_uT,
                                                           row.sample.accel_device_mps2);
    valid_headings += heading.valid();
    constexpr double kEmpty = std::numeric_limits<double>::quiet_NaN();

    writer.AddNumber(row.time_s, 6);
    for (int i = 0; i < 3; ++i) writer.AddNumber(estimate.offset_uT[i], 4);
    writer.AddNumber(estimate.field_uT, 4);
    for (int i = 0; i < 3; ++i) writer.AddNumber(mag_cal_uT[i], 4);
    writer.AddNumber(filtered.valid ? filtered.magnetic_heading_deg : kEmpty, 3);
    writer.AddNumber(heading.pitch_deg, 3);
    writer.AddNumber(heading.roll_deg, 3);
    writer.AddText(ToString(estimate.state));
    writer.AddNumber(estimate.confidence, 4);
    writer.AddInteger(verdict.disturbed ? 1 : 0);
    writer.AddInteger(heading.valid() ? 1 : 0);
    writer.AddInteger(verdict.accepted ? 1 : 0);
    writer.AddNumber(heading.valid() ? heading.magnetic_heading_deg : kEmpty, 3);
    writer.AddNumber(filtered.valid ? filtered.true_heading_deg : kEmpty, 3);
    writer.AddNumber(heading_options.declination_deg, 3);
    const SoftIronStatus soft_iron = SoftIronStatusOf(*calibrator);
    writer.AddText(ToString(soft_iron.source));
    writer.AddNumber(soft_iron.coverage, 4);
    writer.AddNumber(soft_iron.deviation, 6);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) writer.AddNumber(soft_iron.correction(r, c), 6);
    }
    if (!writer.EndRow(&error)) {
      std::cerr << "compass-replay: " << error << "\n";
      discard_output();
      return kExitWriteFailed;
    }
  }
  if (!writer.Flush(&error)) {
    std::cerr << "compass-replay: " << error << "\n";
    discard_output();
    return kExitWriteFailed;
  }
  if (!to_stdout) {
    output_file.close();
    if (!output_file || std::rename(temporary.c_str(), args.output.c_str()) != 0) {
      std::cerr << "compass-replay: " << args.output << ": cannot write: " << std::strerror(errno)
                << "\n";
      std::remove(temporary.c_str());
      return kExitWriteFailed;
    }
  }
  if (!args.quiet) {
    const CalibrationEstimate& estimate = calibrator->estimate();
    const CalibratorCost cost = calibrator->cost();
    std::ostringstream summary;
    summary.setf(std::ios::fixed);
    summary.precision(3);
    summary << "compass-replay: " << input_name << ": " << rows << " rows";
    if (bad_rows > 0 || args.skip_bad) summary << ", " << bad_rows << " malformed rows skipped";
    summary << "; mode " << ToString(calibrator->mode()) << ", final offset ("
            << estimate.offset_uT.x() << ", " << estimate.offset_uT.y() << ", "
            << estimate.offset_uT.z() << ") uT, field " << estimate.field_uT << " uT, state "
            << ToString(estimate.state) << ", " << valid_headings << " valid headings"
            << (filter_options.enabled ? " (filtered)" : " (heading filter off)");
    if (cost.fits > 0) {
      summary << ", " << cost.fits << " fits, " << cost.total_fit_cpu_ns / 1e6 << " ms fit CPU";
    }
    const SoftIronStatus soft_iron = SoftIronStatusOf(*calibrator);
    if (soft_iron.source != SoftIronSource::kOff) {
      summary << "; soft iron " << ToString(soft_iron.source) << ", deviation "
              << soft_iron.deviation << ", coverage " << soft_iron.coverage << ", "
              << soft_iron.fits << " ellipsoid fits (" << soft_iron.adoptions << " adopted, "
              << soft_iron.fallbacks << " fallbacks, " << soft_iron.fit_cpu_ns / 1e6
              << " ms CPU)";
    }
    std::cerr << summary.str() << "\n";
  }
  return kExitOk;
}

}  // namespace
}  // namespace compassd

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(false);
  compassd::Arguments args;
  const int parsed = compassd::ParseArguments(argc, argv, &args);
  if (parsed >= 0) return parsed;
  try {
    return compassd::Run(args);
  } catch (const std::exception& e) {
    std::cerr << "compass-replay: " << e.what() << "\n";
    return compassd::kExitWriteFailed;
  }
}
