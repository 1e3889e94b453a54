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
#include "lcm/command_auth.h"
#include "lcm/lcm_sockets.h"

namespace compassd {
namespace {

// Smallest command_t: hash, utime, nonce, instance_id, auth, mac, two empty
// strings (length 1: NUL).
constexpr size_t kMinMessageBytes = kCommandFixedBytes + (4 + 1) + (4 + 1);

std::atomic<uint64_t> g_accepted{0};
std::atomic<uint64_t> g_rejected{0};
std::atomic<int64_t> g_last_nonce{0};
std::array<std::atomic<uint64_t>, kCommandRejectionCount> g_rejected_by_reason{};
std::atomic<int64_t> g_instance_id{0};
std::atomic<int64_t> g_last_rejected_nonce{0};
std::atomic<int> g_last_rejection{-1};

int64_t NowMonotonicMicros() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<int64_t>(t.tv_sec) * 1'000'000 + t.tv_nsec / 1000;
}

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
  for (size_t i = 0; i < s.rejected_by_reason.size(); ++i) {
    s.rejected_by_reason[i] = g_rejected_by_reason[i].load();
  }
  s.instance_id = g_instance_id.load();
  s.last_rejected_nonce = g_last_rejected_nonce.load();
  s.last_rejection = g_last_rejection.load();
  return s;
}

std::string DescribeRejection(CommandRejection rejection) {
  const std::string name(ToString(rejection));
  switch (rejection) {
    case CommandRejection::kOldVersion:
      return name + ": the sender uses command_t version 1; update it (compassctl, or regenerate "
                    "the types from compassd's command_t.lcm)";
    case CommandRejection::kNotLocal:
      return name + ": from another host, which [lcm] commands does not allow unsigned (sign it "
                    "with the command key under commands = \"authenticated\")";
    case CommandRejection::kBadMac:
      return name + ": the MAC does not verify (a key other than the daemon's, or the daemon "
                    "has no key: [lcm] command_key_file)";
    case CommandRejection::kWrongInstance:
      return name + ": instance_id is not this daemon's status_t.command_instance_id (restarted "
                    "since, or a replayed capture)";
    case CommandRejection::kStale:
      return name + ": utime is not within [lcm] command_window_s of the daemon's clock (copy "
                    "it from a fresh status_t.utime)";
    case CommandRejection::kDuplicateNonce:
      return name + ": the nonce was used already (a replay), or is 0";
    default:
      return name + ": the message is not a valid command_t (see the daemon's log)";
  }
}

std::string_view ToString(CommandRejection rejection) {
  switch (rejection) {
    case CommandRejection::kWrongSize: return "wrong size";
    case CommandRejection::kWrongFingerprint: return "wrong fingerprint";
    case CommandRejection::kMalformed: return "malformed";
    case CommandRejection::kUnknownCommand: return "unknown command";
    case CommandRejection::kBadArgument: return "bad argument";
    case CommandRejection::kDuplicateNonce: return "duplicate nonce";
    case CommandRejection::kOldVersion: return "old command_t version";
    case CommandRejection::kNotLocal: return "not local";
    case CommandRejection::kBadMac: return "bad mac";
    case CommandRejection::kWrongInstance: return "wrong instance";
    case CommandRejection::kStale: return "stale";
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
  if (data != nullptr && size >= 8 && ReadBigEndian(data, 8) == kCommandV1Fingerprint) {
    *rejection = CommandRejection::kOldVersion;
    *error = "a command_t of version 1 (no instance id, no MAC), from a compassctl or client "
             "older than this daemon; update it";
    return false;
  }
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
  const uint8_t auth = data[kCommandAuthOffset];
  if (auth != command_t::AUTH_NONE && auth != command_t::AUTH_HMAC_SHA256) {
    *rejection = CommandRejection::kMalformed;
    *error = "auth is " + std::to_string(auth) + " (0 = none, 1 = HMAC-SHA-256)";
    return false;
  }
  if (auth == command_t::AUTH_NONE) {
    for (size_t i = kCommandMacOffset; i < kCommandFixedBytes; ++i) {
      if (data[i] != 0) {
        *rejection = CommandRejection::kMalformed;
        *error = "an unsigned command (auth 0) must have an all-zero mac";
        return false;
      }
    }
  }
  size_t pos = kCommandFixedBytes;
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
  parsed.instance_id = msg.instance_id;
  parsed.is_signed = msg.auth == command_t::AUTH_HMAC_SHA256;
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
                                 Logger logger, Handler handler, CommandAuthOptions auth)
    : channel_(channel),
      logger_(std::move(logger)),
      handler_(std::move(handler)),
      auth_(auth),
      instance_id_(NewCommandInstanceId()),
      origin_is_local_(url.rfind("memq://", 0) == 0 || url.rfind("file://", 0) == 0) {
  InitCommandCrypto();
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
    const bool signed_from_network = auth_.policy == CommandPolicy::kAuthenticated;
    if (sockets.size() == 1 && AttachLcmCommandFilter(sockets.front(), channel_,
                                                      signed_from_network, &filter_error)) {
      filtered_ = true;
      origin_is_local_ = true;
    } else {
      Log("LCM: no kernel filter on the command socket (" +
          (sockets.size() == 1 ? filter_error : std::to_string(sockets.size()) + " new sockets") +
          "); the origin of commands on " + url +
          " is unknown, so unsigned commands are refused as not local");
    }
  } else if (!origin_is_local_) {
    Log("LCM: commands on " + url + " cannot be traced to this host; only signed commands "
        "(lcm.commands = \"authenticated\") are accepted");
  }
  g_instance_id = instance_id_;
}

CommandListener::CommandListener(Logger logger, Handler handler, CommandAuthOptions auth,
                                 bool origin_is_local)
    : logger_(std::move(logger)),
      handler_(std::move(handler)),
      auth_(auth),
      instance_id_(NewCommandInstanceId()),
      origin_is_local_(origin_is_local) {}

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
  HandleMessage(data, size, NowMonotonicMicros());
}

void CommandListener::HandleMessage(const void* data, size_t size, int64_t now_us) {
  // The kernel filter cut a datagram from elsewhere to nothing (lcm_sockets.h).
  if (size == 0 && filtered_) {
    Reject(CommandRejection::kNotLocal,
           std::string("from another host; lcm.commands = \"") +
               (auth_.policy == CommandPolicy::kAuthenticated ? "authenticated" : "local") +
               "\" accepts " +
               (auth_.policy == CommandPolicy::kAuthenticated ? "only signed commands from there"
                                                               : "commands from this host only"),
           size, 0);
    return;
  }
  DaemonCommand command;
  CommandRejection why = CommandRejection::kMalformed;
  std::string error;
  if (!ParseCommandMessage(data, size, &command, &why, &error)) {
    Reject(why, error, size, 0);
    return;
  }
  const bool authenticated = auth_.policy == CommandPolicy::kAuthenticated;
  if (command.is_signed && authenticated) {
    // From anywhere: the MAC first (nothing else of an unverified message
    // is trusted), then the instance, the time and (below) the nonce.
    if (!auth_.has_key) {
      Reject(CommandRejection::kBadMac,
             "signed, but the daemon has no command key (see its start-up log)", size,
             command.nonce);
      return;
    }
    if (!VerifyCommandEncoding(auth_.key, static_cast<const uint8_t*>(data), size)) {
      Reject(CommandRejection::kBadMac, "the MAC does not verify with the daemon's key", size,
             command.nonce);
      return;
    }
    if (command.instance_id != instance_id_) {
      Reject(CommandRejection::kWrongInstance,
             "instance_id " + std::to_string(command.instance_id) + " is not this daemon's " +
                 std::to_string(instance_id_) + " (status_t.command_instance_id)",
             size, command.nonce);
      return;
    }
    const int64_t age_us = now_us - command.utime;
    if (age_us < 0 || age_us > auth_.window_us) {
      Reject(CommandRejection::kStale,
             "utime is " + std::to_string(age_us / 1000) + " ms " +
                 (age_us < 0 ? "ahead of" : "behind") + " the daemon's clock (window " +
                 std::to_string(auth_.window_us / 1000) + " ms; copy status_t.utime)",
             size, command.nonce);
      return;
    }
  } else if (!origin_is_local_) {
    Reject(CommandRejection::kNotLocal,
           std::string(command.is_signed ? "signed, but lcm.commands = \"local\" checks no MAC"
                                         : "unsigned") +
               ", and this transport cannot tell this host's commands from others'",
           size, command.nonce);
    return;
  }
  // Local (kernel-checked) or verified: an instance id, when given, must be ours.
  if (command.instance_id != 0 && command.instance_id != instance_id_) {
    Reject(CommandRejection::kWrongInstance,
           "instance_id " + std::to_string(command.instance_id) + " is not this daemon's " +
               std::to_string(instance_id_),
           size, command.nonce);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(nonce_mutex_);
    NonceEntry* free_slot = nullptr;
    for (NonceEntry& entry : nonces_) {
      if (entry.nonce != 0 && now_us - entry.arrival_us > auth_.window_us) entry.nonce = 0;
      if (entry.nonce == command.nonce) {
        Reject(CommandRejection::kDuplicateNonce,
               "nonce " + std::to_string(command.nonce) + " was already used", size,
               command.nonce);
        return;
      }
      if (entry.nonce == 0 && free_slot == nullptr) free_slot = &entry;
    }
    if (free_slot == nullptr) {
      Reject(CommandRejection::kDuplicateNonce,
             "nonce cache full: " + std::to_string(kNonceCacheSize) + " commands within " +
                 std::to_string(auth_.window_us / 1000) + " ms",
             size, command.nonce);
      return;
    }
    *free_slot = NonceEntry{command.nonce, now_us};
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

void CommandListener::Reject(CommandRejection why, const std::string& error, size_t size,
                             int64_t nonce) {
  ++rejected_;
  ++g_rejected;
  // Rate-limited per reason: a flood of one kind cannot hide another.
  const uint64_t n = ++rejected_by_reason_[static_cast<size_t>(why)];
  ++g_rejected_by_reason[static_cast<size_t>(why)];
  g_last_rejected_nonce = nonce;
  g_last_rejection = static_cast<int>(why);
  if (n <= 10 || n % 1000 == 0) {
    Log("LCM command ignored on \"" + channel_ + "\" (" + std::string(ToString(why)) + ", " +
        std::to_string(size) + " bytes" +
        (nonce != 0 ? ", nonce " + std::to_string(nonce) : std::string()) + "): " + error + " [" +
        std::to_string(n) + " " + std::string(ToString(why)) + " so far" +
        (n == 10 ? "; logging only every 1000th of these from now" : "") + "]");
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
