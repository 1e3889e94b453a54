#include "lcm/command_listener.h"

#include <poll.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <stdexcept>
#include <utility>

#include "compassd/command_t.hpp"
#include "lcm/lcm_sockets.h"

namespace compassd {
namespace {

// Smallest command_t: hash, utime, nonce, two empty strings (length 1: NUL).
constexpr size_t kMinMessageBytes = 8 + 8 + 8 + (4 + 1) + (4 + 1);

std::atomic<uint64_t> g_accepted{0};
std::atomic<uint64_t> g_rejected{0};
std::atomic<int64_t> g_last_nonce{0};

uint64_t ReadBigEndian(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | p[i];
  return v;
}

// Checks one LCM string (int32 length incl. NUL, bytes, NUL) at *pos.
bool CheckString(const uint8_t* data, size_t size, size_t* pos, const char* what,
                 std::string* error) {
  if (size - *pos < 4) {
    *error = std::string("truncated before the length of '") + what + "'";
    return false;
  }
  const auto length = static_cast<int32_t>(static_cast<uint32_t>(ReadBigEndian(data + *pos, 4)));
  *pos += 4;
  if (length <= 0) {
    *error = std::string("length of '") + what + "' is " + std::to_string(length) +
             " (must count the terminating NUL, so >= 1)";
    return false;
  }
  const auto ulength = static_cast<size_t>(length);
  if (ulength > size - *pos) {
    *error = std::string("'") + what + "' claims " + std::to_string(length) +
             " bytes but only " + std::to_string(size - *pos) + " remain";
    return false;
  }
  if (ulength - 1 > CommandListener::kMaxStringChars) {
    *error = std::string("'") + what + "' is longer than " +
             std::to_string(CommandListener::kMaxStringChars) + " characters";
    return false;
  }
  if (data[*pos + ulength - 1] != 0) {
    *error = std::string("'") + what + "' is not NUL-terminated";
    return false;
  }
  for (size_t i = 0; i + 1 < ulength; ++i) {
    const uint8_t c = data[*pos + i];
    if (c < 0x20 || c > 0x7e) {
      *error = std::string("'") + what + "' holds a non-printable byte";
      return false;
    }
  }
  *pos += ulength;
  return true;
}

}  // namespace

CommandStatistics ProcessCommandStatistics() noexcept {
  CommandStatistics s;
  s.accepted = g_accepted.load();
  s.rejected = g_rejected.load();
  s.last_nonce = g_last_nonce.load();
  return s;
}

std::string_view ToString(CommandRejection rejection) {
  switch (rejection) {
    case CommandRejection::kWrongSize: return "wrong size";
    case CommandRejection::kWrongFingerprint: return "wrong fingerprint";
    case CommandRejection::kMalformed: return "malformed";
    case CommandRejection::kUnknownCommand: return "unknown command";
    case CommandRejection::kBadArgument: return "bad argument";
    case CommandRejection::kDuplicateNonce: return "duplicate nonce";
  }
  return "?";
}

std::string_view ToString(DaemonCommandKind kind) {
  switch (kind) {
    case DaemonCommandKind::kReset: return "reset";
    case DaemonCommandKind::kSave: return "save";
    case DaemonCommandKind::kMode: return "mode";
  }
  return "?";
}

bool ParseCommandMessage(const void* data_void, size_t size, DaemonCommand* command,
                         CommandRejection* rejection, std::string* error) {
  const auto* data = static_cast<const uint8_t*>(data_void);
  if (data == nullptr || size < kMinMessageBytes || size > CommandListener::kMaxMessageBytes) {
    *rejection = CommandRejection::kWrongSize;
    *error = std::to_string(size) + " bytes; a command_t has " +
             std::to_string(kMinMessageBytes) + " to " +
             std::to_string(CommandListener::kMaxMessageBytes);
    return false;
  }
  const uint64_t hash = ReadBigEndian(data, 8);
  if (hash != static_cast<uint64_t>(command_t::getHash())) {
    *rejection = CommandRejection::kWrongFingerprint;
    char text[96];
    std::snprintf(text, sizeof text, "fingerprint 0x%016llx is not command_t's 0x%016llx",
                  static_cast<unsigned long long>(hash),
                  static_cast<unsigned long long>(command_t::getHash()));
    *error = text;
    return false;
  }
  size_t pos = 8 + 8 + 8;
  if (!CheckString(data, size, &pos, "command", error) ||
      !CheckString(data, size, &pos, "argument", error)) {
    *rejection = CommandRejection::kMalformed;
    return false;
  }
  if (pos != size) {
    *rejection = CommandRejection::kWrongSize;
    *error = std::to_string(size - pos) + " trailing bytes after the message";
    return false;
  }
  // The bytes are now known to be well formed: the generated decoder is safe.
  command_t msg{};
  const int decoded = msg.decode(data, 0, static_cast<int>(size));
  if (decoded != static_cast<int>(size)) {
    *rejection = CommandRejection::kMalformed;
    *error = "the LCM decoder rejected the message";
    return false;
  }
  DaemonCommand parsed;
  parsed.nonce = msg.nonce;
  parsed.utime = msg.utime;
  if (msg.command == "reset" || msg.command == "save") {
    parsed.kind = msg.command == "reset" ? DaemonCommandKind::kReset : DaemonCommandKind::kSave;
    if (!msg.argument.empty()) {
      *rejection = CommandRejection::kBadArgument;
      *error = "'" + msg.command + "' takes no argument, got \"" + msg.argument + "\"";
      return false;
    }
  } else if (msg.command == "mode") {
    parsed.kind = DaemonCommandKind::kMode;
    if (!ParseCalibratorMode(msg.argument, &parsed.mode)) {
      *rejection = CommandRejection::kBadArgument;
      *error = "'mode' needs \"rls\" or \"buffered\", got \"" + msg.argument + "\"";
      return false;
    }
  } else {
    *rejection = CommandRejection::kUnknownCommand;
    *error = "unknown command \"" + msg.command + "\" (known: reset, save, mode)";
    return false;
  }
  if (parsed.nonce == 0) {
    *rejection = CommandRejection::kDuplicateNonce;
    *error = "nonce is 0 (senders must choose a random non-zero nonce)";
    return false;
  }
  *command = parsed;
  return true;
}

CommandListener::CommandListener(const std::string& url, const std::string& channel,
                                 Logger logger, Handler handler)
    : channel_(channel), logger_(std::move(logger)), handler_(std::move(handler)) {
  std::string error;
  if (!ValidateChannelName(channel, &error)) throw std::runtime_error("[lcm] command_channel: " + error);
  lcm_ = LcmHandle::Open(url);
  const std::vector<int> before = OpenDescriptors();
  if (lcm_subscribe(lcm_->get(), channel_.c_str(), &CommandListener::OnMessage, this) == nullptr) {
    throw std::runtime_error("LCM: cannot subscribe to \"" + channel_ + "\" on \"" + url + "\"");
  }
  // udpm:// opens its receive socket (and runs its self-test) in the first
  // subscribe. Let the kernel drop every other channel's packets, so the
  // daemon's own 100 Hz headings do not wake this thread (lcm_sockets.h).
  // Without the filter (another transport, or it cannot be attached) the
  // listener works the same, only wakes more.
  if (url.rfind("udpm://", 0) == 0) {
    const std::vector<int> sockets = NewInetDatagramSockets(before);
    std::string filter_error;
    if (sockets.size() == 1 && AttachLcmChannelFilter(sockets.front(), channel_, &filter_error)) {
      filtered_ = true;
    } else {
      Log("LCM: no kernel filter on the command socket (" +
          (sockets.size() == 1 ? filter_error : std::to_string(sockets.size()) + " new sockets") +
          "); every packet on " + url + " wakes the command listener");
    }
  }
}

CommandListener::CommandListener(Logger logger, Handler handler)
    : logger_(std::move(logger)), handler_(std::move(handler)) {}

CommandListener::~CommandListener() { Stop(); }

void CommandListener::Start() {
  if (!lcm_ || thread_.joinable()) return;
  stop_ = false;
  stop_wakeup_.Consume();  // a Stop() before this Start() is spent
  thread_ = std::thread([this] { Run(); });
}

void CommandListener::Stop() {
  stop_ = true;
  stop_wakeup_.Notify();
  if (thread_.joinable()) thread_.join();
}

// Sleeps in poll() until a message or Stop(): no periodic wake-ups.
void CommandListener::Run() {
  int consecutive_errors = 0;
  const int lcm_fd = lcm_get_fileno(lcm_->get());
  while (!stop_.load()) {
    pollfd fds[2] = {{lcm_fd, POLLIN, 0}, {stop_wakeup_.fd(), POLLIN, 0}};
    const int ready = ::poll(fds, 2, -1);
    if (ready < 0 && errno == EINTR) continue;
    if (stop_.load() || (ready > 0 && (fds[1].revents & POLLIN) != 0)) break;
    const int status = ready > 0 && (fds[0].revents & POLLIN) != 0 ? lcm_handle(lcm_->get()) : -1;
    if (status < 0) {
      if (++consecutive_errors == 1) Log("LCM: receiving on \"" + channel_ + "\" failed; retrying");
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    } else {
      consecutive_errors = 0;
    }
  }
}

void CommandListener::OnMessage(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  static_cast<CommandListener*>(user)->HandleMessage(rbuf->data, rbuf->data_size);
}

void CommandListener::HandleMessage(const void* data, size_t size) {
  DaemonCommand command;
  CommandRejection why = CommandRejection::kMalformed;
  std::string error;
  if (!ParseCommandMessage(data, size, &command, &why, &error)) {
    Reject(why, error, size);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(nonce_mutex_);
    for (int64_t seen : recent_nonces_) {
      if (seen == command.nonce) {
        Reject(CommandRejection::kDuplicateNonce,
               "nonce " + std::to_string(command.nonce) + " was already used", size);
        return;
      }
    }
    recent_nonces_[static_cast<size_t>(next_nonce_slot_)] = command.nonce;
    next_nonce_slot_ = (next_nonce_slot_ + 1) % kRememberedNonces;
  }
  switch (command.kind) {
    case DaemonCommandKind::kReset: reset_requested_ = true; break;
    case DaemonCommandKind::kSave: save_requested_ = true; break;
    case DaemonCommandKind::kMode: mode_requested_ = static_cast<int>(command.mode); break;
  }
  last_nonce_ = command.nonce;
  ++accepted_;
  g_last_nonce = command.nonce;
  ++g_accepted;
  std::string line = "LCM command accepted: " + std::string(ToString(command.kind));
  if (command.kind == DaemonCommandKind::kMode) {
    // Appended piecewise: `" " + std::string(...)` trips GCC 12's false
    // -Wrestrict at -O3 (GCC bug 105651; the Release build).
    line += ' ';
    line += ToString(command.mode);
  }
  Log(line + " (nonce " + std::to_string(command.nonce) + ")");
  if (handler_) handler_(command);
}

bool CommandListener::TakeMode(CalibratorMode* mode) noexcept {
  const int requested = mode_requested_.exchange(-1);
  if (requested < 0) return false;
  *mode = static_cast<CalibratorMode>(requested);
  return true;
}

void CommandListener::Reject(CommandRejection why, const std::string& error, size_t size) {
  const uint64_t n = ++rejected_;
  ++g_rejected;
  ++rejected_by_reason_[static_cast<size_t>(why)];
  if (n <= 10 || n % 1000 == 0) {
    Log("LCM command ignored on \"" + channel_ + "\" (" + std::string(ToString(why)) + ", " +
        std::to_string(size) + " bytes): " + error + " [" + std::to_string(n) +
        " ignored so far" + (n == 10 ? "; logging only every 1000th from now" : "") + "]");
  }
}

void CommandListener::Log(const std::string& line) {
  if (logger_) {
    logger_(line);
  } else {
    std::cerr << "compassd: " << line << '\n';
  }
}

}  // namespace compassd
