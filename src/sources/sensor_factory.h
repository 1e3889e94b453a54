// compassd — builds the SensorSource that [sensor] source selects.
//
// Runs outside the realtime loop (start-up, reload). Returns nullptr with a
// message in *error when the source cannot be built (unknown kind, a
// hardware source not compiled in). The source is not opened yet: the
// caller calls Open() and reports its error.
#ifndef COMPASSD_SOURCES_SENSOR_FACTORY_H_
#define COMPASSD_SOURCES_SENSOR_FACTORY_H_

#include <memory>
#include <string>

#include "config/config.h"
#include "sources/sensor_source.h"

namespace compassd {

std::unique_ptr<SensorSource> MakeSensorSource(const SensorConfig& config, std::string* error);

}  // namespace compassd

#endif  // COMPASSD_SOURCES_SENSOR_FACTORY_H_
