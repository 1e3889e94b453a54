// compassd — replay format helpers (see io/replay_format.h).
#include "io/replay_format.h"

namespace compassd {

int ReplayRecording::ExtraColumnIndex(std::string_view column_name) const {
  for (size_t i = 0; i < extra_columns.size(); ++i) {
    if (extra_columns[i] == column_name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace compassd
