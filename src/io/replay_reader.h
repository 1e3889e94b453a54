// compassd — streaming reader of the replay CSV format (io/replay_format.h).
//
// The reader pulls one line at a time from a std::istream or a C FILE*
// (stdin included), so arbitrarily long recordings replay in constant
// memory. The header is read and checked by Open(); each Next() then decodes
// one row. Numbers are parsed with std::from_chars, i.e. in the C locale
// whatever the process locale is.
//
// Error messages follow the compiler convention
//
//     NAME:LINE:COLUMN: what is wrong
//
// with NAME the name given to the reader, LINE 1-based (the header is line
// 1) and COLUMN the 1-based character position where the offending field
// starts (for a missing column: 1). Every malformed input is rejected:
//   * empty input (no header), header without a required column (named),
//     a column name given twice, an empty column name;
//   * a row whose field count differs from the header's;
//   * a required cell that is empty, not a number or not finite;
//   * a truth cell that is neither empty nor a finite number;
//   * time_s not strictly greater than the previous accepted row's;
//   * a line longer than kMaxLineLength characters, a NUL byte.
// A UTF-8 byte-order mark before the header and CR before LF are accepted.
//
// A bad row does not end the stream: Next() returns kBadRow with the message
// and the following call continues with the next line (compass-replay's
// --skip-bad relies on this). The time of a bad row is not remembered: the
// next good row only has to be later than the last good one.
//
// Not for the realtime loop: Next() may allocate (line buffer growth). The
// daemon's replay source reads the whole file at Open() (ReadReplayFile) and
// hands out rows from memory.
#ifndef COMPASSD_IO_REPLAY_READER_H_
#define COMPASSD_IO_REPLAY_READER_H_

#include <cstdint>
#include <cstdio>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "io/replay_format.h"

namespace compassd {

class ReplayReader {
 public:
  static constexpr size_t kMaxLineLength = 64 * 1024;

  enum class Status : uint8_t {
    kRow = 0,     // *row filled
    kEnd = 1,     // no more rows (clean end of input)
    kBadRow = 2,  // this line is malformed (message in *error); call Next() again
    kError = 3,   // the input failed (read error, or Open() failed): stop
  };

  // Reads from `in`, which must outlive the reader. `name` is used in
  // messages (e.g. the path, or "<stdin>").
  ReplayReader(std::istream& in, std::string name);
  // Reads from `file` (not closed by the reader), e.g. stdin.
  ReplayReader(std::FILE* file, std::string name);

  ReplayReader(const ReplayReader&) = delete;
  ReplayReader& operator=(const ReplayReader&) = delete;

  // Reads and validates the header row. Returns false with
  // "NAME:LINE:COLUMN: ..." in *error (empty file, missing or duplicate
  // column, read error). Must be called once, before Next().
  bool Open(std::string* error);

  // Decodes the next row (see Status).
  Status Next(ReplayRow* row, std::string* error);

  const std::string& name() const { return name_; }
  // Header columns in file order (valid after Open()).
  const std::vector<std::string>& columns() const { return columns_; }
  // Index of a column in columns(), or -1.
  int ColumnIndex(std::string_view column_name) const;
  // Line number of the line most recently read (0 before Open()).
  int64_t line_number() const { return line_number_; }

  // Raw text of column `index` in the row last returned with kRow (or the
  // line last rejected with kBadRow, when it had the right field count);
  // empty for an out-of-range index. Valid until the next call of Next().
  std::string_view Field(int index) const;
  // The same cell as a number: NaN if empty, not a number or out of range.
  double Number(int index) const;

 private:
  bool ReadLine();  // into line_; false at end of input or on error
  bool SplitLine(std::string* error);

  std::istream* stream_ = nullptr;
  std::FILE* file_ = nullptr;
  std::string name_;
  std::string line_;
  bool read_failed_ = false;
  int64_t line_number_ = 0;
  std::vector<std::string> columns_;
  std::vector<std::string_view> fields_;  // views into line_
  std::vector<size_t> field_starts_;      // 0-based character offset of each field
  int required_index_[7] = {-1, -1, -1, -1, -1, -1, -1};
  int truth_index_[7] = {-1, -1, -1, -1, -1, -1, -1};
  bool have_previous_time_ = false;
  double previous_time_s_ = 0.0;
  bool opened_ = false;
};

// Reads a whole file ("-" = stdin) into memory. Returns false with the first
// error ("NAME:LINE:COLUMN: ...") and leaves *recording in an unspecified
// state. A file with a header and no rows is valid (zero rows).
bool ReadReplayFile(const std::string& path, ReplayRecording* recording,
                    std::string* error);
// The same from an open stream; `name` is used in messages.
bool ReadReplayStream(std::istream& in, const std::string& name,
                      ReplayRecording* recording, std::string* error);

}  // namespace compassd

#endif  // COMPASSD_IO_REPLAY_READER_H_
