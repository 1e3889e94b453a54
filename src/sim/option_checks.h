// compassd — range checks shared by the Validate() functions of compassd_sim
// (internal). Messages read "key: must be in [lo, hi], got value".
#ifndef COMPASSD_SIM_OPTION_CHECKS_H_
#define COMPASSD_SIM_OPTION_CHECKS_H_

#include <cmath>
#include <sstream>
#include <string>
#include <string_view>

namespace compassd::sim_internal {

// True if value is finite and in [lo, hi] (or (lo, hi] with lo_open);
// otherwise false with the message in *error.
inline bool InRange(std::string_view key, double value, double lo, double hi,
                    std::string* error, bool lo_open = false) {
  const bool ok = std::isfinite(value) && (lo_open ? value > lo : value >= lo) && value <= hi;
  if (!ok && error != nullptr) {
    std::ostringstream message;
    message << key << ": must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "], got "
            << value;
    *error = message.str();
  }
  return ok;
}

}  // namespace compassd::sim_internal

#endif  // COMPASSD_SIM_OPTION_CHECKS_H_
