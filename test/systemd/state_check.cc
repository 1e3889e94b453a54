// state_check — loads calibration state files as compassd loads its own
// (LoadCalibrationState: read, parse, checksum, version, the calibrator's
// Restore), for the dm-log-writes crash-state replay (logwrites_replay.py).
//
//   state_check FILE...
//
// One line per FILE on stdout:
//   FILE restored <save_sequence> <offset x> <y> <z>
//   FILE quarantined <problem>: <message>     (the daemon would set it aside as FILE.bad)
//   FILE nofile
// The sensor identity is taken from the file itself (the replay checks what
// a restart would restore, not which sensor wrote it); a quarantined FILE is
// renamed to FILE.bad, as the daemon does. Exit status 0 (the verdicts are
// the replayer's to judge), 2 on misuse.
#include <cstdio>
#include <string>

#include "compassd/calibrator_options.h"
#include "daemon/persistence.h"

namespace {

// The identity and mode written in the file, when it parses at all.
void ExpectedFromFile(const std::string& path, compassd::SensorIdentity* identity,
                      compassd::CalibratorOptions* options) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return;
  std::string text;
  char buffer[4096];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, f)) > 0;) text.append(buffer, n);
  std::fclose(f);
  compassd::PersistedCalibration state;
  compassd::StateFileProblem problem;
  std::string error;
  if (compassd::ParseStateFile(text, &state, &problem, &error)) {
    *identity = state.sensor;
    options->mode = state.snapshot.mode;
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: state_check FILE...\n");
    return 2;
  }
  for (int i = 1; i < argc; ++i) {
    const std::string path = argv[i];
    compassd::SensorIdentity identity;
    compassd::CalibratorOptions options;
    ExpectedFromFile(path, &identity, &options);
    auto calibrator = compassd::MakeCalibrator(options);
    const compassd::LoadResult result =
        compassd::LoadCalibrationState(path, identity, calibrator.get());
    switch (result.outcome) {
      case compassd::LoadOutcome::kNoFile:
        std::printf("%s nofile\n", path.c_str());
        break;
      case compassd::LoadOutcome::kRestored: {
        const auto& offset = result.state.snapshot.offset_uT;
        std::printf("%s restored %llu %.17g %.17g %.17g\n", path.c_str(),
                    static_cast<unsigned long long>(result.state.save_sequence), offset.x(),
                    offset.y(), offset.z());
        break;
      }
      case compassd::LoadOutcome::kQuarantined:
        std::printf("%s quarantined %s: %s\n", path.c_str(),
                    std::string(compassd::ToString(result.problem)).c_str(),
                    result.message.c_str());
        break;
    }
  }
  return 0;
}
