// compassd tests — a fake IIO sysfs tree in a temporary directory.
//
// Layouts mirror what the Linux 6.1 drivers expose (attribute names derived
// from their iio_chan_spec: info_mask_separate → in_magn_x_scale,
// info_mask_shared_by_type → in_magn_scale, IIO_SHARED_BY_DIR mount matrix →
// in_mount_matrix, IIO_SHARED_BY_ALL → mount_matrix, scan types from
// .scan_type). Values are what the drivers print (IIO_VAL_INT_PLUS_MICRO /
// _NANO formatting). The tree is a plain tmpfs directory: the tests exercise
// the exact file names, formats and the source's behaviour on them; the
// kernel-side semantics (ENODEV from an unbound attribute) are exercised by
// the QEMU kernel tests.
#ifndef COMPASSD_TEST_HARDWARE_IIO_FAKE_SYSFS_H_
#define COMPASSD_TEST_HARDWARE_IIO_FAKE_SYSFS_H_

#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace compassd::testing {

struct FakeScanChannel {
  std::string base;  // "in_magn_x"
  std::string type;  // "be:s16/16>>0"
  int index;
};

class FakeIioTree {
 public:
  // The tree lives in memory (/dev/shm, tmpfs) when available, like sysfs,
  // else in $TMPDIR or /tmp.
  FakeIioTree() {
    std::string base = "/tmp";
    if (const char* tmpdir = std::getenv("TMPDIR"); tmpdir != nullptr && *tmpdir != 0) base = tmpdir;
    if (::access("/dev/shm", W_OK) == 0) base = "/dev/shm";
    std::string pattern = base + "/compassd-iio-XXXXXX";
    const char* dir = ::mkdtemp(pattern.data());
    if (dir == nullptr) throw std::runtime_error("mkdtemp failed");
    root_ = dir;
    std::filesystem::create_directories(sysfs());
    std::filesystem::create_directories(dev());
    std::filesystem::create_directories(configfs());
  }
  ~FakeIioTree() {
    std::error_code ignored;
    std::filesystem::remove_all(root_, ignored);
  }
  FakeIioTree(const FakeIioTree&) = delete;
  FakeIioTree& operator=(const FakeIioTree&) = delete;

  std::string sysfs() const { return root_ + "/sys/bus/iio/devices"; }
  std::string dev() const { return root_ + "/dev"; }
  std::string configfs() const { return root_ + "/config"; }
  std::string device_dir(int index) const {
    return sysfs() + "/iio:device" + std::to_string(index);
  }

  void Write(const std::string& path, const std::string& content) const {
    std::filesystem::create_directories(std::filesystem::path(path).parent_path());
    std::ofstream out(path, std::ios::trunc);
    out << content;
    if (!out) throw std::runtime_error("cannot write " + path);
  }
  std::string Read(const std::string& path) const {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  }
  void SetAttr(int index, const std::string& name, const std::string& value) const {
    Write(device_dir(index) + "/" + name, value + "\n");
  }
  std::string Attr(int index, const std::string& name) const {
    return Read(device_dir(index) + "/" + name);
  }
  // Where the device really lives, as on real sysfs, where
  // bus/iio/devices/iio:deviceN is a symlink into /sys/devices/<parent>/:
  // the parent (here a fake I²C client named after the chip) is the same
  // after a re-bind, whatever N the device gets.
  std::string physical_parent(const std::string& name) const {
    return root_ + "/sys/devices/i2c-1/1-" + name;
  }
  // Unbinding removes both the device directory and its symlink.
  void RemoveDevice(int index) const {
    const std::string link = device_dir(index);
    std::error_code ignored;
    const std::filesystem::path target = std::filesystem::canonical(link, ignored);
    if (!target.empty()) std::filesystem::remove_all(target);
    std::filesystem::remove(link, ignored);
  }

  // A bare device: name (+ label), raw channels of `type` with `raw` values.
  void AddDevice(int index, const std::string& name, const std::string& label = "") const {
    const std::string physical =
        physical_parent(name) + "/iio:device" + std::to_string(index);
    std::filesystem::create_directories(physical);
    if (!std::filesystem::is_symlink(device_dir(index))) {  // re-adding rewrites the values
      std::filesystem::create_directory_symlink(physical, device_dir(index));
    }
    SetAttr(index, "name", name);
    if (!label.empty()) SetAttr(index, "label", label);
    SetAttr(index, "dev", "250:" + std::to_string(index));
  }
  void AddRaw(int index, const std::string& type, int x, int y, int z) const {
    SetAttr(index, "in_" + type + "_x_raw", std::to_string(x));
    SetAttr(index, "in_" + type + "_y_raw", std::to_string(y));
    SetAttr(index, "in_" + type + "_z_raw", std::to_string(z));
  }
  // scan_elements + buffer + trigger directories of a triggered buffer.
  void AddBuffer(int index, const std::vector<FakeScanChannel>& channels,
                 bool with_trigger = true) const {
    const std::string scan = device_dir(index) + "/scan_elements/";
    for (const FakeScanChannel& c : channels) {
      Write(scan + c.base + "_en", "0\n");
      Write(scan + c.base + "_index", std::to_string(c.index) + "\n");
      Write(scan + c.base + "_type", c.type + "\n");
    }
    Write(device_dir(index) + "/buffer/enable", "0\n");
    Write(device_dir(index) + "/buffer/length", "2\n");
    Write(device_dir(index) + "/buffer/watermark", "1\n");
    Write(device_dir(index) + "/buffer/data_available", "0\n");
    Write(device_dir(index) + "/current_timestamp_clock", "realtime\n");
    if (with_trigger) Write(device_dir(index) + "/trigger/current_trigger", "\n");
  }
  void AddTrigger(int trigger_index, const std::string& name, bool with_frequency) const {
    const std::string dir = sysfs() + "/trigger" + std::to_string(trigger_index);
    Write(dir + "/name", name + "\n");
    if (with_frequency) Write(dir + "/sampling_frequency", "100\n");
  }
  // /dev/iio:deviceN as a FIFO standing in for the character device.
  std::string AddCharDeviceFifo(int index) const {
    const std::string path = dev() + "/iio:device" + std::to_string(index);
    if (::mkfifo(path.c_str(), 0600) != 0) throw std::runtime_error("mkfifo " + path);
    return path;
  }

  // ---- realistic devices (Linux 6.1 drivers) -------------------------------

  // drivers/iio/magnetometer/hmc5843_core.c, hmc5883l variant: shared scale
  // and sampling frequency (by type), IIO_SHARED_BY_DIR mount matrix, BE
  // s16 scans, no trigger of its own (needs an hrtimer/sysfs trigger). The
  // scale is what the driver prints (10^7/gain nano, 100× smaller than the
  // data sheet's 1/gain G; IioSource corrects it).
  void AddHmc5883l(int index, int x = 100, int y = -200, int z = 300) const {
    AddDevice(index, "hmc5883l");
    AddRaw(index, "magn", x, y, z);
    SetAttr(index, "in_magn_scale", "0.000009174");
    SetAttr(index, "in_magn_sampling_frequency", "15.000000");
    SetAttr(index, "sampling_frequency_available", "0.75 1.5 3 7.5 15 30 75");
    SetAttr(index, "scale_available",
            "0.000007299 0.000009174 0.000012195 0.000015152 0.000022727 0.000025641 "
            "0.000030303 0.000043478");
    SetAttr(index, "in_mount_matrix", "1, 0, 0; 0, 1, 0; 0, 0, 1");
    AddBuffer(index, {{"in_magn_x", "be:s16/16>>0", 0},
                      {"in_magn_y", "be:s16/16>>0", 1},
                      {"in_magn_z", "be:s16/16>>0", 2},
                      {"in_timestamp", "le:s64/64>>0", 3}});
  }
  // drivers/iio/magnetometer/ak8975.c: per-axis scale (IIO_VAL_INT_PLUS_MICRO
  // from the fuse ROM sensitivity), no sampling_frequency, CPU-endian s16.
  void AddAk8975(int index) const {
    AddDevice(index, "ak8975");
    AddRaw(index, "magn", 10, 20, 30);
    SetAttr(index, "in_magn_x_scale", "0.003000");
    SetAttr(index, "in_magn_y_scale", "0.002900");
    SetAttr(index, "in_magn_z_scale", "0.003100");
    SetAttr(index, "in_mount_matrix", "1, 0, 0; 0, 1, 0; 0, 0, 1");
    AddBuffer(index, {{"in_magn_x", "le:s16/16>>0", 0},
                      {"in_magn_y", "le:s16/16>>0", 1},
                      {"in_magn_z", "le:s16/16>>0", 2},
                      {"in_timestamp", "le:s64/64>>0", 3}});
  }
  // drivers/iio/magnetometer/mag3110.c: shared scale + frequency, a temp
  // channel in the scan (be:s8/8), calibbias per axis.
  void AddMag3110(int index) const {
    AddDevice(index, "mag3110");
    AddRaw(index, "magn", 1, 2, 3);
    SetAttr(index, "in_magn_scale", "0.001000");
    SetAttr(index, "in_magn_sampling_frequency", "80.000000");
    SetAttr(index, "sampling_frequency_available",
            "80.000000 40.000000 20.000000 10.000000 5.000000 2.500000 1.250000 0.630000");
    for (const char* axis : {"x", "y", "z"}) SetAttr(index, std::string("in_magn_") + axis + "_calibbias", "0");
    SetAttr(index, "in_temp_raw", "25");
    AddBuffer(index, {{"in_magn_x", "be:s16/16>>0", 0},
                      {"in_magn_y", "be:s16/16>>0", 1},
                      {"in_magn_z", "be:s16/16>>0", 2},
                      {"in_temp", "be:s8/8>>0", 3},
                      {"in_timestamp", "le:s64/64>>0", 4}});
  }
  // drivers/iio/magnetometer/bmc150_magn.c: LE s32 compensated values, its
  // own data-ready trigger "bmc150_magn-dev<N>".
  void AddBmc150Magn(int index, int trigger_index) const {
    AddDevice(index, "bmc150_magn");
    AddRaw(index, "magn", 1000, 2000, -3000);
    SetAttr(index, "in_magn_scale", "0.000625");  // 1/16 µT per LSB, in Gauss
    SetAttr(index, "in_magn_sampling_frequency", "10");
    SetAttr(index, "sampling_frequency_available", "2 6 8 10 15 20 25 30");
    SetAttr(index, "in_magn_oversampling_ratio", "1");
    SetAttr(index, "in_mount_matrix", "1, 0, 0; 0, 1, 0; 0, 0, 1");
    AddBuffer(index, {{"in_magn_x", "le:s32/32>>0", 0},
                      {"in_magn_y", "le:s32/32>>0", 1},
                      {"in_magn_z", "le:s32/32>>0", 2},
                      {"in_timestamp", "le:s64/64>>0", 3}});
    AddTrigger(trigger_index, "bmc150_magn-dev" + std::to_string(index), false);
  }
  // drivers/iio/magnetometer/st_magn_core.c (LIS3MDL): per-axis scale,
  // sampling_frequency shared by all, IIO_SHARED_BY_ALL mount_matrix.
  void AddLis3mdl(int index) const {
    AddDevice(index, "lis3mdl");
    AddRaw(index, "magn", 100, 200, 300);
    for (const char* axis : {"x", "y", "z"}) SetAttr(index, std::string("in_magn_") + axis + "_scale", "0.000146");
    SetAttr(index, "in_magn_scale_available", "0.000146 0.000292 0.000438 0.000584");
    SetAttr(index, "sampling_frequency", "10");
    SetAttr(index, "sampling_frequency_available", "1 2 3 5 10 20 40 80");
    SetAttr(index, "mount_matrix", "1, 0, 0; 0, 1, 0; 0, 0, 1");
    AddBuffer(index, {{"in_magn_x", "le:s16/16>>0", 0},
                      {"in_magn_y", "le:s16/16>>0", 1},
                      {"in_magn_z", "le:s16/16>>0", 2},
                      {"in_timestamp", "le:s64/64>>0", 3}});
  }
  // drivers/iio/accel/mxc4005.c: 12-bit values left-justified in BE 16-bit
  // words (be:s12/16>>4), shared scale, own trigger "mxc4005-dev<N>".
  void AddMxc4005(int index, int x = 0, int y = 0, int z = 512, int trigger_index = -1) const {
    AddDevice(index, "mxc4005");
    AddRaw(index, "accel", x, y, z);
    SetAttr(index, "in_accel_scale", "0.019164");
    SetAttr(index, "in_accel_scale_available", "0.009582 0.019164 0.038329");
    AddBuffer(index, {{"in_accel_x", "be:s12/16>>4", 0},
                      {"in_accel_y", "be:s12/16>>4", 1},
                      {"in_accel_z", "be:s12/16>>4", 2},
                      {"in_timestamp", "le:s64/64>>0", 3}});
    if (trigger_index >= 0) AddTrigger(trigger_index, "mxc4005-dev" + std::to_string(index), false);
  }
  // A combo device (accelerometer + magnetometer in one iio:device, like
  // FXOS8700 or an LSM303 built as one device): per-type scale, matrices
  // and sampling frequencies.
  void AddCombo(int index, const std::string& name = "fxos8700") const {
    AddDevice(index, name);
    AddRaw(index, "accel", 0, 0, 4096);
    AddRaw(index, "magn", 50, 60, 70);
    SetAttr(index, "in_accel_scale", "0.002394");
    SetAttr(index, "in_magn_scale", "0.001000");
    SetAttr(index, "in_accel_sampling_frequency", "100");
    SetAttr(index, "in_magn_sampling_frequency", "100");
    SetAttr(index, "in_accel_sampling_frequency_available", "12.5 25 50 100 200 400");
    SetAttr(index, "in_magn_sampling_frequency_available", "12.5 25 50 100 200 400");
    AddBuffer(index, {{"in_accel_x", "le:s16/16>>0", 0},
                      {"in_accel_y", "le:s16/16>>0", 1},
                      {"in_accel_z", "le:s16/16>>0", 2},
                      {"in_magn_x", "le:s16/16>>0", 3},
                      {"in_magn_y", "le:s16/16>>0", 4},
                      {"in_magn_z", "le:s16/16>>0", 5},
                      {"in_timestamp", "le:s64/64>>0", 6}});
  }

 private:
  std::string root_;
};

}  // namespace compassd::testing

#endif  // COMPASSD_TEST_HARDWARE_IIO_FAKE_SYSFS_H_
