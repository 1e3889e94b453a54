// compassd — writer of replay input files (io/replay_format.h), the format
// compass-replay and the daemon's replay source read.
//
// Columns written: the seven required ones, then (with_truth) the seven
// truth columns, in the order of kReplayRequiredColumns / kReplayTruthColumns.
// time_s gets 6 decimals (µs), magnetometer 4 (0.1 nT), accelerometer 5,
// truth heading 3, y_up 5, offset 4; NaN truth is an empty cell. What this
// writes, ReplayReader reads back to the printed precision.
#ifndef COMPASSD_IO_REPLAY_WRITER_H_
#define COMPASSD_IO_REPLAY_WRITER_H_

#include <ostream>
#include <string>

#include "io/csv_writer.h"
#include "io/replay_format.h"

namespace compassd {

class ReplayWriter {
 public:
  // `out` must outlive the writer; `name` is used in messages.
  ReplayWriter(std::ostream& out, std::string name, bool with_truth);

  // Writes the header. False with a message on a stream failure.
  bool WriteHeader(std::string* error);
  // Writes one row: time_s, row.sample.mag/accel and (with_truth) row.truth.
  // row.sample.utime and row.line_number are ignored.
  bool Write(const ReplayRow& row, std::string* error);
  bool Flush(std::string* error) { return csv_.Flush(error); }

 private:
  CsvWriter csv_;
  bool with_truth_;
};

}  // namespace compassd

#endif  // COMPASSD_IO_REPLAY_WRITER_H_
