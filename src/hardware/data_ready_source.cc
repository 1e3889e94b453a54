// compassd — DataReadySource: a SensorSource woken by a data-ready GPIO line.
#include "hardware/data_ready_source.h"

#include <poll.h>

#include <cassert>
#include <utility>

namespace compassd {

DataReadySource::DataReadySource(std::unique_ptr<SensorSource> inner, DataReadyOptions options)
    : inner_(std::move(inner)), options_(std::move(options)) {
  assert(inner_ != nullptr);
}

bool DataReadySource::Open(std::string* error) {
  Close();
  if (!inner_->Open(error)) return false;
  line_ = DataReadyLine::Open(options_, error);
  if (!line_) {
    inner_->Close();
    return false;
  }
  return true;
}

void DataReadySource::Close() noexcept {
  line_.reset();
  inner_->Close();
}

short DataReadySource::event_mask() const noexcept {
  return line_ ? static_cast<short>(POLLIN) : inner_->event_mask();
}

void DataReadySource::AcknowledgeEvent() noexcept {
  if (!line_) {
    inner_->AcknowledgeEvent();
    return;
  }
  const int n = line_->AcknowledgeEdges();
  if (n < 0) {
    last_ack_error_ = n;
  } else if (n == 0) {
    ++spurious_;
  } else {
    edges_ += static_cast<uint64_t>(n);
  }
}

}  // namespace compassd
