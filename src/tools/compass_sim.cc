// compass-sim — write simulated recordings in the replay format, with the
// truth columns of the BROAD files (truth_heading_deg, truth_y_up,
// truth_still, truth_offset_{x,y,z}_uT) plus truth_disturbed.
//
//   compass-sim --scenario NAME [options] -o FILE      (- = stdout)
//   compass-sim --all DIR [options]                    (DIR/NAME.csv for every scenario)
//   compass-sim --list
//
// The scenarios and their parameters are those of
// src/sim/scenario_simulator.h; the physics is src/sim/sim_types.h.
//
// Exit status: 0 success; 2 bad command line; 1 the output could not be
// written (the file is written under a temporary name and renamed on
// success).
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/LU>

#include "io/replay_format.h"
#include "io/replay_writer.h"
#include "sim/scenario_simulator.h"

namespace compassd {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitWriteFailed = 1;
constexpr int kExitUsage = 2;

constexpr const char kUsage[] =
    "usage: compass-sim --scenario NAME [options] -o FILE    (- = stdout)\n"
    "       compass-sim --all DIR [options]\n"
    "       compass-sim --list\n";

constexpr const char kHelp[] =
    "\n"
    "Writes a simulated magnetometer + accelerometer recording (replay CSV format,\n"
    "with truth columns) for one of the scenarios listed by --list.\n"
    "\n"
    "  --scenario NAME          scenario (see --list)\n"
    "  --all DIR                write DIR/NAME.csv for every scenario\n"
    "  --repetitions N          motions / turns / passes / minutes (see --list; default per scenario)\n"
    "  --seed S                 random seed, integer >= 0 (default 1)\n"
    "  --rate-hz R              sample rate (default 100)\n"
    "  --noise-uT X             magnetometer noise sigma per axis (default 0.4)\n"
    "  --quantum-uT Q           magnetometer LSB, 0 = none (default 0)\n"
    "  --accel-noise-mps2 X     accelerometer noise sigma (default 0.02)\n"
    "  --offset-uT x,y,z        hard-iron offset (default 45,-30,80)\n"
    "  --soft-iron a,b,c        soft-iron matrix: diagonal (3 values) or row-major (9 values)\n"
    "  --soft-iron-random A     a random symmetric soft iron S = I + (E + E^T)/2, every\n"
    "                           entry of E uniform in [-A, A] (0 <= A <= 0.3), drawn from\n"
    "                           --seed; S and its correction W are printed on stderr\n"
    "  --field-uT F             Earth's field magnitude (default 48)\n"
    "  --dip-deg D              inclination, + = downwards (default 65)\n"
    "  --no-linear-accel        accelerometer sees gravity only\n"
    "  --motion-period-s T      one figure of eight / swing (default 2)\n"
    "  --coil-rest-s S          rest in the coil after paper_a/paper_b (default 5)\n"
    "  --turn-period-s S        one 360-degree turn (default 20)\n"
    "  --rest-s S               rest scenario: seconds per repetition (default 60)\n"
    "  --offset-step-uT x,y,z   offset_step scenario: the jump (default 60,0,0)\n"
    "  --magnet-peak-uT P       passing magnet peak (default 80)\n"
    "  --magnet-duration-s D    passing magnet duration (default 2)\n"
    "  --phases                 print the scenario's phases (start, end, label) on stderr\n"
    "  -o, --output FILE        output file (- = stdout)\n"
    "  -h, --help               this text\n";

int UsageError(const std::string& message) {
  std::cerr << "compass-sim: " << message << "\n" << kUsage;
  return kExitUsage;
}

bool ParseDouble(std::string_view text, double* value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), *value);
  return result.ec == std::errc() && result.ptr == text.data() + text.size() &&
         std::isfinite(*value);
}

bool ParseList(std::string_view text, std::vector<double>* values) {
  values->clear();
  size_t start = 0;
  while (true) {
    const size_t comma = text.find(',', start);
    double value;
    if (!ParseDouble(text.substr(start, comma == std::string_view::npos ? std::string_view::npos
                                                                         : comma - start),
                     &value)) {
      return false;
    }
    values->push_back(value);
    if (comma == std::string_view::npos) return true;
    start = comma + 1;
  }
}

// The soft-iron model: S = I + (E + Eᵀ)/2, every entry of E uniform
// in [−a, a], from its own generator seeded by `seed` (the samples' noise
// stream is not disturbed by drawing it).
Eigen::Matrix3d RandomSoftIron(double a, uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x50F7150F7150F715ull);
  std::uniform_real_distribution<double> uniform(-a, a);
  Eigen::Matrix3d e;
  for (int k = 0; k < 9; ++k) e(k / 3, k % 3) = uniform(rng);
  return Eigen::Matrix3d::Identity() + 0.5 * (e + e.transpose());
}

void PrintList() {
  std::cout << "scenarios (name, repetitions: meaning default/max, summary):\n";
  for (const SimScenarioInfo& info : SimScenarios()) {
    std::cout << "  " << std::left << std::setw(15) << info.name << " " << info.repetitions
              << " " << info.default_repetitions << "/" << info.max_repetitions << ": "
              << info.summary << "\n";
  }
}

bool WriteScenario(const SimScenarioOptions& options, const std::string& path, bool print_phases,
                   std::string* error) {
  ScenarioSimulator sim(options);
  if (print_phases) {
    std::cerr << "phases of " << ToString(options.scenario) << " (" << sim.duration_s()
              << " s, " << sim.sample_count() << " samples):\n";
    for (const SimPhase& phase : sim.phases()) {
      std::cerr << "  " << std::fixed << std::setprecision(2) << std::setw(8) << phase.start_s
                << " " << std::setw(8) << phase.end_s << "  " << phase.label
                << (phase.still ? " [still]" : "") << (phase.disturbed ? " [disturbed]" : "")
                << (phase.in_coil ? " [coil]" : "") << "\n";
    }
  }
  const bool to_stdout = path == "-";
  const std::string temporary = path + ".tmp";
  std::ofstream file;
  if (!to_stdout) {
    file.open(temporary, std::ios::binary | std::ios::trunc);
    if (!file) {
      *error = temporary + ": cannot create: " + std::strerror(errno);
      return false;
    }
  }
  std::ostream& out = to_stdout ? std::cout : file;
  ReplayWriter writer(out, to_stdout ? "<stdout>" : path, /*with_truth=*/true);
  bool ok = writer.WriteHeader(error);
  SimSample sample;
  ReplayRow row;
  while (ok && sim.Next(&sample)) {
    row.time_s = sample.time_s;
    row.sample = sample.imu;
    row.truth.heading_deg = sample.truth.heading_deg;
    row.truth.y_up = sample.truth.y_up;
    row.truth.still = sample.truth.still ? 1.0 : 0.0;
    row.truth.offset_uT = sample.truth.offset_uT;
    row.truth.disturbed = sample.truth.disturbed ? 1.0 : 0.0;
    ok = writer.Write(row, error);
  }
  ok = ok && writer.Flush(error);
  if (!to_stdout) {
    file.close();
    if (ok && (!file || std::rename(temporary.c_str(), path.c_str()) != 0)) {
      *error = path + ": cannot write: " + std::strerror(errno);
      ok = false;
    }
    if (!ok) std::remove(temporary.c_str());
  }
  return ok;
}

int Main(int argc, char** argv) {
  SimScenarioOptions options;
  bool have_scenario = false, list = false, print_phases = false;
  std::string output, all_dir;
  std::vector<double> values;
  bool soft_iron_given = false;
  double soft_iron_random = -1.0;  // --soft-iron-random A (< 0: not given)
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << kUsage << kHelp;
      return kExitOk;
    }
    if (arg == "--list") {
      list = true;
      continue;
    }
    if (arg == "--no-linear-accel") {
      options.device.linear_acceleration = false;
      continue;
    }
    if (arg == "--phases") {
      print_phases = true;
      continue;
    }
    // Every other option takes a value: --name value or --name=value.
    std::string name(arg), value;
    const size_t equals = name.find('=');
    if (name.rfind("--", 0) == 0 && equals != std::string::npos) {
      value = name.substr(equals + 1);
      name = name.substr(0, equals);
    } else if (name.size() > 1 && name[0] == '-') {
      if (i + 1 >= argc) return UsageError(name + " needs a value");
      value = argv[++i];
    } else {
      return UsageError("unexpected argument '" + name + "'");
    }
    double number = 0.0;
    auto need_number = [&](double* target) {
      if (!ParseDouble(value, &number)) return false;
      *target = number;
      return true;
    };
    auto need_vector = [&](Eigen::Vector3d* target) {
      if (!ParseList(value, &values) || values.size() != 3) return false;
      *target = Eigen::Vector3d(values[0], values[1], values[2]);
      return true;
    };
    bool ok = true;
    if (name == "--scenario") {
      ok = ParseSimScenario(value, &options.scenario);
      if (!ok) return UsageError("--scenario: unknown scenario '" + value + "' (see --list)");
      have_scenario = true;
    } else if (name == "--all") {
      all_dir = value;
    } else if (name == "-o" || name == "--output") {
      output = value;
    } else if (name == "--repetitions") {
      ok = need_number(&number) && number == std::floor(number) && number >= 1 && number <= 1000;
      options.repetitions = static_cast<int>(number);
    } else if (name == "--seed") {
      ok = need_number(&number) && number == std::floor(number) && number >= 0 && number < 9e15;
      options.device.seed = static_cast<uint64_t>(number);
    } else if (name == "--rate-hz") {
      ok = need_number(&options.device.rate_hz);
    } else if (name == "--noise-uT") {
      ok = need_number(&options.device.mag_noise_uT);
    } else if (name == "--quantum-uT") {
      ok = need_number(&options.device.mag_quantum_uT);
    } else if (name == "--accel-noise-mps2") {
      ok = need_number(&options.device.accel_noise_mps2);
    } else if (name == "--offset-uT") {
      ok = need_vector(&options.device.hard_iron_offset_uT);
    } else if (name == "--soft-iron-random") {
      ok = need_number(&soft_iron_random) && soft_iron_random >= 0.0 && soft_iron_random <= 0.3;
      if (!ok) return UsageError("--soft-iron-random: '" + value + "' is not a number in [0, 0.3]");
    } else if (name == "--soft-iron") {
      soft_iron_given = true;
      ok = ParseList(value, &values) && (values.size() == 3 || values.size() == 9);
      if (ok && values.size() == 3) {
        options.device.soft_iron = Eigen::Vector3d(values[0], values[1], values[2]).asDiagonal();
      } else if (ok) {
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) options.device.soft_iron(r, c) = values[static_cast<size_t>(3 * r + c)];
        }
      }
    } else if (name == "--field-uT") {
      ok = need_number(&options.device.earth_field_uT);
    } else if (name == "--dip-deg") {
      ok = need_number(&options.device.dip_deg);
    } else if (name == "--motion-period-s") {
      ok = need_number(&options.motion_period_s);
    } else if (name == "--coil-rest-s") {
      ok = need_number(&options.coil_rest_s);
    } else if (name == "--turn-period-s") {
      ok = need_number(&options.turn_period_s);
    } else if (name == "--rest-s") {
      ok = need_number(&options.rest_duration_s);
    } else if (name == "--offset-step-uT") {
      ok = need_vector(&options.offset_step_uT);
    } else if (name == "--magnet-peak-uT") {
      ok = need_number(&options.magnet_peak_uT);
    } else if (name == "--magnet-duration-s") {
      ok = need_number(&options.magnet_duration_s);
    } else {
      return UsageError("unknown option '" + name + "'");
    }
    if (!ok) return UsageError(name + ": invalid value '" + value + "'");
  }
  if (list) {
    PrintList();
    return kExitOk;
  }
  if (soft_iron_random >= 0.0) {
    if (soft_iron_given) return UsageError("--soft-iron-random excludes --soft-iron");
    options.device.soft_iron = RandomSoftIron(soft_iron_random, options.device.seed);
    const Eigen::Matrix3d& m = options.device.soft_iron;
    Eigen::Matrix3d w = m.inverse();
    w /= std::cbrt(w.determinant());
    std::ostringstream text;
    text.precision(6);
    text << "compass-sim: soft iron S (a = " << soft_iron_random << ", seed "
         << options.device.seed << "), row major: ";
    for (int k = 0; k < 9; ++k) text << (k ? "," : "") << m(k / 3, k % 3);
    text << "\ncompass-sim: its correction W = S^-1 / cbrt(det S^-1), row major: ";
    for (int k = 0; k < 9; ++k) text << (k ? "," : "") << w(k / 3, k % 3);
    std::cerr << text.str() << "\n";
  }
  if (!all_dir.empty()) {
    if (have_scenario || !output.empty()) return UsageError("--all excludes --scenario and -o");
    const int repetitions = options.repetitions;
    for (const SimScenarioInfo& info : SimScenarios()) {
      options.scenario = info.scenario;
      options.repetitions = repetitions > info.max_repetitions ? info.max_repetitions : repetitions;
      std::string error;
      if (!options.Validate(&error)) return UsageError(error);
      const std::string path = all_dir + "/" + std::string(info.name) + ".csv";
      if (!WriteScenario(options, path, print_phases, &error)) {
        std::cerr << "compass-sim: " << error << "\n";
        return kExitWriteFailed;
      }
    }
    return kExitOk;
  }
  if (!have_scenario) return UsageError("no --scenario given (see --list)");
  if (output.empty()) return UsageError("no output: -o FILE (- = stdout)");
  std::string error;
  if (!options.Validate(&error)) return UsageError(error);
  if (!WriteScenario(options, output, print_phases, &error)) {
    std::cerr << "compass-sim: " << error << "\n";
    return kExitWriteFailed;
  }
  return kExitOk;
}

}  // namespace
}  // namespace compassd

int main(int argc, char** argv) {
  std::ios::sync_with_stdio(false);
  try {
    return compassd::Main(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "compass-sim: " << e.what() << "\n";
    return 1;
  }
}
