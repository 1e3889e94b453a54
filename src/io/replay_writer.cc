// compassd — writer of replay input files (see io/replay_writer.h).
#include "io/replay_writer.h"

#include <utility>
#include <vector>

namespace compassd {
namespace {

std::vector<std::string> ReplayColumns(bool with_truth) {
  std::vector<std::string> columns(kReplayRequiredColumns.begin(), kReplayRequiredColumns.end());
  if (with_truth) columns.insert(columns.end(), kReplayTruthColumns.begin(), kReplayTruthColumns.end());
  return columns;
}

}  // namespace

ReplayWriter::ReplayWriter(std::ostream& out, std::string name, bool with_truth)
    : csv_(out, std::move(name), ReplayColumns(with_truth)), with_truth_(with_truth) {}

bool ReplayWriter::WriteHeader(std::string* error) { return csv_.WriteHeader(error); }

bool ReplayWriter::Write(const ReplayRow& row, std::string* error) {
  csv_.AddNumber(row.time_s, 6);
  for (int i = 0; i < 3; ++i) csv_.AddNumber(row.sample.mag_device_uT[i], 4);
  for (int i = 0; i < 3; ++i) csv_.AddNumber(row.sample.accel_device_mps2[i], 5);
  if (with_truth_) {
    csv_.AddNumber(row.truth.heading_deg, 3);
    csv_.AddNumber(row.truth.y_up, 5);
    csv_.AddNumber(row.truth.still, 0);
    for (int i = 0; i < 3; ++i) csv_.AddNumber(row.truth.offset_uT[i], 4);
    csv_.AddNumber(row.truth.disturbed, 0);
  }
  return csv_.EndRow(error);
}

}  // namespace compassd
