// compassd — writer of CSV tables in the replay conventions.
//
// Writes a header row and then rows cell by cell. Numbers are formatted with
// std::to_chars (C locale, whatever the process locale is) with a fixed
// number of decimals; NaN is written as an empty cell (the replay format's
// "unknown"), ±Inf as "inf"/"-inf" (which the reader rejects, on purpose:
// a non-finite output value is a bug to be seen, not hidden). Line ends are
// LF. Text cells must not contain ',', '"', CR or LF (the format has no
// quoting); EndRow() refuses such a row and a row with the wrong cell count.
//
// Used by compass-replay (output format) and, through ReplayWriter, by
// compass-sim (input format).
#ifndef COMPASSD_IO_CSV_WRITER_H_
#define COMPASSD_IO_CSV_WRITER_H_

#include <cstdint>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace compassd {

class CsvWriter {
 public:
  // `out` must outlive the writer. `name` is used in messages.
  CsvWriter(std::ostream& out, std::string name, std::vector<std::string> columns);

  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  // Writes the header row. Returns false with a message if a column name is
  // empty, duplicated or contains a forbidden character, or writing failed.
  bool WriteHeader(std::string* error);

  // Append one cell to the current row.
  void AddNumber(double value, int decimals);
  void AddInteger(int64_t value);
  void AddText(std::string_view value);

  // Ends the row and writes it. Returns false with a message if the cell
  // count differs from the header's, a text cell is malformed, or the stream
  // failed (e.g. disk full, closed pipe). The row is discarded either way.
  bool EndRow(std::string* error);

  // Flushes the stream; false with a message if that failed.
  bool Flush(std::string* error);

  const std::vector<std::string>& columns() const { return columns_; }
  int64_t rows_written() const { return rows_written_; }

 private:
  void BeginCell();

  std::ostream* out_;
  std::string name_;
  std::vector<std::string> columns_;
  std::string row_;
  size_t cells_in_row_ = 0;
  bool row_malformed_ = false;
  int64_t rows_written_ = 0;
};

}  // namespace compassd

#endif  // COMPASSD_IO_CSV_WRITER_H_
