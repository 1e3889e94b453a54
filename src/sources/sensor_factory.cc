#include "sources/sensor_factory.h"

#include "sources/replay_source.h"
#include "sources/sim_source.h"

namespace compassd {

std::unique_ptr<SensorSource> MakeSensorSource(const SensorConfig& config, std::string* error) {
  switch (config.source) {
    case SensorSourceKind::kSim:
      return std::make_unique<SimSource>(config.sim);
    case SensorSourceKind::kReplay:
      return std::make_unique<ReplaySource>(config.replay);
    case SensorSourceKind::kIio:
      *error = "[sensor] source = \"iio\": this compassd was built without the hardware module "
               "(configure with COMPASSD_MODULES including \"hardware\")";
      return nullptr;
    case SensorSourceKind::kI2c:
      *error = "[sensor] source = \"i2c\": this compassd was built without the hardware module "
               "(configure with COMPASSD_MODULES including \"hardware\")";
      return nullptr;
  }
  *error = "[sensor] source: unknown kind";
  return nullptr;
}

}  // namespace compassd
