// compassctl — talk to a running compassd over LCM.
//
//   compassctl watch [--json] [--count N] [--rate HZ]
//   compassctl status [--json]
//   compassctl reset | save | mode rls|buffered [--no-wait] [--key FILE]
//   compassctl create-key [FILE] [--force] [--group NAME]
//
// watch prints live heading / calibration / status lines (or one JSON object
// per line with --json); status prints one snapshot and exits 0 when the
// daemon is healthy, 1 with the reason when it is not, 2 when no daemon was
// heard within --timeout; reset, save and mode send a command_t on the
// command channel and wait until a status_t echoes its nonce
// (status_t.last_command_nonce), exit 2 if none does within --timeout, 3
// with the daemon's reason when it refuses the command
// (status_t.last_rejected_nonce / last_command_rejection). With --key (or
// $COMPASSCTL_KEY_FILE) the command is signed (lcm/command_auth.h): the
// daemon's instance id and clock are taken from a status_t first.
// create-key writes a new random command key (root; see command_auth.h).
#include <lcm/lcm.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "compassd/calibration_t.hpp"
#include "compassd/command_t.hpp"
#include "compassd/heading_t.hpp"
#include "compassd/status_t.hpp"
#include "config/config.h"
#include "lcm/command_auth.h"
#include "lcm/lcm_handle.h"

namespace compassd {
namespace {

constexpr int kExitOk = 0;
constexpr int kExitUnhealthy = 1;
constexpr int kExitNoDaemon = 2;
constexpr int kExitUsage = 64;
constexpr int kExitUnavailable = 69;
constexpr int kExitRefused = 3;
constexpr int kExitKeyUnreadable = 77;  // sysexits.h EX_NOPERM

constexpr const char* kUsage = R"(usage: compassctl [options] <command>

Talks to a running compassd over LCM.

commands:
  watch              print live heading, calibration and status lines until
                     interrupted (or --count lines); exit 2 when compassd is
                     silent for --timeout seconds
  status             print one snapshot of the daemon's health; exit 0 when
                     healthy, 1 (with the reason) when not, 2 when no daemon
                     was heard within --timeout
  reset              forget the calibration, start again from the configured
                     initial values
  save               persist the current calibration now
  mode rls|buffered  switch the calibration method
                     (reset, save and mode wait until the daemon's status
                     acknowledges the command; exit 2 if it does not, 3
                     with the daemon's reason if it refuses it)
  create-key [FILE]  write a new random command key to FILE (default
                     /etc/compassd/command.key), mode 0640, group compass;
                     keeps an existing one unless --force; run as root,
                     then restart compassd (the daemon reads it at start)

options:
  --url URL          LCM URL (default: $LCM_DEFAULT_URL or compassd's default
                     udpm://239.255.76.67:7667?ttl=0)
  --timeout S        seconds to wait for the daemon (default 5)
  --json             machine-readable output: one JSON object per line
  --count N          watch: exit 0 after N lines
  --rate HZ          watch: at most HZ heading lines per second (default 5;
                     0 = every message)
  --no-wait          reset/save/mode: send and exit without waiting
  --key FILE         reset/save/mode: sign the command with this key
                     (default: $COMPASSCTL_KEY_FILE; unsigned without),
                     needed from another host when compassd has
                     [lcm] commands = "authenticated"
  --force, --group NAME   create-key: replace an existing key; its group
  --heading-channel NAME, --calibration-channel NAME,
  --status-channel NAME, --command-channel NAME
                     channel names, if [lcm] in compassd.toml changes them
  -h, --help         this text

exit status: 0 ok/healthy, 1 unhealthy, 2 no daemon heard / no
acknowledgement, 3 command refused by compassd, 64 usage error, 69 LCM
unavailable, 77 the key file cannot be read
)";

struct Options {
  std::string command;
  std::string argument;
  LcmConfig lcm;
  double timeout_s = 5.0;
  bool json = false;
  long count = 0;
  double rate_hz = 5.0;
  bool wait = true;
  std::string key_file;  // sign with this key ("" = unsigned)
  bool force = false;    // create-key
  std::string group = kCommandKeyGroup;
};

std::string_view StateName(int state) {
  switch (state) {
    case calibration_t::STATE_UNCALIBRATED: return "uncalibrated";
    case calibration_t::STATE_CONVERGING: return "converging";
    case calibration_t::STATE_CALIBRATED: return "calibrated";
    case calibration_t::STATE_DISTURBED: return "disturbed";
    default: return "unknown";
  }
}

std::string_view QualityName(int quality) {
  switch (quality) {
    case heading_t::QUALITY_INVALID: return "invalid";
    case heading_t::QUALITY_ACCELERATING: return "accelerating";
    case heading_t::QUALITY_GOOD: return "good";
    default: return "unknown";
  }
}

std::string_view InvalidReasonName(int reason) {
  switch (reason) {
    case heading_t::INVALID_NONE: return "none";
    case heading_t::INVALID_NON_FINITE: return "non-finite input";
    case heading_t::INVALID_FREE_FALL: return "free fall";
    case heading_t::INVALID_VERTICAL: return "device vertical";
    case heading_t::INVALID_NO_HORIZONTAL_FIELD: return "no horizontal field";
    case heading_t::INVALID_SENSOR_FAILED: return "sensor failed";
    default: return "unknown";
  }
}

std::string_view ModeName(int mode) {
  switch (mode) {
    case calibration_t::MODE_RLS: return "rls";
    case calibration_t::MODE_BUFFERED: return "buffered";
    default: return "unknown";
  }
}

// calibration_t.SOFT_IRON_*: where W comes from (compassd/soft_iron_status.h).
std::string_view SoftIronSourceName(int8_t source) {
  switch (source) {
    case calibration_t::SOFT_IRON_OFF: return "off";
    case calibration_t::SOFT_IRON_IDENTITY: return "identity";
    case calibration_t::SOFT_IRON_LEARNT: return "learnt";
    case calibration_t::SOFT_IRON_KNOWN: return "known";
    default: return "unknown";
  }
}

// ---- tiny JSON writer (numbers, strings, booleans) -------------------------
class Json {
 public:
  explicit Json(std::string_view type) { Add("type", type); }
  Json& Add(std::string_view key, double v) {
    char text[64];
    if (std::isfinite(v)) {
      std::snprintf(text, sizeof text, "%.10g", v);
    } else {
      std::snprintf(text, sizeof text, "null");
    }
    return Raw(key, text);
  }
  Json& Add(std::string_view key, int64_t v) { return Raw(key, std::to_string(v)); }
  Json& Add(std::string_view key, int v) { return Raw(key, std::to_string(v)); }
  Json& Add(std::string_view key, bool v) { return Raw(key, v ? "true" : "false"); }
  Json& Add(std::string_view key, std::string_view v) { return Raw(key, Quote(v)); }
  Json& Add(std::string_view key, const char* v) { return Add(key, std::string_view(v)); }
  Json& Add(std::string_view key, const double* v, int n) {
    std::string array = "[";
    for (int i = 0; i < n; ++i) {
      char text[64];
      std::snprintf(text, sizeof text, std::isfinite(v[i]) ? "%.10g" : "null", v[i]);
      if (i > 0) array += ',';  // (not `"," + std::string`: GCC 12 -O3 -Wrestrict, bug 105651)
      array += text;
    }
    return Raw(key, array + "]");
  }
  std::string str() const { return body_ + "}"; }

 private:
  static std::string Quote(std::string_view s) {
    std::string out = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') {
        out += '\\';
        out += c;
      } else if (static_cast<unsigned char>(c) < 0x20) {
        char esc[8];
        std::snprintf(esc, sizeof esc, "\\u%04x", static_cast<unsigned>(c));
        out += esc;
      } else {
        out += c;
      }
    }
    return out + "\"";
  }
  Json& Raw(std::string_view key, const std::string& value) {
    if (body_.size() > 1) body_ += ',';  // piecewise: GCC 12 -O3 -Wrestrict (bug 105651)
    body_ += Quote(key);
    body_ += ':';
    body_ += value;
    return *this;
  }
  std::string body_ = "{";
};

// heading_t.DECLINATION_* as in [heading] declination_source.
std::string_view DeclinationSourceName(int8_t source) {
  switch (source) {
    case heading_t::DECLINATION_FIXED: return "fixed";
    case heading_t::DECLINATION_WMM: return "wmm";
    default: return "unknown";
  }
}

// status_t.INCLINATION_*: the inclination check's verdict.
std::string_view InclinationCheckName(int8_t state) {
  switch (state) {
    case status_t::INCLINATION_OFF: return "off";
    case status_t::INCLINATION_PENDING: return "pending";
    case status_t::INCLINATION_AGREES: return "agrees";
    case status_t::INCLINATION_CONTRADICTS: return "contradicts";
    default: return "unknown";
  }
}

std::string HeadingJson(const heading_t& m) {
  return Json("heading")
      .Add("utime", m.utime)
      .Add("magnetic_heading_deg", m.magnetic_heading_deg)
      .Add("true_heading_deg", m.true_heading_deg)
      .Add("magnetic_heading_raw_deg", m.magnetic_heading_raw_deg)
      .Add("heading_rate_dps", m.heading_rate_dps)
      .Add("heading_sigma_deg", m.heading_sigma_deg)
      .Add("pitch_deg", m.pitch_deg)
      .Add("roll_deg", m.roll_deg)
      .Add("inclination_deg", m.inclination_deg)
      .Add("mag_cal_device_uT", m.mag_cal_device_uT, 3)
      .Add("field_magnitude_uT", m.field_magnitude_uT)
      .Add("quality", QualityName(m.quality))
      .Add("invalid_reason", InvalidReasonName(m.invalid_reason))
      .Add("calibration_state", StateName(m.calibration_state))
      .Add("disturbed", static_cast<bool>(m.disturbed))
      .Add("sensor_ok", static_cast<bool>(m.sensor_ok))
      .Add("confidence", m.confidence)
      .Add("declination_deg", m.declination_deg)
      .Add("declination_source", DeclinationSourceName(m.declination_source))
      .Add("blackout_zone", static_cast<bool>(m.blackout_zone))
      .str();
}

std::string CalibrationJson(const calibration_t& m) {
  double soft_iron[9];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) soft_iron[3 * r + c] = m.soft_iron_correction[r][c];
  }
  return Json("calibration")
      .Add("utime", m.utime)
      .Add("offset_uT", m.offset_uT, 3)
      .Add("field_uT", m.field_uT)
      .Add("offset_sigma_uT", m.offset_sigma_uT, 3)
      .Add("soft_iron_correction_row_major", soft_iron, 9)
      .Add("confidence", m.confidence)
      .Add("residual_rms_uT", m.residual_rms_uT)
      .Add("mode", ModeName(m.mode))
      .Add("state", StateName(m.state))
      .Add("accepted_samples", m.accepted_samples)
      .Add("rejected_samples", m.rejected_samples)
      .Add("skipped_samples", m.skipped_samples)
      .Add("update_ns_per_sample", m.update_ns_per_sample)
      .Add("fits", m.fits)
      .Add("last_fit_cpu_ns", m.last_fit_cpu_ns)
      .Add("total_fit_cpu_ns", m.total_fit_cpu_ns)
      .Add("soft_iron_source", SoftIronSourceName(m.soft_iron_source))
      .Add("soft_iron_coverage", m.soft_iron_coverage)
      .Add("soft_iron_deviation", m.soft_iron_deviation)
      .Add("soft_iron_fits", m.soft_iron_fits)
      .Add("soft_iron_adoptions", m.soft_iron_adoptions)
      .Add("soft_iron_fallbacks", m.soft_iron_fallbacks)
      .Add("soft_iron_fit_cpu_ns", m.soft_iron_fit_cpu_ns)
      .str();
}

std::string StatusJson(const status_t& m) {
  return Json("status")
      .Add("utime", m.utime)
      .Add("loop_rate_hz", m.loop_rate_hz)
      .Add("loop_jitter_p99_us", m.loop_jitter_p99_us)
      .Add("overruns", m.overruns)
      .Add("samples", m.samples)
      .Add("sensor_errors", m.sensor_errors)
      .Add("rejected_samples", m.rejected_samples)
      .Add("sensor_ok", static_cast<bool>(m.sensor_ok))
      .Add("uptime_s", m.uptime_s)
      .Add("cpu_percent", m.cpu_percent)
      .Add("publish_latency_p99_us", m.publish_latency_p99_us)
      .Add("publish_latency_max_us", m.publish_latency_max_us)
      .Add("published_messages", m.published_messages)
      .Add("publish_errors", m.publish_errors)
      .Add("commands_accepted", m.commands_accepted)
      .Add("commands_rejected", m.commands_rejected)
      .Add("last_command_nonce", m.last_command_nonce)
      .Add("command_instance_id", m.command_instance_id)
      .Add("commands_rejected_not_local", m.commands_rejected_not_local)
      .Add("commands_rejected_bad_mac", m.commands_rejected_bad_mac)
      .Add("commands_rejected_wrong_instance", m.commands_rejected_wrong_instance)
      .Add("commands_rejected_stale", m.commands_rejected_stale)
      .Add("commands_rejected_replayed", m.commands_rejected_replayed)
      .Add("commands_rejected_old_version", m.commands_rejected_old_version)
      .Add("commands_rejected_invalid", m.commands_rejected_invalid)
      .Add("last_rejected_nonce", m.last_rejected_nonce)
      .Add("last_command_rejection", m.last_command_rejection)
      .Add("version", m.version)
      .Add("declination_deg", m.declination_deg)
      .Add("declination_source", DeclinationSourceName(m.declination_source))
      .Add("blackout_zone", static_cast<bool>(m.blackout_zone))
      .Add("inclination_check", InclinationCheckName(m.inclination_check))
      .Add("inclination_measured_deg", m.inclination_measured_deg)
      .Add("inclination_model_deg", m.inclination_model_deg)
      .Add("inclination_allowed_deg", m.inclination_allowed_deg)
      .str();
}

std::string HeadingLine(const heading_t& m) {
  char text[320];
  if (m.quality == heading_t::QUALITY_INVALID) {
    std::snprintf(text, sizeof text,
                  "heading  invalid (%s)  pitch %6.1f°  roll %6.1f°  field %5.1f µT  %s%s",
                  std::string(InvalidReasonName(m.invalid_reason)).c_str(), m.pitch_deg,
                  m.roll_deg, m.field_magnitude_uT,
                  std::string(StateName(m.calibration_state)).c_str(),
                  m.disturbed ? "  DISTURBED" : "");
  } else {
    std::snprintf(text, sizeof text,
                  "heading %6.1f° ± %.1f° magnetic %6.1f° true (declination %+.2f° %s)  turning "
                  "%+6.1f°/s  pitch %6.1f°  roll %6.1f°  field %5.1f µT  %s  %s  confidence "
                  "%.2f%s%s",
                  m.magnetic_heading_deg, m.heading_sigma_deg, m.true_heading_deg,
                  m.declination_deg, std::string(DeclinationSourceName(m.declination_source)).c_str(),
                  m.heading_rate_dps, m.pitch_deg, m.roll_deg,
                  m.field_magnitude_uT, std::string(QualityName(m.quality)).c_str(),
                  std::string(StateName(m.calibration_state)).c_str(), m.confidence,
                  m.disturbed ? "  DISTURBED" : "",
                  m.blackout_zone ? "  BLACKOUT ZONE (H < 2000 nT)" : "");
  }
  return text;
}

// The soft-iron stage's state, one line: W's source, coverage of the
// directions, ||W/cbrt(det W) - I||_F, the fit counters; W itself (rows)
// when it is not the identity.
std::string SoftIronLine(const calibration_t& m) {
  char text[400];
  if (m.soft_iron_source == calibration_t::SOFT_IRON_OFF) {
    return "soft iron  off (sphere: [calibration.soft_iron] enabled = false)";
  }
  std::snprintf(text, sizeof text,
                "soft iron  %s  coverage %.2f  deviation %.4f  fits %lld adopted %lld fallbacks "
                "%lld  fit cpu %.0f us",
                std::string(SoftIronSourceName(m.soft_iron_source)).c_str(), m.soft_iron_coverage,
                m.soft_iron_deviation, static_cast<long long>(m.soft_iron_fits),
                static_cast<long long>(m.soft_iron_adoptions),
                static_cast<long long>(m.soft_iron_fallbacks), 1e-3 * m.soft_iron_fit_cpu_ns);
  std::string line = text;
  if (m.soft_iron_source == calibration_t::SOFT_IRON_LEARNT ||
      m.soft_iron_source == calibration_t::SOFT_IRON_KNOWN) {
    const auto& w = m.soft_iron_correction;
    std::snprintf(text, sizeof text,
                  "  W [[%.4f, %.4f, %.4f], [%.4f, %.4f, %.4f], [%.4f, %.4f, %.4f]]", w[0][0],
                  w[0][1], w[0][2], w[1][0], w[1][1], w[1][2], w[2][0], w[2][1], w[2][2]);
    line += text;
  }
  return line;
}

std::string CalibrationLine(const calibration_t& m) {
  char text[320];
  std::snprintf(text, sizeof text,
                "calibration  %s %s  offset (%.2f, %.2f, %.2f) µT ± (%.2f, %.2f, %.2f)  field "
                "%.2f µT  residual %.2f µT  confidence %.2f  samples %lld accepted %lld rejected "
                "%lld skipped  %.0f ns/sample",
                std::string(ModeName(m.mode)).c_str(), std::string(StateName(m.state)).c_str(),
                m.offset_uT[0], m.offset_uT[1], m.offset_uT[2], m.offset_sigma_uT[0],
                m.offset_sigma_uT[1], m.offset_sigma_uT[2], m.field_uT, m.residual_rms_uT,
                m.confidence, static_cast<long long>(m.accepted_samples),
                static_cast<long long>(m.rejected_samples),
                static_cast<long long>(m.skipped_samples), m.update_ns_per_sample);
  return text;
}

// "  inclination 64.8° (model 65.1° ± 3.4°, agrees)", "" when off.
std::string InclinationText(const status_t& m) {
  if (m.inclination_check == status_t::INCLINATION_OFF) return "";
  char text[160];
  if (m.inclination_check == status_t::INCLINATION_PENDING) {
    std::snprintf(text, sizeof text, "  inclination pending (model %.1f°)", m.inclination_model_deg);
  } else {
    std::snprintf(text, sizeof text, "  inclination %.1f° (model %.1f° ± %.1f°, %s)",
                  m.inclination_measured_deg, m.inclination_model_deg, m.inclination_allowed_deg,
                  m.inclination_check == status_t::INCLINATION_CONTRADICTS
                      ? "CONTRADICTS THE MODEL"
                      : "agrees");
  }
  return text;
}

std::string StatusLine(const status_t& m) {
  char text[480];
  std::snprintf(text, sizeof text,
                "status  compassd %s  up %.0f s  loop %.1f Hz  jitter p99 %.0f µs  overruns %lld  "
                "samples %lld  sensor %s (%lld errors, %lld rejected)  cpu %.1f %%  publish "
                "latency p99 %.0f µs max %.0f µs  declination %+.2f° (%s)%s",
                m.version.c_str(), m.uptime_s, m.loop_rate_hz, m.loop_jitter_p99_us,
                static_cast<long long>(m.overruns), static_cast<long long>(m.samples),
                m.sensor_ok ? "ok" : "FAILING", static_cast<long long>(m.sensor_errors),
                static_cast<long long>(m.rejected_samples), m.cpu_percent,
                m.publish_latency_p99_us, m.publish_latency_max_us, m.declination_deg,
                std::string(DeclinationSourceName(m.declination_source)).c_str(),
                m.blackout_zone ? "  BLACKOUT ZONE" : "");
  return text + InclinationText(m);
}

// The command channel's counters (issue 14), one line.
std::string CommandsLine(const status_t& m) {
  char text[400];
  std::snprintf(text, sizeof text,
                "commands  %s  accepted %lld  refused %lld (not local %lld, bad mac %lld, wrong "
                "instance %lld, stale %lld, replayed %lld, old version %lld, invalid %lld)",
                m.command_instance_id == 0 ? "off" : "on", static_cast<long long>(m.commands_accepted),
                static_cast<long long>(m.commands_rejected),
                static_cast<long long>(m.commands_rejected_not_local),
                static_cast<long long>(m.commands_rejected_bad_mac),
                static_cast<long long>(m.commands_rejected_wrong_instance),
                static_cast<long long>(m.commands_rejected_stale),
                static_cast<long long>(m.commands_rejected_replayed),
                static_cast<long long>(m.commands_rejected_old_version),
                static_cast<long long>(m.commands_rejected_invalid));
  std::string line = text;
  if (!m.last_command_rejection.empty()) line += "\n          last refused: " + m.last_command_rejection;
  return line;
}

// Why a status snapshot is unhealthy; empty when healthy.
std::string Unhealthy(const status_t& m) {
  std::string why;
  auto add = [&why](const std::string& reason) { why += (why.empty() ? "" : "; ") + reason; };
  if (!m.sensor_ok) add("the sensor is failing (" + std::to_string(m.sensor_errors) + " read errors)");
  if (!(m.loop_rate_hz > 0.0)) add("the realtime loop is not running (0 Hz)");
  return why;
}

// ---- receiving ----------------------------------------------------------------
template <typename Message>
bool Decode(const lcm_recv_buf_t* rbuf, Message* msg) {
  try {  // lcm-gen 1.3.1 decoders trust string lengths: guard against garbage
    return msg->decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) ==
           static_cast<int>(rbuf->data_size);
  } catch (const std::exception&) {
    return false;
  }
}

struct Receiver {
  std::optional<heading_t> heading;
  std::optional<calibration_t> calibration;
  std::optional<status_t> status;
  uint64_t received = 0;
};

template <typename Message>
void Store(const lcm_recv_buf_t* rbuf, std::optional<Message>* slot, Receiver* receiver) {
  Message msg{};
  if (!Decode(rbuf, &msg)) return;
  *slot = std::move(msg);
  ++receiver->received;
}

void OnHeading(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* r = static_cast<Receiver*>(user);
  Store(rbuf, &r->heading, r);
}
void OnCalibration(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* r = static_cast<Receiver*>(user);
  Store(rbuf, &r->calibration, r);
}
void OnStatus(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* r = static_cast<Receiver*>(user);
  Store(rbuf, &r->status, r);
}

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Handles messages until pred() is true or timeout_s passed. Returns pred().
template <typename Pred>
bool HandleUntil(lcm_t* lcm, double timeout_s, Pred pred) {
  const auto start = Clock::now();
  while (!pred()) {
    const double left_s = timeout_s - SecondsSince(start);
    if (left_s <= 0) return pred();
    const int ms = static_cast<int>(std::ceil(std::min(left_s, 0.25) * 1000.0));
    if (lcm_handle_timeout(lcm, ms) < 0) {
      std::fprintf(stderr, "compassctl: LCM receive failed\n");
      return false;
    }
  }
  return true;
}

std::string NoDaemon(const Options& o) {
  char text[512];
  std::snprintf(text, sizeof text,
                "compassctl: no compassd heard on \"%s\" within %.1f s (is it running? "
                "systemctl status compassd; same --url and channels as [lcm] in "
                "compassd.toml? a multicast route: ip route add 239.0.0.0/8 dev lo)",
                o.lcm.url.c_str(), o.timeout_s);
  return text;
}

int Status(lcm_t* lcm, const Options& o) {
  Receiver r;
  lcm_subscribe(lcm, o.lcm.status_channel.c_str(), OnStatus, &r);
  lcm_subscribe(lcm, o.lcm.calibration_channel.c_str(), OnCalibration, &r);
  lcm_subscribe(lcm, o.lcm.heading_channel.c_str(), OnHeading, &r);
  const auto start = Clock::now();
  if (!HandleUntil(lcm, o.timeout_s, [&] { return r.status.has_value(); })) {
    std::fprintf(stderr, "%s\n", NoDaemon(o).c_str());
    return kExitNoDaemon;
  }
  // A little longer for the calibration snapshot (same default rate).
  HandleUntil(lcm, std::max(0.0, std::min(o.timeout_s - SecondsSince(start), 1.5)),
              [&] { return r.calibration.has_value() && r.heading.has_value(); });
  const std::string why = Unhealthy(*r.status);
  if (o.json) {
    std::printf("%s\n", StatusJson(*r.status).c_str());
    if (r.calibration) std::printf("%s\n", CalibrationJson(*r.calibration).c_str());
    if (r.heading) std::printf("%s\n", HeadingJson(*r.heading).c_str());
    std::printf("%s\n", Json("health")
                            .Add("healthy", why.empty())
                            .Add("reason", why)
                            .str()
                            .c_str());
  } else {
    std::printf("%s\n", StatusLine(*r.status).c_str());
    std::printf("%s\n", CommandsLine(*r.status).c_str());
    if (r.calibration) {
      std::printf("%s\n", CalibrationLine(*r.calibration).c_str());
      std::printf("%s\n", SoftIronLine(*r.calibration).c_str());
    }
    if (r.heading) std::printf("%s\n", HeadingLine(*r.heading).c_str());
    std::printf("%s\n", why.empty() ? "healthy" : ("UNHEALTHY: " + why).c_str());
  }
  return why.empty() ? kExitOk : kExitUnhealthy;
}

struct WatchState {
  const Options* options;
  long lines = 0;
  Clock::time_point last_heading_print{};
  Clock::time_point last_message = Clock::now();
  bool done() const { return options->count > 0 && lines >= options->count; }
  void Print(const std::string& line) {
    if (done()) return;
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
    ++lines;
  }
};

void WatchHeading(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* w = static_cast<WatchState*>(user);
  heading_t m{};
  if (!Decode(rbuf, &m)) return;
  w->last_message = Clock::now();
  if (w->options->rate_hz > 0 &&
      std::chrono::duration<double>(w->last_message - w->last_heading_print).count() <
          1.0 / w->options->rate_hz) {
    return;
  }
  w->last_heading_print = w->last_message;
  w->Print(w->options->json ? HeadingJson(m) : HeadingLine(m));
}
void WatchCalibration(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* w = static_cast<WatchState*>(user);
  calibration_t m{};
  if (!Decode(rbuf, &m)) return;
  w->last_message = Clock::now();
  // One line per message (--count counts them): the soft-iron part joins it.
  w->Print(w->options->json ? CalibrationJson(m) : CalibrationLine(m) + "  " + SoftIronLine(m));
}
void WatchStatus(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* w = static_cast<WatchState*>(user);
  status_t m{};
  if (!Decode(rbuf, &m)) return;
  w->last_message = Clock::now();
  w->Print(w->options->json ? StatusJson(m) : StatusLine(m));
}

int Watch(lcm_t* lcm, const Options& o) {
  WatchState w{&o};
  lcm_subscribe(lcm, o.lcm.heading_channel.c_str(), WatchHeading, &w);
  lcm_subscribe(lcm, o.lcm.calibration_channel.c_str(), WatchCalibration, &w);
  lcm_subscribe(lcm, o.lcm.status_channel.c_str(), WatchStatus, &w);
  while (!w.done()) {
    if (SecondsSince(w.last_message) > o.timeout_s) {
      std::fprintf(stderr, "%s\n", NoDaemon(o).c_str());
      return kExitNoDaemon;
    }
    if (lcm_handle_timeout(lcm, 250) < 0) {
      std::fprintf(stderr, "compassctl: LCM receive failed\n");
      return kExitUnavailable;
    }
  }
  return kExitOk;
}

int SendCommand(lcm_t* lcm, const Options& o) {
  CommandKey key{};
  if (!o.key_file.empty()) {
    std::string error;
    if (!ReadCommandKeyFile(o.key_file, &key, &error)) {
      std::fprintf(stderr, "compassctl: %s\n", error.c_str());
      return kExitKeyUnreadable;
    }
  }
  Receiver r;
  lcm_subscribe(lcm, o.lcm.status_channel.c_str(), OnStatus, &r);
  command_t cmd{};
  std::random_device random;
  std::mt19937_64 generator((static_cast<uint64_t>(random()) << 32) ^ random() ^
                            static_cast<uint64_t>(Clock::now().time_since_epoch().count()));
  do {
    cmd.nonce = static_cast<int64_t>(generator() >> 1);
  } while (cmd.nonce == 0);
  cmd.utime = 0;
  cmd.instance_id = 0;
  cmd.auth = command_t::AUTH_NONE;
  std::memset(cmd.mac, 0, sizeof cmd.mac);
  cmd.command = o.command;
  cmd.argument = o.argument;
  int64_t not_local_before = -1;
  if (!o.key_file.empty() || o.wait) {
    // A signed command names the daemon's instance and carries its clock;
    // and the counters before sending tell a refusal that names no nonce
    // (a datagram the daemon's kernel filter emptied: "not local").
    if (!HandleUntil(lcm, o.timeout_s, [&] { return r.status.has_value(); })) {
      std::fprintf(stderr, "%s\n", NoDaemon(o).c_str());
      return kExitNoDaemon;
    }
    if (r.status->command_instance_id == 0) {
      std::fprintf(stderr, "compassctl: compassd has commands off ([lcm] commands = \"off\")\n");
      return kExitRefused;
    }
    not_local_before = r.status->commands_rejected_not_local;
    if (!o.key_file.empty()) {
      cmd.utime = r.status->utime;
      cmd.instance_id = r.status->command_instance_id;
      cmd.auth = command_t::AUTH_HMAC_SHA256;
    }
  }
  std::vector<uint8_t> buffer(static_cast<size_t>(cmd.getEncodedSize()));
  cmd.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
  if (cmd.auth == command_t::AUTH_HMAC_SHA256) SignCommandEncoding(key, buffer.data(), buffer.size());
  if (lcm_publish(lcm, o.lcm.command_channel.c_str(), buffer.data(),
                  static_cast<unsigned>(buffer.size())) != 0) {
    std::fprintf(stderr, "compassctl: could not send on \"%s\" via \"%s\"\n",
                 o.lcm.command_channel.c_str(), o.lcm.url.c_str());
    return kExitUnavailable;
  }
  if (!o.wait) {
    std::printf("sent %s (nonce %lld)\n", o.command.c_str(), static_cast<long long>(cmd.nonce));
    return kExitOk;
  }
  bool refused = false;
  const bool acknowledged = HandleUntil(lcm, o.timeout_s, [&] {
    if (!r.status.has_value()) return false;
    if (not_local_before < 0) not_local_before = r.status->commands_rejected_not_local;
    refused = r.status->last_rejected_nonce == cmd.nonce;
    return refused || r.status->last_command_nonce == cmd.nonce;
  }) && !refused;
  if (refused) {
    std::fprintf(stderr, "compassctl: compassd refused '%s': %s\n", o.command.c_str(),
                 r.status->last_command_rejection.c_str());
    return kExitRefused;
  }
  if (!acknowledged) {
    if (r.status) {
      if (r.status->commands_rejected_not_local > not_local_before && not_local_before >= 0) {
        std::fprintf(stderr,
                     "compassctl: compassd refused '%s' as not local (status_t."
                     "commands_rejected_not_local rose): it accepts %s from this host; %s\n",
                     o.command.c_str(), o.key_file.empty() ? "unsigned commands only" : "nothing",
                     o.key_file.empty() ? "sign with --key FILE if its [lcm] commands is "
                                          "\"authenticated\""
                                        : "its [lcm] commands is \"local\"");
        return kExitRefused;
      }
      std::fprintf(stderr,
                   "compassctl: compassd is running but did not acknowledge '%s' within %.1f s "
                   "(it ignored %lld commands so far: see its log, journalctl -u compassd)\n",
                   o.command.c_str(), o.timeout_s,
                   static_cast<long long>(r.status->commands_rejected));
    } else {
      std::fprintf(stderr, "%s\n", NoDaemon(o).c_str());
    }
    return kExitNoDaemon;
  }
  if (o.json) {
    std::printf("%s\n", Json("acknowledged")
                            .Add("command", o.command)
                            .Add("argument", o.argument)
                            .Add("nonce", cmd.nonce)
                            .Add("signed", cmd.auth == command_t::AUTH_HMAC_SHA256)
                            .str()
                            .c_str());
  } else {
    std::printf("%s%s%s: acknowledged by compassd%s\n", o.command.c_str(),
                o.argument.empty() ? "" : " ", o.argument.c_str(),
                cmd.auth == command_t::AUTH_HMAC_SHA256 ? " (signed)" : "");
  }
  return kExitOk;
}

int CreateKey(const Options& o) {
  const std::string path = o.argument.empty() ? std::string(kDefaultCommandKeyFile) : o.argument;
  std::string note;
  std::string error;
  if (!CreateCommandKeyFile(path, o.group, o.force, &note, &error)) {
    std::fprintf(stderr, "compassctl: %s\n", error.c_str());
    return kExitKeyUnreadable;
  }
  if (!note.empty()) std::fprintf(stderr, "compassctl: %s\n", note.c_str());
  if (note.find("left as it is") == std::string::npos) {
    std::printf("wrote a new command key to %s (restart compassd to use it)\n", path.c_str());
  }
  return kExitOk;
}

bool ParseNumber(const char* text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(*value);
}

int Usage(const std::string& error) {
  std::fprintf(stderr, "compassctl: %s\n(see compassctl --help)\n", error.c_str());
  return kExitUsage;
}

int Main(int argc, char** argv) {
  Options o;
  if (const char* env = std::getenv("LCM_DEFAULT_URL"); env != nullptr && *env != '\0') {
    o.lcm.url = env;
  }
  std::vector<std::string> positional;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) return nullptr;
      (void)name;
      return argv[++i];
    };
    std::string key = arg;
    std::optional<std::string> inline_value;
    if (arg.rfind("--", 0) == 0 && arg.find('=') != std::string::npos) {
      key = arg.substr(0, arg.find('='));
      inline_value = arg.substr(arg.find('=') + 1);
    }
    auto take = [&](std::string* out) -> bool {
      if (inline_value) {
        *out = *inline_value;
        return true;
      }
      const char* v = value(key.c_str());
      if (v == nullptr) return false;
      *out = v;
      return true;
    };
    std::string v;
    if (key == "-h" || key == "--help") {
      std::fputs(kUsage, stdout);
      return kExitOk;
    } else if (key == "--json") {
      o.json = true;
    } else if (key == "--no-wait") {
      o.wait = false;
    } else if (key == "--force") {
      o.force = true;
    } else if (key == "--key") {
      if (!take(&o.key_file) || o.key_file.empty()) return Usage("--key needs a file");
    } else if (key == "--group") {
      if (!take(&o.group) || o.group.empty()) return Usage("--group needs a group name");
    } else if (key == "--url") {
      if (!take(&o.lcm.url)) return Usage("--url needs a value");
    } else if (key == "--timeout") {
      double t = 0;
      if (!take(&v) || !ParseNumber(v.c_str(), &t) || t <= 0 || t > 86400) {
        return Usage("--timeout needs a number of seconds in (0, 86400]");
      }
      o.timeout_s = t;
    } else if (key == "--count") {
      double n = 0;
      if (!take(&v) || !ParseNumber(v.c_str(), &n) || n < 1 || n != std::floor(n)) {
        return Usage("--count needs a positive whole number");
      }
      o.count = static_cast<long>(n);
    } else if (key == "--rate") {
      double hz = 0;
      if (!take(&v) || !ParseNumber(v.c_str(), &hz) || hz < 0) {
        return Usage("--rate needs a number of Hz >= 0");
      }
      o.rate_hz = hz;
    } else if (key == "--heading-channel") {
      if (!take(&o.lcm.heading_channel)) return Usage("--heading-channel needs a name");
    } else if (key == "--calibration-channel") {
      if (!take(&o.lcm.calibration_channel)) return Usage("--calibration-channel needs a name");
    } else if (key == "--status-channel") {
      if (!take(&o.lcm.status_channel)) return Usage("--status-channel needs a name");
    } else if (key == "--command-channel") {
      if (!take(&o.lcm.command_channel)) return Usage("--command-channel needs a name");
    } else if (!arg.empty() && arg[0] == '-') {
      return Usage("unknown option '" + arg + "'");
    } else {
      positional.push_back(arg);
    }
  }
  if (positional.empty()) return Usage("no command given (watch, status, reset, save, mode)");
  o.command = positional[0];
  if (o.command == "create-key") {
    if (positional.size() > 2) return Usage("create-key takes at most one file");
    if (positional.size() == 2) o.argument = positional[1];
    return CreateKey(o);
  }
  if (o.key_file.empty()) {
    if (const char* env = std::getenv("COMPASSCTL_KEY_FILE"); env != nullptr && *env != '\0') {
      o.key_file = env;
    }
  }
  const size_t want_args = o.command == "mode" ? 2 : 1;
  if (o.command != "watch" && o.command != "status" && o.command != "reset" &&
      o.command != "save" && o.command != "mode") {
    return Usage("unknown command '" + o.command + "' (watch, status, reset, save, mode)");
  }
  if (positional.size() != want_args) {
    return Usage(o.command == "mode" ? "mode needs one argument: rls or buffered"
                                     : "'" + o.command + "' takes no argument");
  }
  if (o.command == "mode") {
    o.argument = positional[1];
    if (o.argument != "rls" && o.argument != "buffered") {
      return Usage("mode needs rls or buffered, not '" + o.argument + "'");
    }
  }
  for (const std::string* channel : {&o.lcm.heading_channel, &o.lcm.calibration_channel,
                                     &o.lcm.status_channel, &o.lcm.command_channel}) {
    std::string error;
    if (!ValidateChannelName(*channel, &error)) return Usage(error);
  }
  try {
    LcmHandle lcm = LcmHandle::Open(o.lcm.url);
    if (o.command == "watch") return Watch(lcm.get(), o);
    if (o.command == "status") return Status(lcm.get(), o);
    return SendCommand(lcm.get(), o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "compassctl: %s\n", e.what());
    return kExitUnavailable;
  }
}

}  // namespace
}  // namespace compassd

int main(int argc, char** argv) { return compassd::Main(argc, argv); }
