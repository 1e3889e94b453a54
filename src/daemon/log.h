// compassd — log lines for the journal or a terminal.
//
// Under systemd (stderr is the journal stream named by $JOURNAL_STREAM)
// every line carries the sd-daemon(3) priority prefix: "<3>" error,
// "<4>" warning, "<6>" info, "<7>" debug. Otherwise lines read
// "compassd: warning: message". One write(2) per line, thread-safe. Never
// called from the realtime loop (it reports through LoopEvent instead).
#ifndef COMPASSD_DAEMON_LOG_H_
#define COMPASSD_DAEMON_LOG_H_

#include <string_view>

#include "config/config.h"

namespace compassd {

// Chooses the format (journal prefixes unless force_plain) and the level.
void InitLog(bool force_plain);
void SetLogLevel(LogLevel level);

void Log(LogLevel level, std::string_view message);
inline void LogError(std::string_view m) { Log(LogLevel::kError, m); }
inline void LogWarning(std::string_view m) { Log(LogLevel::kWarning, m); }
inline void LogInfo(std::string_view m) { Log(LogLevel::kInfo, m); }
inline void LogDebug(std::string_view m) { Log(LogLevel::kDebug, m); }

}  // namespace compassd

#endif  // COMPASSD_DAEMON_LOG_H_
