// compassd — the config schema: one line per key (see config_schema.h).
//
// To add a key: add the member (with its default) to config.h, one line in
// Schema() below, and its line with a comment in config/compassd.toml (the
// test ShippedConfig.NamesEveryKey fails until you do).
#include "config/config_schema.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace compassd {

namespace {

// Names of the config file's enum values, shared by ToString and the parser.
template <typename E>
using EnumNames = std::vector<std::pair<std::string_view, E>>;

const EnumNames<SensorSourceKind>& SourceNames() {
  static const EnumNames<SensorSourceKind> names = {{"sim", SensorSourceKind::kSim},
                                                    {"replay", SensorSourceKind::kReplay},
                                                    {"iio", SensorSourceKind::kIio},
                                                    {"i2c", SensorSourceKind::kI2c}};
  return names;
}
const EnumNames<ReplayPace>& PaceNames() {
  static const EnumNames<ReplayPace> names = {{"recorded", ReplayPace::kRecorded},
                                              {"fast", ReplayPace::kFast}};
  return names;
}
const EnumNames<IioMode>& IioModeNames() {
  static const EnumNames<IioMode> names = {{"polled", IioMode::kPolled},
                                           {"buffered", IioMode::kBuffered}};
  return names;
}
const EnumNames<GpioEdge>& EdgeNames() {
  static const EnumNames<GpioEdge> names = {
      {"rising", GpioEdge::kRising}, {"falling", GpioEdge::kFalling}, {"both", GpioEdge::kBoth}};
  return names;
}
const EnumNames<LogLevel>& LogLevelNames() {
  static const EnumNames<LogLevel> names = {{"error", LogLevel::kError},
                                            {"warning", LogLevel::kWarning},
                                            {"info", LogLevel::kInfo},
                                            {"debug", LogLevel::kDebug}};
  return names;
}
const EnumNames<DeclinationSource>& DeclinationSourceNames() {
  static const EnumNames<DeclinationSource> names = {{"fixed", DeclinationSource::kFixed},
                                                     {"wmm", DeclinationSource::kWmm}};
  return names;
}
const EnumNames<CalibratorMode>& CalibratorModeNames() {
  static const EnumNames<CalibratorMode> names = {{"rls", CalibratorMode::kRls},
                                                  {"buffered", CalibratorMode::kBuffered}};
  return names;
}

const EnumNames<CommandPolicy>& CommandPolicyNames() {
  static const EnumNames<CommandPolicy> names = {{"off", CommandPolicy::kOff},
                                                 {"local", CommandPolicy::kLocal},
                                                 {"authenticated", CommandPolicy::kAuthenticated}};
  return names;
}

template <typename E>
std::string_view NameOf(const EnumNames<E>& names, E value) {
  for (const auto& [name, v] : names) {
    if (v == value) return name;
  }
  return "?";
}

}  // namespace

std::string_view ToString(SensorSourceKind kind) { return NameOf(SourceNames(), kind); }
std::string_view ToString(ReplayPace pace) { return NameOf(PaceNames(), pace); }
std::string_view ToString(IioMode mode) { return NameOf(IioModeNames(), mode); }
std::string_view ToString(GpioEdge edge) { return NameOf(EdgeNames(), edge); }
std::string_view ToString(LogLevel level) { return NameOf(LogLevelNames(), level); }
std::string_view ToString(CommandPolicy policy) { return NameOf(CommandPolicyNames(), policy); }

namespace config_internal {

std::string FormatDouble(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  std::string text(buffer, result.ptr);
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  return text;
}

std::string QuoteString(std::string_view text) {
  std::string out = "\"";
  for (const char ch : text) {
    const auto byte = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (byte < 0x20 || byte == 0x7f) {
          char escape[8];
          std::snprintf(escape, sizeof(escape), "\\u%04x", byte);
          out += escape;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

std::string DescribeNode(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string:
      return "string " + QuoteString(node.as_string()->get());
    case toml::node_type::integer:
      return "integer " + std::to_string(node.as_integer()->get());
    case toml::node_type::floating_point:
      return "float " + FormatDouble(node.as_floating_point()->get());
    case toml::node_type::boolean:
      return node.as_boolean()->get() ? "boolean true" : "boolean false";
    case toml::node_type::array: {
      const size_t n = node.as_array()->size();
      return "array of " + std::to_string(n) + (n == 1 ? " element" : " elements");
    }
    case toml::node_type::table:
      return "table";
    case toml::node_type::date:
      return "date";
    case toml::node_type::time:
      return "time";
    case toml::node_type::date_time:
      return "date-time";
    case toml::node_type::none:
      break;
  }
  return "nothing";
}

std::string ToLower(std::string_view text) {
  std::string lower(text);
  for (char& ch : lower) {
    if (ch >= 'A' && ch <= 'Z') ch = static_cast<char>(ch - 'A' + 'a');
  }
  return lower;
}

// Optimal string alignment distance (Levenshtein plus adjacent
// transpositions), case-insensitive.
size_t EditDistance(std::string_view a_text, std::string_view b_text) {
  const std::string a = ToLower(a_text);
  const std::string b = ToLower(b_text);
  std::vector<std::vector<size_t>> d(a.size() + 1, std::vector<size_t>(b.size() + 1));
  for (size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
  for (size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
      }
    }
  }
  return d[a.size()][b.size()];
}


namespace {

// ---- ranges ------------------------------------------------------------------

struct Range {
  double min;
  double max;
  bool min_open = false;  // min itself is excluded
  bool max_open = false;

  bool Contains(double v) const {
    return (min_open ? v > min : v >= min) && (max_open ? v < max : v <= max);
  }
  std::string Describe() const {
    return std::string(min_open ? "(" : "[") + Short(min) + ", " + Short(max) +
           (max_open ? ")" : "]");
  }
  // 1000 rather than 1000.0 in messages about ranges.
  static std::string Short(double v) {
    if (v == std::floor(v) && std::fabs(v) < 1e15) {
      return std::to_string(static_cast<int64_t>(v));
    }
    return FormatDouble(v);
  }
};

Range Closed(double min, double max) { return {min, max, false, false}; }
Range OpenClosed(double min, double max) { return {min, max, true, false}; }

// ---- reading nodes -------------------------------------------------------------

// Numbers: TOML floats and integers both read as double.
bool ReadNumber(const toml::node& node, double* value) {
  if (const auto* f = node.as_floating_point()) {
    *value = f->get();
    return true;
  }
  if (const auto* i = node.as_integer()) {
    *value = static_cast<double>(i->get());
    return true;
  }
  return false;
}

std::string CheckNumber(const toml::node& node, const Range& range, std::string_view note,
                        double* value) {
  if (!ReadNumber(node, value)) return "must be a number, got " + DescribeNode(node);
  if (!std::isfinite(*value) || !range.Contains(*value)) {
    return "must be in " + range.Describe() + std::string(note) + ", got " + FormatDouble(*value);
  }
  return "";
}

std::string FormatHex(int64_t value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "0x%02llx", static_cast<unsigned long long>(value));
  return buffer;
}

// Accessors: generic lambdas `[](auto& c) -> auto& { return c.<path>; }`
// usable on both const and mutable DaemonConfig. KEY(path) spells the key and
// the member once, so the two cannot diverge.
#define KEY(path) #path, [](auto& c) -> auto& { return c.path; }
// For a key whose member sits elsewhere (flat [sensor.sim] over two structs).
#define KEY_AS(key, path) #key, [](auto& c) -> auto& { return c.path; }

template <typename Access>
KeySpec Number(std::string key, Access access, Range range, std::string note = "") {
  return {std::move(key),
          [access, range, note](const toml::node& node, DaemonConfig& c) {
            double value = 0.0;
            std::string problem = CheckNumber(node, range, note, &value);
            if (problem.empty()) access(c) = value;
            return problem;
          },
          [access](const DaemonConfig& c) { return FormatDouble(access(c)); }};
}

enum class IntStyle { kDecimal, kHex };

template <typename Access>
KeySpec Integer(std::string key, Access access, int64_t min, int64_t max, std::string note = "",
                IntStyle style = IntStyle::kDecimal) {
  using Member = std::remove_cvref_t<decltype(access(std::declval<DaemonConfig&>()))>;
  static_assert(std::is_integral_v<Member>);
  const auto show = [style](int64_t v) {
    return style == IntStyle::kHex && v > 0 ? FormatHex(v) : std::to_string(v);
  };
  return {std::move(key),
          [access, min, max, note, show](const toml::node& node, DaemonConfig& c) {
            const auto* integer = node.as_integer();
            if (integer == nullptr) return "must be an integer, got " + DescribeNode(node);
            const int64_t value = integer->get();
            if (value < min || value > max) {
              return "must be in [" + show(min) + ", " + show(max) + "]" + note + ", got " +
                     show(value);
            }
            access(c) = static_cast<Member>(value);
            return std::string();
          },
          [access, show](const DaemonConfig& c) { return show(static_cast<int64_t>(access(c))); }};
}

template <typename Access>
KeySpec Bool(std::string key, Access access) {
  return {std::move(key),
          [access](const toml::node& node, DaemonConfig& c) {
            const auto* boolean = node.as_boolean();
            if (boolean == nullptr) return "must be true or false, got " + DescribeNode(node);
            access(c) = boolean->get();
            return std::string();
          },
          [access](const DaemonConfig& c) { return std::string(access(c) ? "true" : "false"); }};
}

// An on/off key that also takes 0 and 1 (`enabled = 0` disables, as users
// write it in other daemons' files).
template <typename Access>
KeySpec Switch(std::string key, Access access) {
  return {std::move(key),
          [access](const toml::node& node, DaemonConfig& c) {
            if (const auto* boolean = node.as_boolean()) {
              access(c) = boolean->get();
              return std::string();
            }
            if (const auto* integer = node.as_integer();
                integer != nullptr && (integer->get() == 0 || integer->get() == 1)) {
              access(c) = integer->get() == 1;
              return std::string();
            }
            return "must be true or false (or 1 or 0), got " + DescribeNode(node);
          },
          [access](const DaemonConfig& c) { return std::string(access(c) ? "true" : "false"); }};
}

// A string rule returns "" or what is wrong with the (already type-checked) text.
using StringRule = std::function<std::string(std::string_view text)>;

std::string AnyString(std::string_view) { return ""; }

std::string AbsolutePath(std::string_view text) {
  if (text.empty() || text.front() != '/') return "must be an absolute path (starting with /)";
  return "";
}

// [heading] date: "" (the system clock) or a calendar date "YYYY-MM-DD".
std::string EmptyOrIsoDate(std::string_view text) {
  if (text.empty()) return "";
  double year = 0.0;
  std::string error;
  return ParseIsoDate(text, &year, &error) ? "" : error.substr(0, error.find(", got"));
}

std::string EmptyOrAbsolutePath(std::string_view text) {
  return text.empty() ? "" : AbsolutePath(text);
}

std::string LcmChannel(std::string_view text) {
  if (text.empty()) return "must not be empty (an LCM channel name such as \"COMPASS_HEADING\")";
  if (text.size() > 63) return "must be at most 63 characters (LCM's limit)";
  for (const char ch : text) {
    if (ch <= 0x20 || ch >= 0x7f) {
      return "must be printable ASCII without spaces (an LCM channel name such as "
             "\"COMPASS_HEADING\")";
    }
  }
  return "";
}

// udpm://GROUP:PORT?opt=v&... (GROUP an IPv4 multicast address), or any
// other LCM provider by its scheme.
std::string LcmUrl(std::string_view text) {
  static constexpr std::string_view kSchemes[] = {"udpm://", "mpudpm://", "memq://", "file://",
                                                  "tcpq://"};
  const std::string allowed =
      "must start with an LCM provider: udpm://GROUP:PORT?ttl=N, mpudpm://, memq://, file://PATH, "
      "tcpq://HOST:PORT";
  const auto* scheme = std::find_if(std::begin(kSchemes), std::end(kSchemes),
                                    [&](std::string_view s) { return text.starts_with(s); });
  if (scheme == std::end(kSchemes)) return allowed;
  for (const char ch : text) {
    if (ch <= 0x20 || ch >= 0x7f) return "must not contain spaces or control characters";
  }
  if (*scheme != "udpm://") return "";
  std::string_view rest = text.substr(scheme->size());
  std::string_view options;
  if (const size_t q = rest.find('?'); q != std::string_view::npos) {
    options = rest.substr(q + 1);
    rest = rest.substr(0, q);
  }
  if (rest.empty()) return "";  // udpm:// alone = LCM's default group and port
  const std::string form =
      "udpm URL must be udpm://GROUP:PORT with GROUP an IPv4 multicast address "
      "(224.0.0.0-239.255.255.255) and PORT in [1, 65535], e.g. udpm://239.255.76.67:7667?ttl=0";
  const size_t colon = rest.rfind(':');
  if (colon == std::string_view::npos) return form;
  const std::string_view group = rest.substr(0, colon);
  const std::string_view port_text = rest.substr(colon + 1);
  unsigned octets[4];
  char tail = 0;
  const std::string group_string(group);
  if (std::sscanf(group_string.c_str(), "%u.%u.%u.%u%c", &octets[0], &octets[1], &octets[2],
                  &octets[3], &tail) != 4 ||
      octets[0] < 224 || octets[0] > 239 || octets[1] > 255 || octets[2] > 255 || octets[3] > 255) {
    return form;
  }
  unsigned port = 0;
  const auto parsed = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (parsed.ec != std::errc() || parsed.ptr != port_text.data() + port_text.size() || port < 1 ||
      port > 65535) {
    return form;
  }
  // Options: key=value pairs; ttl must be 0..255 (0 = this host only).
  while (!options.empty()) {
    const size_t amp = options.find('&');
    const std::string_view option = options.substr(0, amp);
    options = amp == std::string_view::npos ? std::string_view() : options.substr(amp + 1);
    const size_t eq = option.find('=');
    if (eq == std::string_view::npos) return "udpm URL option \"" + std::string(option) +
                                             "\" must be key=value (e.g. ttl=0)";
    if (option.substr(0, eq) == "ttl") {
      const std::string_view ttl_text = option.substr(eq + 1);
      unsigned ttl = 0;
      const auto r = std::from_chars(ttl_text.data(), ttl_text.data() + ttl_text.size(), ttl);
      if (r.ec != std::errc() || r.ptr != ttl_text.data() + ttl_text.size() || ttl > 255) {
        return "udpm URL option ttl must be in [0, 255] (0 = this host only)";
      }
    }
  }
  return "";
}

template <typename Access>
KeySpec String(std::string key, Access access, StringRule rule = AnyString) {
  return {std::move(key),
          [access, rule](const toml::node& node, DaemonConfig& c) {
            const auto* string = node.as_string();
            if (string == nullptr) return "must be a string, got " + DescribeNode(node);
            const std::string& text = string->get();
            for (const char ch : text) {
              if (ch == '\0' || ch == '\n' || ch == '\r') {
                return "must not contain NUL or line breaks, got " + QuoteString(text);
              }
            }
            std::string problem = rule(text);
            if (!problem.empty()) return problem + ", got " + QuoteString(text);
            access(c) = text;
            return std::string();
          },
          [access](const DaemonConfig& c) { return QuoteString(access(c)); }};
}

// "must be one of "a", "b", got "x"" plus a suggestion when x is close to
// one of them (a typo or the wrong case).
std::string NotOneOf(const std::vector<std::string_view>& allowed, std::string_view got_text,
                     const std::string& got_description) {
  std::string message = "must be one of ";
  std::string_view best;
  size_t best_distance = std::string::npos;
  for (size_t i = 0; i < allowed.size(); ++i) {
    message += (i ? ", " : "") + QuoteString(allowed[i]);
    const size_t distance = EditDistance(got_text, allowed[i]);
    if (distance < best_distance) {
      best_distance = distance;
      best = allowed[i];
    }
  }
  message += ", got " + got_description;
  if (!got_text.empty() && best_distance <= std::max<size_t>(2, got_text.size() / 3)) {
    message += "; did you mean " + QuoteString(best) + "?";
  }
  return message;
}

// A string member restricted to a list of names (e.g. chip names).
template <typename Access>
KeySpec Choice(std::string key, Access access, std::vector<std::string_view> allowed) {
  return {std::move(key),
          [access, allowed](const toml::node& node, DaemonConfig& c) {
            const auto* string = node.as_string();
            if (string == nullptr) return NotOneOf(allowed, "", DescribeNode(node));
            if (std::find(allowed.begin(), allowed.end(), string->get()) == allowed.end()) {
              return NotOneOf(allowed, string->get(), QuoteString(string->get()));
            }
            access(c) = string->get();
            return std::string();
          },
          [access](const DaemonConfig& c) { return QuoteString(access(c)); }};
}

template <typename E, typename Access>
KeySpec Enum(std::string key, Access access, const EnumNames<E>& names) {
  return {std::move(key),
          [access, &names](const toml::node& node, DaemonConfig& c) {
            std::vector<std::string_view> allowed;
            for (const auto& entry : names) allowed.push_back(entry.first);
            const auto* string = node.as_string();
            if (string == nullptr) return NotOneOf(allowed, "", DescribeNode(node));
            for (const auto& [name, value] : names) {
              if (name == string->get()) {
                access(c) = value;
                return std::string();
              }
            }
            return NotOneOf(allowed, string->get(), QuoteString(string->get()));
          },
          [access, &names](const DaemonConfig& c) {
            return QuoteString(NameOf(names, access(c)));
          }};
}

// Reads an array of `n` numbers in `range`; "" or the problem.
std::string ReadNumbers(const toml::node& node, size_t n, const Range& range, std::string_view what,
                        double* values) {
  const auto* array = node.as_array();
  if (array == nullptr || array->size() != n) {
    return "must be " + std::string(what) + ", got " + DescribeNode(node);
  }
  for (size_t i = 0; i < n; ++i) {
    std::string problem = CheckNumber((*array)[i], range, "", &values[i]);
    if (!problem.empty()) {
      return "element " + std::to_string(i + 1) + " of " + std::to_string(n) + " " + problem;
    }
  }
  return "";
}

template <typename Access>
KeySpec Vector3(std::string key, Access access, Range range) {
  return {std::move(key),
          [access, range](const toml::node& node, DaemonConfig& c) {
            double v[3];
            std::string problem = ReadNumbers(node, 3, range, "an array of 3 numbers [x, y, z]", v);
            if (problem.empty()) access(c) = Eigen::Vector3d(v[0], v[1], v[2]);
            return problem;
          },
          [access](const DaemonConfig& c) {
            const Eigen::Vector3d& v = access(c);
            // Appended piece by piece: GCC 12's -O3 flags `"[" + string`
            // with a false -Wrestrict (GCC bug 105651).
            std::string text = "[";
            text += FormatDouble(v.x());
            text += ", ";
            text += FormatDouble(v.y());
            text += ", ";
            text += FormatDouble(v.z());
            text += "]";
            return text;
          }};
}

// 3x3 matrices: an array of 3 rows, each an array of 3 numbers in
// `range`, then `check` (returns "" or the problem) on the whole matrix.
using MatrixRule = std::function<std::string(const Eigen::Matrix3d& m)>;

template <typename Access>
KeySpec Matrix3(std::string key, Access access, Range range, MatrixRule check) {
  return {std::move(key),
          [access, range, check](const toml::node& node, DaemonConfig& c) {
            const std::string shape =
                "a 3x3 matrix: an array of 3 rows, each an array of 3 numbers";
            const auto* rows = node.as_array();
            if (rows == nullptr || rows->size() != 3) {
              return "must be " + shape + ", got " + DescribeNode(node);
            }
            Eigen::Matrix3d m;
            for (int r = 0; r < 3; ++r) {
              double v[3];
              std::string problem = ReadNumbers((*rows)[static_cast<size_t>(r)], 3, range,
                                                "an array of 3 numbers", v);
              if (!problem.empty()) return "row " + std::to_string(r + 1) + " " + problem;
              m.row(r) << v[0], v[1], v[2];
            }
            std::string problem = check(m);
            if (problem.empty()) access(c) = m;
            return problem;
          },
          [access](const DaemonConfig& c) {
            const Eigen::Matrix3d& m = access(c);
            std::string text = "[";
            for (int r = 0; r < 3; ++r) {
              text += std::string(r ? ", " : "") + "[" + FormatDouble(m(r, 0)) + ", " +
                      FormatDouble(m(r, 1)) + ", " + FormatDouble(m(r, 2)) + "]";
            }
            return text + "]";
          }};
}

// Mount matrices: orthonormal within kMountTolerance per element.
constexpr double kMountTolerance = 1e-3;

std::string Orthonormal(const Eigen::Matrix3d& m) {
  const double off_identity =
      (m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = m.determinant();
  if (off_identity <= kMountTolerance && std::fabs(std::fabs(det) - 1.0) <= kMountTolerance) {
    return "";
  }
  return "must be orthonormal (a rotation or reflection: M*M^T = I and det = +1 or -1, within " +
         FormatDouble(kMountTolerance) + "), got M*M^T off I by up to " +
         FormatDouble(off_identity) + " and det = " + FormatDouble(det);
}

// Simulated soft iron: invertible and not too distorting (the simulator's
// own limit: condition number at most 10).
std::string WellConditioned(const Eigen::Matrix3d& m) {
  const Eigen::Vector3d singular = Eigen::JacobiSVD<Eigen::Matrix3d>(m).singularValues();
  const double condition = singular(2) > 0.0 ? singular(0) / singular(2) : std::numeric_limits<double>::infinity();
  if (condition <= 10.0) return "";
  return "must be invertible with a condition number of at most 10 (identity = no soft iron), got " +
         FormatDouble(condition);
}

std::string I2cAddressNote() { return " (0 = the chip's usual address; 7-bit addresses 0x03-0x77)"; }

template <typename Access>
KeySpec I2cAddress(std::string key, Access access) {
  KeySpec spec = Integer(std::move(key), access, 0, 0x77, I2cAddressNote(), IntStyle::kHex);
  auto in_range = spec.parse;
  spec.parse = [in_range, access](const toml::node& node, DaemonConfig& c) {
    const auto* integer = node.as_integer();
    if (integer != nullptr && integer->get() >= 1 && integer->get() <= 2) {
      return "must be 0 or a 7-bit address in [0x03, 0x77] (0x00-0x02 are reserved), got " +
             FormatHex(integer->get());
    }
    return in_range(node, c);
  };
  return spec;
}

template <size_t N>
std::vector<std::string_view> Names(const std::string_view (&list)[N]) {
  return {std::begin(list), std::end(list)};
}

constexpr double kMaxOffsetUT = 5000.0;  // beyond any magnetometer's full scale

}  // namespace

const std::vector<KeySpec>& Schema() {
  static const std::vector<KeySpec> schema = {
      // [sensor]
      Enum(KEY(sensor.source), SourceNames()),
      // [sensor.sim]: SimDeviceOptions (device) and HandheldOptions (handheld)
      Integer(KEY_AS(sensor.sim.seed, sensor.sim.device.seed), 0, INT64_MAX),
      Number(KEY_AS(sensor.sim.rate_hz, sensor.sim.device.rate_hz), OpenClosed(0, 10000)),
      Number(KEY_AS(sensor.sim.earth_field_uT, sensor.sim.device.earth_field_uT), Closed(1, 200)),
      Number(KEY_AS(sensor.sim.dip_deg, sensor.sim.device.dip_deg), Closed(-90, 90)),
      Vector3(KEY_AS(sensor.sim.hard_iron_offset_uT, sensor.sim.device.hard_iron_offset_uT),
              Closed(-2000, 2000)),
      Matrix3(KEY_AS(sensor.sim.soft_iron, sensor.sim.device.soft_iron), Closed(-10, 10),
              WellConditioned),
      Number(KEY_AS(sensor.sim.mag_noise_uT, sensor.sim.device.mag_noise_uT), Closed(0, 100)),
      Number(KEY_AS(sensor.sim.mag_quantum_uT, sensor.sim.device.mag_quantum_uT), Closed(0, 10),
             " (0 = no quantisation)"),
      Number(KEY_AS(sensor.sim.accel_noise_mps2, sensor.sim.device.accel_noise_mps2),
             Closed(0, 20)),
      Number(KEY_AS(sensor.sim.accel_quantum_mps2, sensor.sim.device.accel_quantum_mps2),
             Closed(0, 1), " (0 = no quantisation)"),
      Bool(KEY_AS(sensor.sim.linear_acceleration, sensor.sim.device.linear_acceleration)),
      Number(KEY_AS(sensor.sim.gravity_mps2, sensor.sim.device.gravity_mps2), OpenClosed(0, 20)),
      Number(KEY_AS(sensor.sim.max_tilt_deg, sensor.sim.handheld.max_tilt_deg), Closed(0, 80)),
      Number(KEY_AS(sensor.sim.magnets_per_minute, sensor.sim.handheld.magnets_per_minute),
             Closed(0, 60), " (0 = no passing magnets)"),
      Number(KEY_AS(sensor.sim.magnet_peak_uT, sensor.sim.handheld.magnet_peak_uT),
             Closed(0, 2000)),
      Number(KEY_AS(sensor.sim.rest_probability, sensor.sim.handheld.rest_probability),
             Closed(0, 1)),
      // [sensor.replay]
      String(KEY(sensor.replay.file)),
      Enum(KEY(sensor.replay.pace), PaceNames()),
      Bool(KEY(sensor.replay.loop)),
      String(KEY(sensor.replay.channel)),
      // [sensor.iio]
      String(KEY(sensor.iio.magnetometer)),
      String(KEY(sensor.iio.accelerometer)),
      Enum(KEY(sensor.iio.mode), IioModeNames()),
      Number(KEY(sensor.iio.sampling_frequency_hz), Closed(0, 10000), " (0 = leave as is)"),
      String(KEY(sensor.iio.trigger)),
      Integer(KEY(sensor.iio.buffer_length), 1, 65536),
      Integer(KEY(sensor.iio.watermark), 1, 65536),
      String(KEY(sensor.iio.sysfs_root), AbsolutePath),
      String(KEY(sensor.iio.dev_root), AbsolutePath),
      Number(KEY(sensor.iio.magnetometer_scale_override), Closed(0, 1),
             " (gauss per count; 0 = the driver's in_magn_scale)"),
      // [sensor.i2c]
      String(KEY(sensor.i2c.bus), AbsolutePath),
      Choice(KEY(sensor.i2c.magnetometer_chip), Names(kI2cMagnetometerChips)),
      I2cAddress(KEY(sensor.i2c.magnetometer_address)),
      Choice(KEY(sensor.i2c.accelerometer_chip), Names(kI2cAccelerometerChips)),
      I2cAddress(KEY(sensor.i2c.accelerometer_address)),
      Number(KEY(sensor.i2c.magnetometer_range_uT), Closed(0, 10000), " (0 = the driver's default)"),
      Number(KEY(sensor.i2c.accelerometer_range_g), Closed(0, 64), " (0 = the driver's default)"),
      Number(KEY(sensor.i2c.data_rate_hz), Closed(0, 10000), " (0 = the driver's default)"),
      // [sensor.data_ready]
      String(KEY(sensor.data_ready.gpio_chip)),
      Integer(KEY(sensor.data_ready.line), 0, 65535),
      Enum(KEY(sensor.data_ready.edge), EdgeNames()),
      Bool(KEY(sensor.data_ready.active_low)),
      Integer(KEY(sensor.data_ready.timeout_ms), 1, 60000),
      // [sensor.faults]
      Number(KEY(sensor.faults.stuck_after_s), Closed(0, 3600), " (0 = off)"),
      Integer(KEY(sensor.faults.retry_initial_ms), 1, 600000),
      Integer(KEY(sensor.faults.retry_max_ms), 1, 600000),
      // [loop]
      Number(KEY(loop.rate_hz), Closed(1, 1000)),
      // [calibration]
      Enum(KEY(calibration.mode), CalibratorModeNames()),
      // [calibration.rls]
      Number(KEY(calibration.rls.forgetting_factor), OpenClosed(0, 1)),
      Number(KEY(calibration.rls.initial_covariance), OpenClosed(0, 1e12)),
      Vector3(KEY(calibration.rls.initial_offset_uT), Closed(-kMaxOffsetUT, kMaxOffsetUT)),
      Number(KEY(calibration.rls.initial_field_uT), OpenClosed(0, 1000)),
      Number(KEY(calibration.rls.field_min_uT), OpenClosed(0, 1000)),
      Number(KEY(calibration.rls.field_max_uT), OpenClosed(0, 1000)),
      Number(KEY(calibration.rls.min_sample_spacing_uT), Closed(0, 100)),
      Number(KEY(calibration.rls.disturbance_gate_uT), OpenClosed(0, 1000)),
      Number(KEY(calibration.rls.relearn_after_s), Closed(0, 3600)),
      Number(KEY(calibration.rls.calibrated_sigma_uT), OpenClosed(0, 100)),
      Number(KEY(calibration.rls.disturbed_hold_s), Closed(0, 3600)),
      Number(KEY(calibration.rls.relearn_field_tolerance_uT), OpenClosed(0, 1000)),
      Integer(KEY(calibration.rls.relearn_min_samples), 4, 1000000, " (a sphere has 4 parameters)"),
      Bool(KEY(calibration.rls.noise_bias_compensation)),
      Number(KEY(calibration.rls.quarantine_s), Closed(0, 10)),
      // [calibration.buffered]
      Integer(KEY(calibration.buffered.buffer_size), 10, 100000),
      Number(KEY(calibration.buffered.min_sample_spacing_uT), Closed(0, 100)),
      Number(KEY(calibration.buffered.min_fill_fraction), OpenClosed(0, 1)),
      Number(KEY(calibration.buffered.field_min_uT), OpenClosed(0, 1000)),
      Number(KEY(calibration.buffered.field_max_uT), OpenClosed(0, 1000)),
      Number(KEY(calibration.buffered.disturbance_gate_uT), OpenClosed(0, 1000)),
      Number(KEY(calibration.buffered.disturbed_hold_s), Closed(0, 3600)),
      Number(KEY(calibration.buffered.initial_field_uT), OpenClosed(0, 1000)),
      // [calibration.soft_iron]: SoftIronOptions (compassd/soft_iron_estimator.h)
      Bool(KEY(calibration.soft_iron.enabled)),
      Bool(KEY(calibration.soft_iron.use_known_correction)),
      Matrix3(KEY_AS(calibration.soft_iron.correction, calibration.soft_iron.known_correction),
              Closed(-10, 10), WellConditioned),
      Number(KEY(calibration.soft_iron.min_coverage), OpenClosed(0, 1)),
      Number(KEY(calibration.soft_iron.max_shape_sigma), OpenClosed(0, 1)),
      Number(KEY(calibration.soft_iron.min_f_ratio), Closed(1, 1e6)),
      Number(KEY(calibration.soft_iron.max_condition), Closed(1, 10)),
      Integer(KEY(calibration.soft_iron.refit_interval_samples), 10, 100000),
      // [calibration.vertical_check]: VerticalFieldMonitorOptions (DaemonConfig::vertical_check)
      Switch(KEY_AS(calibration.vertical_check.enabled, vertical_check.enabled)),
      Number(KEY_AS(calibration.vertical_check.change_uT, vertical_check.change_uT),
             OpenClosed(0, 100)),
      Number(KEY_AS(calibration.vertical_check.tilt_deg, vertical_check.tilt_deg), OpenClosed(0, 10)),
      Number(KEY_AS(calibration.vertical_check.settle_s, vertical_check.settle_s), OpenClosed(0, 600)),
      // [heading]
      Number(KEY(heading.declination_deg), Closed(-180, 180), " (east positive)"),
      Number(KEY(heading.vertical_limit_deg), Closed(0, 45)),
      Number(KEY(heading.free_fall_mps2), Closed(0, 9)),
      Number(KEY(heading.accel_tolerance_mps2), OpenClosed(0, 20)),
      Number(KEY(heading.gravity_mps2), Closed(9.7, 9.9)),
      Number(KEY(heading.min_horizontal_field_uT), Closed(0, 50)),
      // [heading] true north from the World Magnetic Model: TrueNorthOptions (DaemonConfig::true_north)
      Enum(KEY_AS(heading.declination_source, true_north.declination_source),
           DeclinationSourceNames()),
      Number(KEY_AS(heading.latitude_deg, true_north.latitude_deg), Closed(-90, 90),
             " (geodetic, north positive)"),
      Number(KEY_AS(heading.longitude_deg, true_north.longitude_deg), Closed(-180, 180),
             " (east positive)"),
      Number(KEY_AS(heading.altitude_m, true_north.altitude_m), Closed(-1000, 850000),
             " (above the WGS 84 ellipsoid; the World Magnetic Model's range)"),
      String(KEY_AS(heading.date, true_north.date), EmptyOrIsoDate),
      String(KEY_AS(heading.wmm_file, true_north.wmm_file), EmptyOrAbsolutePath),
      Number(KEY_AS(heading.field_tolerance_percent, true_north.field_tolerance_percent),
             Closed(0, 90), " (0 = keep the calibrators' field_min_uT / field_max_uT)"),
      Number(KEY_AS(heading.inclination_tolerance_deg, true_north.inclination_tolerance_deg),
             Closed(0, 90), " (0 = no inclination check)"),
      // [heading.filter]: HeadingFilterOptions (DaemonConfig::heading_filter)
      Switch(KEY_AS(heading.filter.enabled, heading_filter.enabled)),
      Number(KEY_AS(heading.filter.angular_accel_dps2, heading_filter.angular_accel_dps2),
             OpenClosed(0, 100000)),
      Number(KEY_AS(heading.filter.mag_noise_uT, heading_filter.mag_noise_uT), OpenClosed(0, 100)),
      Number(KEY_AS(heading.filter.accel_noise_mps2, heading_filter.accel_noise_mps2),
             Closed(0, 20)),
      Number(KEY_AS(heading.filter.gate_sigma, heading_filter.gate_sigma), Closed(2, 100)),
      Number(KEY_AS(heading.filter.max_gap_s, heading_filter.max_gap_s), OpenClosed(0, 3600)),
      // [frames]
      Bool(KEY(frames.use_kernel_mount_matrix)),
      Matrix3(KEY(frames.mag_mount_matrix), Closed(-1, 1), Orthonormal),
      Matrix3(KEY(frames.accel_mount_matrix), Closed(-1, 1), Orthonormal),
      // [lcm]
      String(KEY(lcm.url), LcmUrl),
      String(KEY(lcm.heading_channel), LcmChannel),
      String(KEY(lcm.calibration_channel), LcmChannel),
      String(KEY(lcm.status_channel), LcmChannel),
      String(KEY(lcm.raw_channel), LcmChannel),
      Bool(KEY(lcm.raw_enabled)),
      String(KEY(lcm.command_channel), LcmChannel),
      Number(KEY(lcm.heading_rate_hz), Closed(0, 1000), " (0 = every sample)"),
      Number(KEY(lcm.calibration_rate_hz), OpenClosed(0, 100)),
      Number(KEY(lcm.status_rate_hz), OpenClosed(0, 100)),
      Enum(KEY(lcm.commands), CommandPolicyNames()),
      String(KEY(lcm.command_key_file), EmptyOrAbsolutePath),
      Number(KEY(lcm.command_window_s), Closed(1, 3600)),
      // [persistence]
      String(KEY(persistence.state_directory), EmptyOrAbsolutePath),
      Number(KEY(persistence.save_interval_s), Closed(1, 86400), " (flash wear: not below 1)"),
      Number(KEY(persistence.min_offset_change_uT), Closed(0, 100)),
      // [realtime]
      Integer(KEY(realtime.sched_fifo_priority), 0, 99, " (0 = off, 1-99 = SCHED_FIFO priority)"),
      Bool(KEY(realtime.lock_memory)),
      Integer(KEY(realtime.cpu_affinity), -1, 1023, " (-1 = no pinning)"),
      // [log]
      Enum(KEY(log.level), LogLevelNames()),
      Number(KEY(log.cpu_cost_interval_s), Closed(0, 86400), " (0 = never)"),
  };
  return schema;
}

#undef KEY
#undef KEY_AS

namespace {

// Rule "low <= high" (strict: low < high) between two keys, phrased for
// whichever of the two the message is about.
template <typename T>
std::string CheckOrder(std::string_view key, std::string_view low_key, T low,
                       std::string_view high_key, T high, bool strict) {
  if (strict ? low < high : low <= high) return "";
  const auto show = [](T v) {
    if constexpr (std::is_floating_point_v<T>) {
      return FormatDouble(v);
    } else {
      return std::to_string(v);
    }
  };
  if (key == high_key) {
    return std::string(strict ? "must be greater than " : "must be at least ") +
           std::string(low_key) + " (" + show(low) + "), got " + show(high);
  }
  return std::string(strict ? "must be less than " : "must not exceed ") + std::string(high_key) +
         " (" + show(high) + "), got " + show(low);
}

std::string CheckDistinctChannels(const LcmConfig& lcm) {
  const std::pair<std::string_view, const std::string*> channels[] = {
      {"heading_channel", &lcm.heading_channel},
      {"calibration_channel", &lcm.calibration_channel},
      {"status_channel", &lcm.status_channel},
      {"raw_channel", &lcm.raw_channel},
      {"command_channel", &lcm.command_channel}};
  for (size_t i = 0; i < std::size(channels); ++i) {
    for (size_t j = i + 1; j < std::size(channels); ++j) {
      if (*channels[i].second == *channels[j].second) {
        return "the channels must differ (each carries its own message type), but lcm." +
               std::string(channels[i].first) + " and lcm." + std::string(channels[j].first) +
               " are both " + QuoteString(*channels[i].second);
      }
    }
  }
  return "";
}

// initial_field_uT within [field_min_uT, field_max_uT] of one calibrator table.
template <typename Options>
std::string CheckInitialField(const Options& o, std::string_view table, std::string_view key) {
  const std::string t(table);
  if (key == t + ".field_min_uT") {
    return CheckOrder(key, key, o.field_min_uT, t + ".initial_field_uT", o.initial_field_uT, false);
  }
  if (key == t + ".field_max_uT") {
    return CheckOrder(key, t + ".initial_field_uT", o.initial_field_uT, key, o.field_max_uT, false);
  }
  if (o.initial_field_uT >= o.field_min_uT && o.initial_field_uT <= o.field_max_uT) return "";
  return "must lie in the plausible range [" + t + ".field_min_uT, " + t + ".field_max_uT] = [" +
         FormatDouble(o.field_min_uT) + ", " + FormatDouble(o.field_max_uT) + "], got " +
         FormatDouble(o.initial_field_uT);
}

}  // namespace

const std::vector<CrossCheck>& CrossChecks() {
  static const std::vector<CrossCheck> checks = {
      {{"sensor.replay.file", "sensor.source"},
       [](const DaemonConfig& c, std::string_view) -> std::string {
         if (c.sensor.source == SensorSourceKind::kReplay && c.sensor.replay.file.empty()) {
           return "must name the CSV recording to replay when sensor.source = \"replay\"";
         }
         return "";
       }},
      {{"sensor.iio.watermark", "sensor.iio.buffer_length"},
       [](const DaemonConfig& c, std::string_view key) {
         return CheckOrder(key, "sensor.iio.watermark", c.sensor.iio.watermark,
                           "sensor.iio.buffer_length", c.sensor.iio.buffer_length, false);
       }},
      {{"sensor.faults.retry_max_ms", "sensor.faults.retry_initial_ms"},
       [](const DaemonConfig& c, std::string_view key) {
         return CheckOrder(key, "sensor.faults.retry_initial_ms", c.sensor.faults.retry_initial_ms,
                           "sensor.faults.retry_max_ms", c.sensor.faults.retry_max_ms, false);
       }},
      {{"calibration.rls.field_max_uT", "calibration.rls.field_min_uT"},
       [](const DaemonConfig& c, std::string_view key) {
         return CheckOrder(key, "calibration.rls.field_min_uT", c.calibration.rls.field_min_uT,
                           "calibration.rls.field_max_uT", c.calibration.rls.field_max_uT, true);
       }},
      {{"calibration.rls.initial_field_uT", "calibration.rls.field_min_uT",
        "calibration.rls.field_max_uT"},
       [](const DaemonConfig& c, std::string_view key) {
         return CheckInitialField(c.calibration.rls, "calibration.rls", key);
       }},
      {{"calibration.buffered.field_max_uT", "calibration.buffered.field_min_uT"},
       [](const DaemonConfig& c, std::string_view key) {
         return CheckOrder(key, "calibration.buffered.field_min_uT",
                           c.calibration.buffered.field_min_uT,
                           "calibration.buffered.field_max_uT",
                           c.calibration.buffered.field_max_uT, true);
       }},
      {{"calibration.buffered.initial_field_uT", "calibration.buffered.field_min_uT",
        "calibration.buffered.field_max_uT"},
       [](const DaemonConfig& c, std::string_view key) {
         return CheckInitialField(c.calibration.buffered, "calibration.buffered", key);
       }},
      {{"lcm.heading_channel", "lcm.calibration_channel", "lcm.status_channel", "lcm.raw_channel",
        "lcm.command_channel"},
       [](const DaemonConfig& c, std::string_view) { return CheckDistinctChannels(c.lcm); }},
      // Commands must never be accepted unauthenticated from the network:
      // "local" needs a transport whose datagrams' origin the kernel filter
      // can tell (udpm://), that cannot leave the process (memq://) or that
      // is a file on this host (file://).
      {{"lcm.commands", "lcm.url"},
       [](const DaemonConfig& c, std::string_view) -> std::string {
         if (c.lcm.commands != CommandPolicy::kLocal) return "";
         const std::string_view url = c.lcm.url;
         if (url.starts_with("udpm://") || url.starts_with("memq://") ||
             url.starts_with("file://")) {
           return "";  // file://: a log on this host
         }
         return "\"local\" cannot be enforced with lcm.url = " + QuoteString(url) +
                ": only udpm:// (a kernel filter keeps other hosts' datagrams out), memq:// and "
                "file:// can tell this host's commands from the network's, so unauthenticated "
                "commands could come from anyone who reaches it; set lcm.commands = "
                "\"authenticated\" (signed commands only) or \"off\"";
       }},
      // A signed command carries the daemon's clock from a status_t: the
      // window must cover a status period and the way back.
      {{"lcm.command_window_s", "lcm.status_rate_hz", "lcm.commands"},
       [](const DaemonConfig& c, std::string_view) -> std::string {
         if (c.lcm.commands != CommandPolicy::kAuthenticated) return "";
         const double minimum_s = 2.0 / c.lcm.status_rate_hz;
         if (c.lcm.command_window_s >= minimum_s) return "";
         return "must be at least two status periods (2 / lcm.status_rate_hz = " +
                FormatDouble(minimum_s) + " s) with lcm.commands = \"authenticated\": a "
                "signed command carries the time of the last status_t its sender heard, got " +
                FormatDouble(c.lcm.command_window_s);
       }},
  };
  return checks;
}

}  // namespace config_internal
}  // namespace compassd
