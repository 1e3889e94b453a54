// compassd — CSV writer (see io/csv_writer.h).
#include "io/csv_writer.h"

#include <charconv>
#include <cmath>
#include <utility>

namespace compassd {

CsvWriter::CsvWriter(std::ostream& out, std::string name, std::vector<std::string> columns)
    : out_(&out), name_(std::move(name)), columns_(std::move(columns)) {}

bool CsvWriter::WriteHeader(std::string* error) {
  std::string header;
  for (size_t i = 0; i < columns_.size(); ++i) {
    const std::string& column = columns_[i];
    if (column.empty() || column.find_first_of(",\"\r\n") != std::string::npos) {
      if (error != nullptr) *error = name_ + ": invalid column name '" + column + "'";
      return false;
    }
    for (size_t j = 0; j < i; ++j) {
      if (columns_[j] == column) {
        if (error != nullptr) *error = name_ + ": duplicate column name '" + column + "'";
        return false;
      }
    }
    if (i > 0) header += ',';
    header += column;
  }
  header += '\n';
  out_->write(header.data(), static_cast<std::streamsize>(header.size()));
  if (!*out_) {
    if (error != nullptr) *error = name_ + ": write failed (disk full or output closed?)";
    return false;
  }
  return true;
}

void CsvWriter::BeginCell() {
  if (cells_in_row_ > 0) row_ += ',';
  ++cells_in_row_;
}

void CsvWriter::AddNumber(double value, int decimals) {
  BeginCell();
  if (std::isnan(value)) return;  // empty cell = unknown
  if (std::isinf(value)) {
    row_ += value > 0 ? "inf" : "-inf";
    return;
  }
  if (decimals < 0) decimals = 0;
  if (decimals > 17) decimals = 17;
  char buffer[400];
  const std::to_chars_result result = std::to_chars(
      buffer, buffer + sizeof(buffer), value, std::chars_format::fixed, decimals);
  if (result.ec != std::errc()) {
    // Too long for fixed notation (|value| > 1e380 cannot happen for double,
    // but be safe): fall back to the shortest round-trip form.
    const std::to_chars_result fallback = std::to_chars(buffer, buffer + sizeof(buffer), value);
    row_.append(buffer, fallback.ptr);
    return;
  }
  std::string_view text(buffer, static_cast<size_t>(result.ptr - buffer));
  // "-0.000" reads back as 0 but looks odd; write it without the sign.
  if (text.front() == '-' && text.find_first_not_of("-0.") == std::string_view::npos) {
    text.remove_prefix(1);
  }
  row_.append(text);
}

void CsvWriter::AddInteger(int64_t value) {
  BeginCell();
  char buffer[32];
  const std::to_chars_result result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  row_.append(buffer, result.ptr);
}

void CsvWriter::AddText(std::string_view value) {
  BeginCell();
  if (value.find_first_of(",\"\r\n") != std::string_view::npos) row_malformed_ = true;
  row_.append(value);
}

bool CsvWriter::EndRow(std::string* error) {
  const size_t cells = cells_in_row_;
  const bool malformed = row_malformed_;
  row_ += '\n';
  std::string row;
  row.swap(row_);
  row_.reserve(row.capacity());
  cells_in_row_ = 0;
  row_malformed_ = false;
  if (cells != columns_.size()) {
    if (error != nullptr) {
      *error = name_ + ": row " + std::to_string(rows_written_ + 1) + " has " +
               std::to_string(cells) + " cells, the header " + std::to_string(columns_.size());
    }
    return false;
  }
  if (malformed) {
    if (error != nullptr) {
      *error = name_ + ": row " + std::to_string(rows_written_ + 1) +
               ": a text cell contains ',', '\"' or a line break";
    }
    return false;
  }
  out_->write(row.data(), static_cast<std::streamsize>(row.size()));
  if (!*out_) {
    if (error != nullptr) *error = name_ + ": write failed (disk full or output closed?)";
    return false;
  }
  ++rows_written_;
  return true;
}

bool CsvWriter::Flush(std::string* error) {
  out_->flush();
  if (!*out_) {
    if (error != nullptr) *error = name_ + ": write failed (disk full or output closed?)";
    return false;
  }
  return true;
}

}  // namespace compassd
