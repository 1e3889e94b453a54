#include "sources/sensor_factory.h"

#include "sources/replay_source.h"
#include "sources/sim_source.h"

#ifdef COMPASSD_HAVE_HARDWARE
#include "hardware/hardware_config.h"
#include "hardware/iio_config.h"
#endif

namespace compassd {

std::unique_ptr<SensorSource> MakeSensorSource(const SensorConfig& config, std::string* error) {
  return MakeSensorSource(config, FramesConfig{}, error);
}

std::unique_ptr<SensorSource> MakeSensorSource(const SensorConfig& config,
                                               const FramesConfig& frames, std::string* error,
                                               std::function<void(const std::string&)> log) {
  switch (config.source) {
    case SensorSourceKind::kSim:
      return std::make_unique<SimSource>(config.sim);
    case SensorSourceKind::kReplay:
      return std::make_unique<ReplaySource>(config.replay);
#ifdef COMPASSD_HAVE_HARDWARE
    case SensorSourceKind::kIio: {
      auto source = MakeIioSensorSource(config, frames.use_kernel_mount_matrix, error, log);
      if (!source) return nullptr;
      return AttachDataReadyLine(std::move(source), config.data_ready, error);
    }
    case SensorSourceKind::kI2c:
      return MakeI2cSensorSource(config, error);
#else
    case SensorSourceKind::kIio:
    case SensorSourceKind::kI2c:
      (void)frames;
      (void)log;
      *error = std::string("[sensor] source = \"") +
               (config.source == SensorSourceKind::kIio ? "iio" : "i2c") +
               "\": this compassd was built without the hardware module (configure with "
               "COMPASSD_MODULES including \"hardware\")";
      return nullptr;
#endif
  }
  *error = "[sensor] source: unknown kind";
  return nullptr;
}

}  // namespace compassd
