// compassd — the calibration state file: format, atomic save, validated load.
//
// Format (version 3; version 2 lacks use_kernel_mount_matrix and
// mag_mount_matrix, version 1 also soft_iron_coverage and save_sequence):
// human-readable UTF-8 text, one "key = value" per line,
// '#' comment lines, fixed key order, doubles printed with 17 significant
// digits (exact round trip), the last line "crc32 = xxxxxxxx" holding the
// CRC-32 (zlib polynomial, lowercase hex) of every byte before that line.
//
//   # compassd calibration state. Written by compassd; edits break the checksum.
//   format_version = 3
//   source = sim
//   mag_device = sim
//   mag_chip = sim
//   accel_device = sim
//   accel_chip = sim
//   saved_unix_s = 1797000000.123
//   saved_utc = 2026-12-13T17:00:00Z
//   save_sequence = 42                               (version >= 2)
//   mode = rls
//   state = calibrated
//   offset_uT = 12.5 -3.25 40
//   field_uT = 48.1
//   soft_iron_correction = 1 0 0 0 1 0 0 0 1        (row major)
//   covariance = <16 numbers, row major>
//   residual_rms_uT = 0.8
//   confidence = 0.97
//   accepted_samples = 1234
//   rejected_samples = 5
//   soft_iron_coverage = 0.42                        (version 2 on)
//   use_kernel_mount_matrix = true                   (version 3 on)
//   mag_mount_matrix = 1 0 0 0 1 0 0 0 1             (version 3 on, row major)
//   crc32 = 1a2b3c4d
//
// Version 3 records the magnetometer's mount ([frames] use_kernel_mount_matrix
// and mag_mount_matrix, SensorMount below): c and W are device-frame
// quantities, so a file saved with another mount is not applied (it is
// treated like one of another sensor: renamed aside, fresh start). A
// version-2 or version-1 file does not say, and restores under any mount
// (as before); its W (version 2) or the identity (version 1) is used as
// saved. Every version this build reads still restores: 1 as hard iron only,
// 2 with its W, 3 with its W and mount check.
//
// Version 2 (the soft-iron stage, compassd/soft_iron_calibrator.h) adds
// soft_iron_coverage, the share of direction bins that held samples when
// the snapshot was taken; soft_iron_correction is then a learnt (or
// configured) W, symmetric positive definite with det W = 1, belonging to
// the same sensor identity (and so the same mount) as the offset. A
// version-1 file still loads: it has no coverage (0) and its
// soft_iron_correction is the identity, so it restores the hard iron only.
// A file is accepted only if it parses completely, its checksum matches, its
// version is one this build understands, it was written for the same sensor
// identity, and the calibrator's Restore() accepts the snapshot. Anything else
// is a warning naming the file and the reason; the file is renamed aside to
// "<file>.bad" (so it is neither applied nor lost) and the daemon starts
// fresh. A torn write cannot happen by construction (temp file in the same
// directory, write, fsync, rename over the old file, fsync the directory:
// after a crash the path holds either the old or the new complete file) but
// is detected anyway by the checksum.
//
// save_sequence (version 2) counts the saves of one state directory: the
// daemon writes 1 + the sequence it restored (0 when it started fresh) and
// increments it on every save, so two files tell which save is newer even
// when the wall clock stepped back (no RTC at boot) — the power-cut tests
// (test/systemd/) name "the last save" and "the one before it" by it. A
// version-1 file (no such line) still restores, as sequence 0; a version-2
// file must have it.
#ifndef COMPASSD_DAEMON_PERSISTENCE_H_
#define COMPASSD_DAEMON_PERSISTENCE_H_

#include <cstdint>
#include <string>
#include <string_view>

#include "compassd/calibration.h"
#include "compassd/calibrator.h"
#include "sources/sensor_source.h"

namespace compassd {

inline constexpr int kStateFormatVersion = 3;
inline constexpr const char* kStateFileName = "calibration.state";

// The magnetometer's mount ([frames]) the samples were mapped with before
// the calibrator saw them (v_device = M_config · (use_kernel ? M_kernel : I)
// · v_sensor, config/config.h): the offset c and the soft-iron correction W
// are device-frame quantities, so a saved pair belongs to that mount as
// much as to the sensor identity. Format version 3 records it.
struct SensorMount {
  bool use_kernel_mount_matrix = true;
  Eigen::Matrix3d mag_mount_matrix = Eigen::Matrix3d::Identity();  // [frames] mag_mount_matrix

  // Equal within 1e-12 per entry (the file holds 17 significant digits).
  bool SameAs(const SensorMount& other) const;
};

struct PersistedCalibration {
  int format_version = kStateFormatVersion;
  SensorIdentity sensor;
  // Format version >= 3; a version 1-2 file does not say (has_mount false)
  // and restores whatever the running mount is.
  bool has_mount = true;
  SensorMount mount;
  double saved_unix_s = 0.0;  // wall time of the save (CLOCK_REALTIME)
  uint64_t save_sequence = 0;  // 1, 2, ... per save (format version >= 2; 0 for version 1)
  CalibrationSnapshot snapshot;
};

// Serialises (format above). Newlines in identity strings become spaces.
// A state.format_version of 1 or 2 writes that version's layout (without
// the later keys), for the compatibility tests.
std::string FormatStateFile(const PersistedCalibration& state);

enum class StateFileProblem : uint8_t {
  kNone = 0,
  kCorrupt = 1,        // unparsable, truncated, checksum mismatch, bad values
  kFutureVersion = 2,  // written by a newer compassd
  kForeignSensor = 3,  // written for a different sensor identity
  kRejected = 4,       // the calibrator refused the snapshot (Restore failed)
  kUnreadable = 5,     // I/O error reading it
};
std::string_view ToString(StateFileProblem problem);

// Parses text; on failure returns false with *problem (kCorrupt or
// kFutureVersion) and *error (which line, what is wrong).
bool ParseStateFile(std::string_view text, PersistedCalibration* state,
                    StateFileProblem* problem, std::string* error);

// Writes contents to path atomically and durably (temp file "<path>.tmp",
// write, fsync, rename, fsync of the directory). Returns false with *error
// (naming the file and errno text) on failure; the old file is then intact.
bool WriteFileAtomically(const std::string& path, std::string_view contents,
                         std::string* error);

enum class LoadOutcome : uint8_t {
  kNoFile = 0,       // nothing saved yet: fresh start (not a warning)
  kRestored = 1,     // calibrator resumed from the file
  kQuarantined = 2,  // bad file renamed aside to *.bad: fresh start (warning)
};

struct LoadResult {
  LoadOutcome outcome = LoadOutcome::kNoFile;
  StateFileProblem problem = StateFileProblem::kNone;
  std::string message;           // human-readable, names the file and why
  std::string quarantined_path;  // "<path>.bad" when quarantined
  // kRestored with a caveat worth a warning (e.g. a saved soft-iron
  // correction dropped because [calibration.soft_iron] is off); else empty.
  std::string warning;
  PersistedCalibration state;    // valid when kRestored
};

// Loads path, checks it against expected_sensor (and, for a file of
// version >= 3, expected_mount: a file saved with another mount is
// kForeignSensor, like one of another chip) and restores it into
// *calibrator. Never throws for bad files; the calibrator is unchanged
// unless the outcome is kRestored.
LoadResult LoadCalibrationState(const std::string& path, const SensorIdentity& expected_sensor,
                                Calibrator* calibrator,
                                const SensorMount& expected_mount = SensorMount{});

// Saves the snapshot for sensor (mapped with mount) to path (atomic, see
// above) as save number save_sequence (see the format notes).
bool SaveCalibrationState(const std::string& path, const SensorIdentity& sensor,
                          const CalibrationSnapshot& snapshot, std::string* error,
                          uint64_t save_sequence = 0, const SensorMount& mount = SensorMount{});

// When to save: the offset moved by at least min_offset_change_uT, the
// soft-iron correction W changed by at least kMinSoftIronChange (Frobenius
// norm of the difference), or the state changed, and at least
// save_interval_s passed since the last save (flash wear). Pure logic; the
// caller owns the clock.
class SavePolicy {
 public:
  static constexpr double kMinSoftIronChange = 1e-3;

  SavePolicy(double min_offset_change_uT, double save_interval_s)
      : min_offset_change_uT_(min_offset_change_uT), save_interval_s_(save_interval_s) {}

  // Records what is on disk (after a successful save or a restore).
  void MarkSaved(const CalibrationSnapshot& snapshot, double now_s);
  // True when snapshot differs meaningfully from the saved one and the
  // interval has passed.
  bool ShouldSave(const CalibrationSnapshot& snapshot, double now_s) const;
  // True when snapshot differs at all from the saved one (shutdown save).
  bool Differs(const CalibrationSnapshot& snapshot) const;
  bool has_saved() const { return has_saved_; }

 private:
  double min_offset_change_uT_;
  double save_interval_s_;
  bool has_saved_ = false;
  double last_save_s_ = 0.0;
  CalibrationSnapshot saved_;
};

// The state directory: $STATE_DIRECTORY (first entry if colon separated),
// else configured (non-empty), else /var/lib/compassd.
std::string ResolveStateDirectory(const std::string& configured);

}  // namespace compassd

#endif  // COMPASSD_DAEMON_PERSISTENCE_H_
