// vm_i2c_player — plays gen_motion.py's register steps into i2c-stub chips
// inside the test VM, one process for a whole motion (under TCG, forking
// i2cset twice per step costs ~0.5 s per step on a loaded host; this costs
// a few ms).
//
//   vm_i2c_player --bus N --mag ADDR:REG --accel ADDR:REG [--pause-ms MS]
//                 [--pulse PATH] [--phase PREFIX] FILE
//
// FILE lines: "<phase> <truth_heading_deg> <6 mag bytes> <6 accel bytes>"
// ('#' lines are skipped). Only lines whose phase starts with PREFIX (all
// when absent) are played. Each step is two SMBus I2C-block writes (the
// transfer i2c-stub serves), then, with --pulse, "pull-up" and "pull-down"
// written to PATH (a gpio-sim line's sysfs pull attribute: one rising edge
// per step, the data-ready pulse), then a pause. Prints
// "played N steps in T ms, last truth H" and exits 0; any failure names the
// step and errno and exits 1.
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace {

struct Target {
  unsigned address = 0;
  unsigned reg = 0;
};

bool ParseTarget(const char* text, Target* target) {
  char* end = nullptr;
  target->address = static_cast<unsigned>(std::strtoul(text, &end, 0));
  if (end == nullptr || *end != ':') return false;
  target->reg = static_cast<unsigned>(std::strtoul(end + 1, &end, 0));
  return *end == '\0' && target->address < 0x80 && target->reg < 0x100;
}

bool BlockWrite(int fd, const Target& target, const unsigned char* bytes, int count) {
  if (::ioctl(fd, I2C_SLAVE_FORCE, static_cast<unsigned long>(target.address)) < 0) return false;
  i2c_smbus_data data{};
  data.block[0] = static_cast<unsigned char>(count);
  std::memcpy(&data.block[1], bytes, static_cast<size_t>(count));
  i2c_smbus_ioctl_data args{};
  args.read_write = I2C_SMBUS_WRITE;
  args.command = static_cast<unsigned char>(target.reg);
  args.size = I2C_SMBUS_I2C_BLOCK_DATA;
  args.data = &data;
  return ::ioctl(fd, I2C_SMBUS, &args) >= 0;
}

bool WriteText(const std::string& path, const char* text) {
  const int fd = ::open(path.c_str(), O_WRONLY);
  if (fd < 0) return false;
  const auto length = static_cast<ssize_t>(std::strlen(text));
  const bool ok = ::write(fd, text, static_cast<size_t>(length)) == length;
  ::close(fd);
  return ok;
}

int Usage() {
  std::fprintf(stderr,
               "usage: vm_i2c_player --bus N --mag ADDR:REG --accel ADDR:REG [--pause-ms MS] "
               "[--pulse PATH] [--phase PREFIX] FILE\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  int bus = -1;
  Target mag, accel;
  bool have_mag = false, have_accel = false;
  int pause_ms = 50;
  std::string pulse_path, phase_prefix, file;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--bus" && has_value) {
      bus = std::atoi(argv[++i]);
    } else if (arg == "--mag" && has_value) {
      have_mag = ParseTarget(argv[++i], &mag);
    } else if (arg == "--accel" && has_value) {
      have_accel = ParseTarget(argv[++i], &accel);
    } else if (arg == "--pause-ms" && has_value) {
      pause_ms = std::atoi(argv[++i]);
    } else if (arg == "--pulse" && has_value) {
      pulse_path = argv[++i];
    } else if (arg == "--phase" && has_value) {
      phase_prefix = argv[++i];
    } else if (!arg.empty() && arg[0] != '-' && file.empty()) {
      file = arg;
    } else {
      return Usage();
    }
  }
  if (bus < 0 || !have_mag || !have_accel || file.empty() || pause_ms < 0) return Usage();

  const std::string device = "/dev/i2c-" + std::to_string(bus);
  const int fd = ::open(device.c_str(), O_RDWR);
  if (fd < 0) {
    std::fprintf(stderr, "vm_i2c_player: %s: %s\n", device.c_str(), std::strerror(errno));
    return 1;
  }
  std::ifstream in(file);
  if (!in) {
    std::fprintf(stderr, "vm_i2c_player: cannot read %s\n", file.c_str());
    return 1;
  }
  const auto start = std::chrono::steady_clock::now();
  std::string line, last_truth = "none";
  int steps = 0, line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string phase, truth;
    fields >> phase >> truth;
    if (phase.rfind(phase_prefix, 0) != 0) continue;
    unsigned char bytes[12];
    for (unsigned char& b : bytes) {
      std::string token;
      fields >> token;
      char* end = nullptr;
      const unsigned long value = std::strtoul(token.c_str(), &end, 0);
      if (token.empty() || *end != '\0' || value > 0xff) {
        std::fprintf(stderr, "vm_i2c_player: %s:%d: expected 12 register bytes\n", file.c_str(),
                     line_number);
        return 1;
      }
      b = static_cast<unsigned char>(value);
    }
    if (!BlockWrite(fd, mag, bytes, 6) || !BlockWrite(fd, accel, bytes + 6, 6)) {
      std::fprintf(stderr, "vm_i2c_player: %s:%d: I2C block write on %s failed: %s\n",
                   file.c_str(), line_number, device.c_str(), std::strerror(errno));
      return 1;
    }
    if (!pulse_path.empty() &&
        (!WriteText(pulse_path, "pull-up") || !WriteText(pulse_path, "pull-down"))) {
      std::fprintf(stderr, "vm_i2c_player: %s: %s\n", pulse_path.c_str(), std::strerror(errno));
      return 1;
    }
    ++steps;
    last_truth = truth;
    std::this_thread::sleep_for(std::chrono::milliseconds(pause_ms));
  }
  const auto elapsed_ms = std::chrono::duration_cast<std::chrono::milliseconds>(
                              std::chrono::steady_clock::now() - start)
                              .count();
  std::printf("played %d steps in %lld ms, last truth %s\n", steps,
              static_cast<long long>(elapsed_ms), last_truth.c_str());
  ::close(fd);
  return 0;
}
