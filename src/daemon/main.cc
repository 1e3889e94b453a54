// compassd — the executable: command line, config loading, then Daemon::Run.
//
//   compassd [--config FILE] [--check-config FILE] [--foreground] [--watch] [--version]
//            [--help]
//
// Exit status: 0 on a clean stop (SIGTERM/SIGINT, end of a replay) or a
// valid --check-config; 1 on a configuration or start-up error; 2 on a
// command-line error.
#include <cstdio>
#include <cstring>
#include <string>

#include "config/config_loader.h"
#include "daemon/daemon.h"
#include "daemon/log.h"

#ifndef COMPASSD_VERSION_STRING
#define COMPASSD_VERSION_STRING "unknown"
#endif
#ifndef COMPASSD_DEFAULT_CONFIG
#define COMPASSD_DEFAULT_CONFIG "/etc/compassd/compassd.toml"
#endif

namespace {

void PrintUsage(std::FILE* out) {
  std::fprintf(out,
               "Usage: compassd [--config FILE] [--check-config FILE] [--foreground] [--watch]\n"
               "                [--version] [--help]\n"
               "\n"
               "Compass daemon: reads a magnetometer and accelerometer, removes the hard-iron\n"
               "offset with a recursive least-squares calibrator and publishes the heading\n"
               "over LCM.\n"
               "\n"
               "  --config FILE        configuration file (default " COMPASSD_DEFAULT_CONFIG ")\n"
               "  --check-config FILE  validate FILE, print its errors, exit 0 (valid) or 1\n"
               "  --foreground         log as \"compassd: level: message\" even under systemd\n"
               "                       (compassd never forks; systemd runs it as Type=notify)\n"
               "  --watch              also print the live heading to stdout, about twice a\n"
               "                       second (heading, pitch, roll, |field|, calibration\n"
               "                       state, offset, confidence); implies --foreground.\n"
               "                       Try: compassd --config config/compassd.toml --watch\n"
               "  --version            print the version and exit\n"
               "  --help               print this help and exit\n"
               "\n"
               "Signals: SIGTERM/SIGINT save the calibration and exit; SIGHUP reloads FILE.\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path = COMPASSD_DEFAULT_CONFIG;
  std::string check_path;
  bool check = false;
  bool foreground = false;
  bool watch = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const char* name) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "compassd: %s needs a FILE argument (see --help)\n", name);
        return nullptr;
      }
      return argv[++i];
    };
    if (arg == "--config") {
      const char* v = value("--config");
      if (v == nullptr) return 2;
      config_path = v;
    } else if (arg.rfind("--config=", 0) == 0) {
      config_path = arg.substr(9);
    } else if (arg == "--check-config") {
      const char* v = value("--check-config");
      if (v == nullptr) return 2;
      check_path = v;
      check = true;
    } else if (arg.rfind("--check-config=", 0) == 0) {
      check_path = arg.substr(15);
      check = true;
    } else if (arg == "--foreground" || arg == "-f") {
      foreground = true;
    } else if (arg == "--watch" || arg == "-w") {
      watch = true;
      foreground = true;
    } else if (arg == "--version") {
      std::printf("compassd %s\n", COMPASSD_VERSION_STRING);
      return 0;
    } else if (arg == "--help" || arg == "-h") {
      PrintUsage(stdout);
      return 0;
    } else {
      std::fprintf(stderr, "compassd: unknown option \"%s\" (see --help)\n", arg.c_str());
      return 2;
    }
  }

  compassd::DaemonConfig config;
  std::string error;
  if (check) {
    if (!compassd::LoadConfigFile(check_path, &config, &error)) {
      std::fprintf(stderr, "%s\n", error.c_str());
      std::fprintf(stderr, "compassd: %s: configuration is invalid\n", check_path.c_str());
      return 1;
    }
    std::printf("%s: configuration is valid\n", check_path.c_str());
    return 0;
  }

  compassd::InitLog(foreground);
  if (!compassd::LoadConfigFile(config_path, &config, &error)) {
    compassd::LogError("cannot start: " + config_path + " is invalid:");
    std::size_t pos = 0;
    while (pos < error.size()) {
      const std::size_t nl = error.find('\n', pos);
      const std::string line = error.substr(pos, nl == std::string::npos ? nl : nl - pos);
      if (!line.empty()) compassd::LogError("  " + line);
      if (nl == std::string::npos) break;
      pos = nl + 1;
    }
    compassd::LogError("(check it with: compassd --check-config " + config_path + ")");
    return 1;
  }
  compassd::LogInfo(std::string("compassd ") + COMPASSD_VERSION_STRING + " starting with " +
                    config_path);
  compassd::Daemon daemon(config_path, config);
  daemon.set_watch(watch);
  return daemon.Run();
}
