#include "lcm/lcm_publisher.h"

#include <time.h>

#include <algorithm>
#include <iostream>
#include <stdexcept>
#include <utility>

namespace compassd {
namespace {

void CheckChannel(const char* key, const std::string& channel) {
  std::string error;
  if (!ValidateChannelName(channel, &error)) {
    throw std::runtime_error(std::string("[lcm] ") + key + ": " + error);
  }
}

const LcmConfig& Checked(const LcmConfig& config) {
  CheckChannel("heading_channel", config.heading_channel);
  CheckChannel("calibration_channel", config.calibration_channel);
  CheckChannel("status_channel", config.status_channel);
  CheckChannel("raw_channel", config.raw_channel);
  CheckChannel("command_channel", config.command_channel);
  return config;
}

}  // namespace

std::string LcmPublisher::DefaultVersion() { return COMPASSD_VERSION_STRING; }

int64_t LcmPublisher::MonotonicNowUs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000 + ts.tv_nsec / 1000;
}

LcmPublisher::LcmPublisher(const LcmConfig& config, std::string version, Logger logger)
    : LcmPublisher(Checked(config), LcmHandle::Open(config.url), std::move(version),
                   std::move(logger), false) {}

LcmPublisher::LcmPublisher(const LcmConfig& config, LcmHandle handle, std::string version,
                           Logger logger, bool realtime)
    : config_(config),
      version_(std::move(version)),
      logger_(std::move(logger)),
      lcm_(std::move(handle)),
      heading_limit_(config.heading_rate_hz),
      calibration_limit_(config.calibration_rate_hz),
      status_limit_(config.status_rate_hz),
      realtime_(realtime) {
  // Large enough for every fixed-size message, so Send() never grows it for
  // heading_t or raw_t (the realtime path); status_t's version string may.
  const size_t largest = static_cast<size_t>(
      std::max({heading_t().getEncodedSize(), raw_t().getEncodedSize(),
                calibration_t().getEncodedSize()}));
  buffer_.resize(std::max<size_t>(1024, largest));
}

std::unique_ptr<LcmPublisher> LcmPublisher::MakeRealtime(const LcmConfig& config,
                                                         std::string* why_not) {
  LcmHandle handle = LcmHandle::OpenNonBlockingPublisher(Checked(config).url, why_not);
  if (handle.get() == nullptr) return nullptr;
  return std::unique_ptr<LcmPublisher>(
      new LcmPublisher(config, std::move(handle), DefaultVersion(), Logger(), true));
}

template <typename Message>
bool LcmPublisher::Send(const std::string& channel, const Message& message) {
  const int size = message.getEncodedSize();
  bool ok = false;
  if (static_cast<size_t>(size) <= buffer_.size() || !realtime_) {
    // Only the non-realtime publisher grows the buffer (status_t's string).
    if (static_cast<size_t>(size) > buffer_.size()) buffer_.resize(static_cast<size_t>(size));
    const int encoded = message.encode(buffer_.data(), 0, size);
    ok = encoded == size && lcm_publish(lcm_.get(), channel.c_str(), buffer_.data(),
                                        static_cast<unsigned>(size)) == 0;
  }
  if (!ok) {
    ++errors_;
    if (!realtime_ && (errors_ <= 10 || errors_ % 1000 == 0)) LogFailure(channel);
    return false;
  }
  ++published_;
  return true;
}

void LcmPublisher::LogFailure(const std::string& channel) {
  const std::string line = "LCM: publishing on \"" + channel + "\" via \"" + config_.url +
                           "\" failed (" + std::to_string(errors_) +
                           " failures so far); is the network up and is there a multicast "
                           "route (ip route add 239.0.0.0/8 dev lo)?";
  if (logger_) {
    logger_(line);
  } else {
    std::cerr << "compassd: " << line << '\n';
  }
}

bool LcmPublisher::Publish(const HeadingRecord& record) {
  if (!heading_limit_.Admit(record.utime)) return false;
  const int64_t entered_us = record.read_monotonic_us > 0 ? MonotonicNowUs() : 0;
  const bool ok = Send(config_.heading_channel, ToHeadingMessage(record));
  if (ok && record.read_monotonic_us > 0) {
    const int64_t done_us = MonotonicNowUs();
    latency_.Record(done_us - record.read_monotonic_us);
    queue_wait_.Record(entered_us - record.read_monotonic_us);
    send_.Record(done_us - entered_us);
  }
  return ok;
}

bool LcmPublisher::Publish(const CalibrationRecord& record) {
  if (!calibration_limit_.Admit(record.utime)) return false;
  return Send(config_.calibration_channel, ToCalibrationMessage(record));
}

bool LcmPublisher::Publish(const StatusRecord& record) {
  if (!status_limit_.Admit(record.utime)) return false;
  PublisherStatistics stats = statistics();
  if (record.headings_published_in_loop) {
    // Headings went out from the loop's own publisher: its numbers.
    const HeadingPublishStatistics& loop = record.heading_publish;
    stats.publish_latency_p99_us = loop.latency_p99_us;
    stats.publish_latency_max_us = loop.latency_max_us;
    stats.published_messages += loop.published;
    stats.publish_errors += loop.errors;
  }
  return Send(config_.status_channel, ToStatusMessage(record, stats, version_));
}

bool LcmPublisher::PublishRaw(const ImuSample& sample) {
  if (!config_.raw_enabled) return false;
  const int64_t sequence = static_cast<int64_t>(raw_sequence_++);
  return Send(config_.raw_channel, ToRawMessage(sample, sequence));
}

HeadingPublishStatistics LcmPublisher::publish_statistics() const noexcept {
  HeadingPublishStatistics s;
  // The histogram's percentile is its bucket's upper edge: never report it
  // above the largest value actually seen.
  s.latency_max_us = static_cast<double>(latency_.max_us());
  s.latency_p99_us = std::min(latency_.Percentile(0.99), s.latency_max_us);
  s.published = published_;
  s.errors = errors_;
  s.raw_sequence = raw_sequence_;
  return s;
}

PublisherStatistics LcmPublisher::statistics() const {
  PublisherStatistics s;
  const HeadingPublishStatistics own = publish_statistics();
  s.publish_latency_max_us = own.latency_max_us;
  s.publish_latency_p99_us = own.latency_p99_us;
  s.published_messages = own.published;
  s.publish_errors = own.errors;
  // Per-reason counters, instance id and last rejection: the process's
  // (one listener at a time; a reload makes a new one).
  const CommandStatistics detail = ProcessCommandStatistics();
  const auto reason = [&](CommandRejection why) {
    return commands_ != nullptr ? commands_->rejected(why)
                                : detail.rejected_by_reason[static_cast<size_t>(why)];
  };
  s.command_instance_id = commands_ != nullptr ? commands_->instance_id() : detail.instance_id;
  s.commands_rejected_not_local = reason(CommandRejection::kNotLocal);
  s.commands_rejected_bad_mac = reason(CommandRejection::kBadMac);
  s.commands_rejected_wrong_instance = reason(CommandRejection::kWrongInstance);
  s.commands_rejected_stale = reason(CommandRejection::kStale);
  s.commands_rejected_replayed = reason(CommandRejection::kDuplicateNonce);
  s.commands_rejected_old_version = reason(CommandRejection::kOldVersion);
  s.commands_rejected_invalid =
      reason(CommandRejection::kWrongSize) + reason(CommandRejection::kWrongFingerprint) +
      reason(CommandRejection::kMalformed) + reason(CommandRejection::kUnknownCommand) +
      reason(CommandRejection::kBadArgument);
  s.last_rejected_nonce = detail.last_rejected_nonce;
  if (detail.last_rejection >= 0) {
    s.last_command_rejection =
        DescribeRejection(static_cast<CommandRejection>(detail.last_rejection));
  }
  if (commands_ != nullptr) {
    s.commands_accepted = commands_->accepted();
    s.commands_rejected = commands_->rejected();
    s.last_command_nonce = commands_->last_nonce();
  } else {
    const CommandStatistics process = ProcessCommandStatistics();
    s.commands_accepted = process.accepted;
    s.commands_rejected = process.rejected;
    s.last_command_nonce = process.last_nonce;
  }
  return s;
}

}  // namespace compassd
