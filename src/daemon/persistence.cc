#include "daemon/persistence.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <vector>

#include <Eigen/LU>

#include "daemon/crc32.h"

namespace compassd {
namespace {

// The file's own names for the enums: part of the stable format, so they are
// defined here rather than borrowed from elsewhere.
constexpr std::array<const char*, 2> kModeNames = {"rls", "buffered"};
constexpr std::array<const char*, 4> kStateNames = {"uncalibrated", "converging", "calibrated",
                                                    "disturbed"};

std::string Sanitize(const std::string& text) {
  std::string out = text;
  for (char& c : out) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return out;
}

void AppendDoubles(std::string* out, const double* values, int count) {
  char buffer[40];
  for (int i = 0; i < count; ++i) {
    std::snprintf(buffer, sizeof buffer, "%s%.17g", i == 0 ? "" : " ", values[i]);
    *out += buffer;
  }
}

std::string ErrnoText(int err) { return std::strerror(err); }

bool ParseDoubleList(std::string_view text, double* values, int count) {
  std::string copy(text);
  const char* p = copy.c_str();
  for (int i = 0; i < count; ++i) {
    char* end = nullptr;
    errno = 0;
    values[i] = std::strtod(p, &end);
    if (end == p || errno == ERANGE || !std::isfinite(values[i])) return false;
    p = end;
  }
  while (*p == ' ') ++p;
  return p == copy.c_str() + copy.size();  // nothing left, not even behind a NUL byte
}

bool ParseUint64(std::string_view text, uint64_t* value) {
  // Digits only: strtoull would also skip leading blanks and then negate a
  // '-' (" -1" → 18446744073709551615), and stop at a NUL byte.
  if (text.empty() || text.find_first_not_of("0123456789") != std::string_view::npos) {
    return false;
  }
  std::string copy(text);
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(copy.c_str(), &end, 10);
  if (errno != 0 || *end != '\0') return false;
  *value = v;
  return true;
}

template <std::size_t N>
bool ParseName(std::string_view text, const std::array<const char*, N>& names, int* index) {
  for (std::size_t i = 0; i < N; ++i) {
    if (text == names[i]) {
      *index = static_cast<int>(i);
      return true;
    }
  }
  return false;
}

bool ReadWholeFile(const std::string& path, std::string* contents, int* err) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    *err = errno;
    return false;
  }
  contents->clear();
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0) {
      if (errno == EINTR) continue;
      *err = errno;
      ::close(fd);
      return false;
    }
    if (n == 0) break;
    contents->append(buffer, static_cast<std::size_t>(n));
    if (contents->size() > (1u << 20)) {  // a state file is < 2 KiB
      *err = EFBIG;
      ::close(fd);
      return false;
    }
  }
  ::close(fd);
  return true;
}

std::string DirectoryOf(const std::string& path) {
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

bool WriteAll(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

}  // namespace

std::string_view ToString(StateFileProblem problem) {
  switch (problem) {
    case StateFileProblem::kNone: return "ok";
    case StateFileProblem::kCorrupt: return "corrupt";
    case StateFileProblem::kFutureVersion: return "future-version";
    case StateFileProblem::kForeignSensor: return "foreign-sensor";
    case StateFileProblem::kRejected: return "rejected";
    case StateFileProblem::kUnreadable: return "unreadable";
  }
  return "unknown";
}

// 9999-12-31T23:59:59Z: the largest saved_unix_s (see the parser).
constexpr double kMaxSavedUnixS = 253402300799.0;

std::string FormatStateFile(const PersistedCalibration& state) {
  const CalibrationSnapshot& s = state.snapshot;
  std::string out;
  out.reserve(1024);
  out += "# compassd calibration state. Written by compassd; edits break the checksum.\n";
  out += "format_version = " + std::to_string(state.format_version) + "\n";
  out += "source = " + Sanitize(state.sensor.source) + "\n";
  out += "mag_device = " + Sanitize(state.sensor.mag_device) + "\n";
  out += "mag_chip = " + Sanitize(state.sensor.mag_chip) + "\n";
  out += "accel_device = " + Sanitize(state.sensor.accel_device) + "\n";
  out += "accel_chip = " + Sanitize(state.sensor.accel_chip) + "\n";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.3f", state.saved_unix_s);
  out += std::string("saved_unix_s = ") + buffer + "\n";
  // The civil date in 64-bit seconds (std::chrono), not through std::time_t:
  // Debian 12's armhf time_t has 32 bits, so any save time after
  // 2038-01-19T03:14:07Z overflowed the conversion there (found by the
  // armhf unit suite under emulation, SaveTimeOutsideTheCalendarIsRejected).
  // Clamped to the parser's range [0, kMaxSavedUnixS] (NaN to 0): the line
  // is informative only, and the conversion stays defined for any value.
  const double clamped_s = state.saved_unix_s >= 0.0 ? std::min(state.saved_unix_s, kMaxSavedUnixS)
                                                     : 0.0;
  const std::chrono::sys_seconds saved{std::chrono::seconds{static_cast<int64_t>(clamped_s)}};
  const std::chrono::sys_days saved_day = std::chrono::floor<std::chrono::days>(saved);
  const std::chrono::year_month_day date{saved_day};
  const std::chrono::hh_mm_ss time_of_day{saved - saved_day};
  std::snprintf(buffer, sizeof buffer, "%04d-%02u-%02uT%02d:%02d:%02dZ", static_cast<int>(date.year()),
                static_cast<unsigned>(date.month()), static_cast<unsigned>(date.day()),
                static_cast<int>(time_of_day.hours().count()),
                static_cast<int>(time_of_day.minutes().count()),
                static_cast<int>(time_of_day.seconds().count()));
  out += std::string("saved_utc = ") + buffer + "\n";
  if (state.format_version >= 2) {
    out += "save_sequence = " + std::to_string(state.save_sequence) + "\n";
  }
  const auto mode_index = static_cast<std::size_t>(s.mode);
  out += std::string("mode = ") + (mode_index < kModeNames.size() ? kModeNames[mode_index] : "?") +
         "\n";
  const auto state_index = static_cast<std::size_t>(s.state);
  out += std::string("state = ") +
         (state_index < kStateNames.size() ? kStateNames[state_index] : "?") + "\n";
  out += "offset_uT = ";
  AppendDoubles(&out, s.offset_uT.data(), 3);
  out += "\nfield_uT = ";
  AppendDoubles(&out, &s.field_uT, 1);
  out += "\nsoft_iron_correction = ";
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> soft = s.soft_iron_correction;
  AppendDoubles(&out, soft.data(), 9);
  out += "\ncovariance = ";
  const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> cov = s.covariance;
  AppendDoubles(&out, cov.data(), 16);
  out += "\nresidual_rms_uT = ";
  AppendDoubles(&out, &s.residual_rms_uT, 1);
  out += "\nconfidence = ";
  AppendDoubles(&out, &s.confidence, 1);
  out += "\naccepted_samples = " + std::to_string(s.accepted_samples);
  out += "\nrejected_samples = " + std::to_string(s.rejected_samples) + "\n";
  if (state.format_version >= 2) {  // version 2: the soft-iron stage
    out += "soft_iron_coverage = ";
    AppendDoubles(&out, &s.soft_iron_coverage, 1);
    out += "\n";
  }
  if (state.format_version >= 3) {  // version 3: the mount c and W belong to
    out += std::string("use_kernel_mount_matrix = ") +
           (state.mount.use_kernel_mount_matrix ? "true" : "false") + "\n";
    out += "mag_mount_matrix = ";
    const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> mount = state.mount.mag_mount_matrix;
    AppendDoubles(&out, mount.data(), 9);
    out += "\n";
  }
  std::snprintf(buffer, sizeof buffer, "crc32 = %08" PRIx32 "\n", Crc32(out));
  out += buffer;
  return out;
}

bool ParseStateFile(std::string_view text, PersistedCalibration* state,
                    StateFileProblem* problem, std::string* error) {
  *problem = StateFileProblem::kCorrupt;
  auto fail = [&](int line, const std::string& why) {
    *error = line > 0 ? "line " + std::to_string(line) + ": " + why : why;
    return false;
  };
  if (text.empty()) return fail(0, "empty file (torn write?)");
  if (text.back() != '\n') return fail(0, "truncated: the last line is incomplete (torn write?)");

  // Split into lines (keeping offsets for the checksum).
  struct Line {
    std::size_t begin;
    std::string_view text;
  };
  std::vector<Line> lines;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t nl = text.find('\n', pos);
    lines.push_back({pos, text.substr(pos, nl - pos)});
    pos = nl + 1;
  }

  // The version first: a newer format may use a different checksum scheme.
  PersistedCalibration parsed;
  bool have_version = false;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string_view line = lines[i].text;
    constexpr std::string_view kKey = "format_version = ";
    if (line.substr(0, kKey.size()) == kKey) {
      uint64_t version = 0;
      if (!ParseUint64(line.substr(kKey.size()), &version) || version == 0 || version > 1000000) {
        return fail(static_cast<int>(i + 1), "format_version is not a positive integer");
      }
      if (version > static_cast<uint64_t>(kStateFormatVersion)) {
        *problem = StateFileProblem::kFutureVersion;
        return fail(static_cast<int>(i + 1),
                    "format_version " + std::to_string(version) +
                        " is newer than this compassd understands (" +
                        std::to_string(kStateFormatVersion) + ")");
      }
      parsed.format_version = static_cast<int>(version);
      have_version = true;
      break;
    }
  }
  if (!have_version) return fail(0, "no format_version line");

  const Line& last = lines.back();
  constexpr std::string_view kCrcKey = "crc32 = ";
  if (last.text.substr(0, kCrcKey.size()) != kCrcKey) {
    return fail(static_cast<int>(lines.size()), "truncated: the crc32 line is missing");
  }
  const std::string crc_text(last.text.substr(kCrcKey.size()));
  char* end = nullptr;
  const unsigned long stored = std::strtoul(crc_text.c_str(), &end, 16);
  if (crc_text.size() != 8 || *end != '\0') {
    return fail(static_cast<int>(lines.size()), "crc32 is not 8 hex digits");
  }
  const uint32_t actual = Crc32(text.substr(0, last.begin));
  if (actual != static_cast<uint32_t>(stored)) {
    char buffer[80];
    std::snprintf(buffer, sizeof buffer, "checksum mismatch (stored %08lx, computed %08" PRIx32 ")",
                  stored, actual);
    return fail(static_cast<int>(lines.size()), buffer);
  }

  // Fields, in any order, each exactly once.
  enum Field {
    kVersion, kSource, kMagDevice, kMagChip, kAccelDevice, kAccelChip, kSavedUnix, kSavedUtc,
    kMode, kState, kOffset, kField, kSoftIron, kCovariance, kResidual, kConfidence, kAccepted,
    kRejectedCount, kSoftIronCoverage, kSaveSequence, kUseKernelMount, kMagMount, kFieldCount
  };
  // The first version each key appears in (a file of an older version has
  // none of the newer keys; a newer key in an older file is an error).
  constexpr std::array<int, kFieldCount> kSince = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1,
                                                   1, 1, 1, 1, 1, 1, 2, 2, 3, 3};
  constexpr std::array<const char*, kFieldCount> kKeys = {
      "format_version", "source", "mag_device", "mag_chip", "accel_device", "accel_chip",
      "saved_unix_s", "saved_utc", "mode", "state", "offset_uT", "field_uT",
      "soft_iron_correction", "covariance", "residual_rms_uT", "confidence",
      "accepted_samples", "rejected_samples", "soft_iron_coverage", "save_sequence",
      "use_kernel_mount_matrix", "mag_mount_matrix"};
  std::array<bool, kFieldCount> seen{};
  CalibrationSnapshot& s = parsed.snapshot;
  for (std::size_t i = 0; i + 1 < lines.size(); ++i) {
    const int line_no = static_cast<int>(i + 1);
    const std::string_view line = lines[i].text;
    if (line.empty() || line[0] == '#') continue;
    const std::size_t eq = line.find(" = ");
    if (eq == std::string_view::npos) return fail(line_no, "expected \"key = value\"");
    const std::string_view key = line.substr(0, eq);
    const std::string_view value = line.substr(eq + 3);
    int field = -1;
    for (int k = 0; k < kFieldCount; ++k) {
      if (key == kKeys[static_cast<std::size_t>(k)]) field = k;
    }
    if (field < 0 || kSince[static_cast<std::size_t>(field)] > parsed.format_version)
      return fail(line_no, "unknown key \"" + std::string(key) + "\"");
    if (seen[static_cast<std::size_t>(field)]) {
      return fail(line_no, "duplicate key \"" + std::string(key) + "\"");
    }
    seen[static_cast<std::size_t>(field)] = true;
    bool ok = true;
    switch (field) {
      case kVersion: break;  // parsed above
      case kSource: parsed.sensor.source = std::string(value); break;
      case kMagDevice: parsed.sensor.mag_device = std::string(value); break;
      case kMagChip: parsed.sensor.mag_chip = std::string(value); break;
      case kAccelDevice: parsed.sensor.accel_device = std::string(value); break;
      case kAccelChip: parsed.sensor.accel_chip = std::string(value); break;
      case kSavedUnix:
        // A CLOCK_REALTIME reading: not before 1970, and not past the last
        // second FormatStateFile's saved_utc can spell (9999-12-31T23:59:59Z;
        // a larger value overflowed its time_t conversion: found by
        // libFuzzer's state_file_fuzzer, "1797574055.9e77").
        ok = ParseDoubleList(value, &parsed.saved_unix_s, 1) && parsed.saved_unix_s >= 0.0 &&
             parsed.saved_unix_s <= kMaxSavedUnixS;
        break;
      case kSavedUtc: break;  // informative only
      case kMode: {
        int index = 0;
        ok = ParseName(value, kModeNames, &index);
        s.mode = static_cast<CalibratorMode>(index);
        break;
      }
      case kState: {
        int index = 0;
        ok = ParseName(value, kStateNames, &index);
        s.state = static_cast<CalibrationState>(index);
        break;
      }
      case kOffset: ok = ParseDoubleList(value, s.offset_uT.data(), 3); break;
      case kField: ok = ParseDoubleList(value, &s.field_uT, 1); break;
      case kSoftIron: {
        Eigen::Matrix<double, 3, 3, Eigen::RowMajor> m;
        ok = ParseDoubleList(value, m.data(), 9);
        s.soft_iron_correction = m;
        break;
      }
      case kCovariance: {
        Eigen::Matrix<double, 4, 4, Eigen::RowMajor> m;
        ok = ParseDoubleList(value, m.data(), 16);
        s.covariance = m;
        break;
      }
      case kResidual: ok = ParseDoubleList(value, &s.residual_rms_uT, 1); break;
      case kConfidence: ok = ParseDoubleList(value, &s.confidence, 1); break;
      case kAccepted: ok = ParseUint64(value, &s.accepted_samples); break;
      case kRejectedCount: ok = ParseUint64(value, &s.rejected_samples); break;
      case kSoftIronCoverage:
        ok = ParseDoubleList(value, &s.soft_iron_coverage, 1) && s.soft_iron_coverage >= 0.0 &&
             s.soft_iron_coverage <= 1.0;
        break;
      case kSaveSequence: ok = ParseUint64(value, &parsed.save_sequence); break;
      case kUseKernelMount:
        ok = value == "true" || value == "false";
        parsed.mount.use_kernel_mount_matrix = value == "true";
        break;
      case kMagMount: {
        Eigen::Matrix<double, 3, 3, Eigen::RowMajor> m;
        ok = ParseDoubleList(value, m.data(), 9) && std::abs(m.determinant()) > 1e-9;
        parsed.mount.mag_mount_matrix = m;
        break;
      }
      default: break;
    }
    if (!ok) return fail(line_no, "bad value for \"" + std::string(key) + "\"");
  }
  for (int k = 0; k < kFieldCount; ++k) {
    if (!seen[static_cast<std::size_t>(k)] &&
        kSince[static_cast<std::size_t>(k)] <= parsed.format_version) {
      return fail(0, std::string("missing key \"") + kKeys[static_cast<std::size_t>(k)] + "\"");
    }
  }
  parsed.has_mount = parsed.format_version >= 3;
  *state = parsed;
  *problem = StateFileProblem::kNone;
  return true;
}

bool WriteFileAtomically(const std::string& path, std::string_view contents, std::string* error) {
  const std::string temp = path + ".tmp";
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    *error = "cannot create " + temp + ": " + ErrnoText(errno) +
             " (is the state directory writable? see StateDirectory= in compassd.service)";
    return false;
  }
  if (!WriteAll(fd, contents)) {
    *error = "cannot write " + temp + ": " + ErrnoText(errno);
    ::close(fd);
    ::unlink(temp.c_str());
    return false;
  }
  if (::fsync(fd) != 0) {
    *error = "cannot fsync " + temp + ": " + ErrnoText(errno);
    ::close(fd);
    ::unlink(temp.c_str());
    return false;
  }
  if (::close(fd) != 0) {
    *error = "cannot close " + temp + ": " + ErrnoText(errno);
    ::unlink(temp.c_str());
    return false;
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    *error = "cannot rename " + temp + " to " + path + ": " + ErrnoText(errno);
    ::unlink(temp.c_str());
    return false;
  }
  const std::string dir = DirectoryOf(path);
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd < 0) {
    *error = "cannot open directory " + dir + " to fsync it: " + ErrnoText(errno);
    return false;
  }
  const bool synced = ::fsync(dir_fd) == 0;
  const int sync_err = errno;
  ::close(dir_fd);
  if (!synced) {
    *error = "cannot fsync directory " + dir + ": " + ErrnoText(sync_err);
    return false;
  }
  return true;
}

bool SensorMount::SameAs(const SensorMount& other) const {
  return use_kernel_mount_matrix == other.use_kernel_mount_matrix &&
         (mag_mount_matrix - other.mag_mount_matrix).cwiseAbs().maxCoeff() <= 1e-12;
}

namespace {

std::string MountText(const SensorMount& mount) {
  const Eigen::Matrix3d& m = mount.mag_mount_matrix;
  char text[256];
  std::snprintf(text, sizeof text,
                "mag_mount_matrix [[%g, %g, %g], [%g, %g, %g], [%g, %g, %g]], "
                "use_kernel_mount_matrix %s",
                m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2),
                mount.use_kernel_mount_matrix ? "true" : "false");
  return text;
}

}  // namespace

LoadResult LoadCalibrationState(const std::string& path, const SensorIdentity& expected_sensor,
                                Calibrator* calibrator, const SensorMount& expected_mount) {
  LoadResult result;
  std::string contents;
  int err = 0;
  if (!ReadWholeFile(path, &contents, &err)) {
    if (err == ENOENT) {
      result.outcome = LoadOutcome::kNoFile;
      result.message = "no saved calibration at " + path + ": starting fresh";
      return result;
    }
    // Unreadable (permissions, I/O): leave it in place, start fresh.
    result.outcome = LoadOutcome::kQuarantined;
    result.problem = StateFileProblem::kUnreadable;
    result.message = "cannot read saved calibration " + path + ": " + ErrnoText(err) +
                     "; starting fresh (check the state directory's owner and mode)";
    return result;
  }

  PersistedCalibration state;
  std::string why;
  StateFileProblem problem = StateFileProblem::kNone;
  if (ParseStateFile(contents, &state, &problem, &why)) {
    if (!(state.sensor == expected_sensor)) {
      problem = StateFileProblem::kForeignSensor;
      why = "it belongs to a different sensor (saved for source \"" + state.sensor.source +
            "\" mag " + state.sensor.mag_device + " (" + state.sensor.mag_chip + "), running " +
            expected_sensor.source + " mag " + expected_sensor.mag_device + " (" +
            expected_sensor.mag_chip + "))";
    } else if (state.has_mount && !state.mount.SameAs(expected_mount)) {
      // c and W are device-frame quantities: under another mount they are wrong.
      problem = StateFileProblem::kForeignSensor;
      why = "it was saved for another mount of the magnetometer (saved with " +
            MountText(state.mount) + "; [frames] now has " + MountText(expected_mount) +
            "): its offset and soft-iron correction are in the old device frame";
    } else if (state.snapshot.mode != calibrator->mode()) {
      problem = StateFileProblem::kRejected;
      why = std::string("it was saved by the ") + kModeNames[static_cast<int>(state.snapshot.mode)] +
            " calibrator but [calibration] mode is " +
            kModeNames[static_cast<int>(calibrator->mode()) & 1];
    } else {
      std::string restore_error;
      if (calibrator->Restore(state.snapshot, &restore_error)) {
        result.outcome = LoadOutcome::kRestored;
        result.state = state;
        result.message = "restored calibration from " + path;
        if (!state.snapshot.soft_iron_correction.isIdentity(1e-12) &&
            calibrator->Snapshot().soft_iron_correction.isIdentity(1e-12))
          result.warning = "saved calibration " + path + " has a soft-iron correction that is "
                           "not used ([calibration.soft_iron] is off, or its max_condition is "
                           "lower than the saved W's): restored the hard-iron offset only";
        return result;
      }
      problem = StateFileProblem::kRejected;
      why = "the calibrator rejected it: " + restore_error;
    }
  }
  result.outcome = LoadOutcome::kQuarantined;
  result.problem = problem;
  result.quarantined_path = path + ".bad";
  std::string rename_note;
  if (::rename(path.c_str(), result.quarantined_path.c_str()) != 0) {
    rename_note = " (could not rename it aside: " + ErrnoText(errno) + ")";
    result.quarantined_path.clear();
  } else {
    rename_note = "; moved aside to " + result.quarantined_path;
  }
  result.message = "ignoring saved calibration " + path + " (" + std::string(ToString(problem)) +
                   "): " + why + rename_note + "; starting a fresh calibration";
  return result;
}

bool SaveCalibrationState(const std::string& path, const SensorIdentity& sensor,
                          const CalibrationSnapshot& snapshot, std::string* error,
                          uint64_t save_sequence, const SensorMount& mount) {
  PersistedCalibration state;
  state.sensor = sensor;
  state.mount = mount;
  state.save_sequence = save_sequence;
  state.snapshot = snapshot;
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  state.saved_unix_s = static_cast<double>(now.tv_sec) + 1e-9 * static_cast<double>(now.tv_nsec);
  return WriteFileAtomically(path, FormatStateFile(state), error);
}

void SavePolicy::MarkSaved(const CalibrationSnapshot& snapshot, double now_s) {
  saved_ = snapshot;
  last_save_s_ = now_s;
  has_saved_ = true;
}

bool SavePolicy::ShouldSave(const CalibrationSnapshot& snapshot, double now_s) const {
  if (has_saved_ && now_s - last_save_s_ < save_interval_s_) return false;
  if (!has_saved_) return snapshot.accepted_samples > 0;
  if (snapshot.state != saved_.state || snapshot.mode != saved_.mode) return true;
  // A new soft-iron correction (adopted, fallen back, or a refit that moved
  // it) is saved like a moved offset: kMinSoftIronChange of W turns the
  // corrected field by at most about that many radians (0.06°).
  if ((snapshot.soft_iron_correction - saved_.soft_iron_correction).norm() >=
      kMinSoftIronChange) {
    return true;
  }
  return (snapshot.offset_uT - saved_.offset_uT).norm() >= min_offset_change_uT_;
}

bool SavePolicy::Differs(const CalibrationSnapshot& snapshot) const {
  if (!has_saved_) return snapshot.accepted_samples > 0;
  return snapshot.state != saved_.state || snapshot.mode != saved_.mode ||
         snapshot.offset_uT != saved_.offset_uT || snapshot.field_uT != saved_.field_uT ||
         snapshot.accepted_samples != saved_.accepted_samples ||
         snapshot.soft_iron_correction != saved_.soft_iron_correction;
}

std::string ResolveStateDirectory(const std::string& configured) {
  const char* env = std::getenv("STATE_DIRECTORY");
  if (env != nullptr && env[0] != '\0') {
    std::string dirs(env);
    const auto colon = dirs.find(':');
    return colon == std::string::npos ? dirs : dirs.substr(0, colon);
  }
  if (!configured.empty()) return configured;
  return "/var/lib/compassd";
}

}  // namespace compassd
