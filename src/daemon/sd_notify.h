// compassd — systemd's notification protocol (sd_notify(3)), without
// libsystemd: one AF_UNIX datagram per message to $NOTIFY_SOCKET (a path, or
// "@name" for the abstract namespace). Without NOTIFY_SOCKET every call is a
// no-op, so the daemon runs the same with or without systemd.
//
// The watchdog interval comes from $WATCHDOG_USEC (honoured only when
// $WATCHDOG_PID is unset or names this process); the daemon pets at half of
// it, and only while the realtime loop makes progress.
#ifndef COMPASSD_DAEMON_SD_NOTIFY_H_
#define COMPASSD_DAEMON_SD_NOTIFY_H_

#include <cstdint>
#include <string>
#include <string_view>

namespace compassd {

class SdNotifier {
 public:
  // Reads NOTIFY_SOCKET / WATCHDOG_USEC / WATCHDOG_PID from the environment.
  SdNotifier();
  ~SdNotifier();
  SdNotifier(const SdNotifier&) = delete;
  SdNotifier& operator=(const SdNotifier&) = delete;

  bool enabled() const { return fd_ >= 0; }
  // 0 when systemd asked for no watchdog.
  uint64_t watchdog_usec() const { return watchdog_usec_; }

  // Sends "READY=1", "WATCHDOG=1", "STATUS=...", "STOPPING=1", "RELOADING=1"
  // ... (newline-separated assignments). Returns false if the send failed.
  bool Notify(std::string_view message);

 private:
  int fd_ = -1;
  std::string address_;  // sun_path bytes (leading NUL for abstract)
  uint64_t watchdog_usec_ = 0;
};

}  // namespace compassd

#endif  // COMPASSD_DAEMON_SD_NOTIFY_H_
