// compassd — IioBufferSession: one IIO device in buffered mode, set up in
// Open() and torn down by Close() / the destructor (RAII).
//
// Set-up order (each step names its file in the error when it fails):
//   1. buffer/enable must read 0 (see ReclaimStaleIioBuffer), then every
//      scan_elements/*_en is
//      written: 1 for the wanted channels and in_timestamp_en, 0 for all
//      others, so the scan layout is exactly ours;
//   2. current_timestamp_clock := monotonic (the kernel stamps scans with
//      CLOCK_MONOTONIC, the daemon's clock); when the file is absent (kernel
//      < 4.10) or there is no timestamp channel, Read() stamps with
//      CLOCK_MONOTONIC itself and a note says so;
//   3. trigger/current_trigger := the chosen trigger:
//        ""             the device's own ("<name>-dev<N>" or any trigger
//                       named "<name>-…<N>"); a trigger already set is kept;
//        "hrtimer:NAME" created as configfs <configfs>/iio/triggers/hrtimer/NAME
//                       (removed again on Close if compassd created it), its
//                       sampling_frequency set to the wanted rate;
//        "NAME"         an existing trigger (e.g. a sysfs trigger
//                       "sysfstrig0"), its sampling_frequency set when it
//                       has one;
//      devices without a trigger directory (hardware FIFOs) skip this;
//   4. buffer/length, buffer/watermark (when present), buffer/enable := 1;
//   5. /dev/iio:deviceN opened O_RDONLY|O_NONBLOCK: fd() is the descriptor
//      the daemon poll()s (POLLIN when ≥ watermark scans are queued).
// Teardown: buffer/enable := 0, the trigger detached if compassd attached
// it, an hrtimer trigger it created removed; errors are ignored (the device
// may be gone).
//
// Reading: every read(fd(), buf, scan_bytes()) returns exactly one scan
// (the kfifo copies whole records). With watermark 1 (default) every scan
// wakes poll(); with watermark W > 1 the loop must call Read() until
// kNotReady after each wake-up, or scans wait in the kernel.
#ifndef COMPASSD_HARDWARE_IIO_BUFFER_H_
#define COMPASSD_HARDWARE_IIO_BUFFER_H_

#include <string>
#include <vector>

#include "hardware/iio_fd.h"
#include "hardware/iio_scan.h"

namespace compassd {

struct IioBufferOptions {
  std::string device_dir;        // <sysfs_root>/iio:deviceN
  std::string device_dir_name;   // iio:deviceN
  std::string chip;              // the `name` attribute
  std::string sysfs_root;        // where triggerM directories are listed
  std::string dev_root;          // where iio:deviceN character devices live
  std::string configfs_root;     // configfs mount point (hrtimer triggers)
  std::string trigger;           // see above
  double trigger_frequency_hz = 0.0;  // 0: leave the trigger's rate
  int buffer_length = 64;        // scans the kernel keeps
  int watermark = 1;             // scans queued before poll() wakes
  // Scan element base names to enable ("in_magn_x", ...), with the types
  // and indices already read from scan_elements.
  struct Channel {
    std::string base_name;
    IioScanType type;
    int index = -1;
  };
  std::vector<Channel> channels;
};

// A device whose buffer is enabled rejects raw sysfs reads (EBUSY) and
// buffer set-up. If /dev/iio:deviceN can be opened (the kernel allows one
// reader), the buffer is a leftover of a killed program: it is disabled and a
// note says so. If it cannot (EBUSY: another program is reading it), an
// error names the device and the fix; compassd never steals a buffer in use.
// True (nothing done) when the device has no buffer or it is disabled.
bool ReclaimStaleIioBuffer(const std::string& device_dir, const std::string& chip,
                           const std::string& dev_path, std::vector<std::string>* notes,
                           std::string* error);

class IioBufferSession {
 public:
  IioBufferSession() = default;
  ~IioBufferSession() { Close(); }
  IioBufferSession(const IioBufferSession&) = delete;
  IioBufferSession& operator=(const IioBufferSession&) = delete;

  // Runs the set-up above. Appends human-readable notes (trigger chosen,
  // clock) to *notes. On failure undoes what it did and fills *error.
  bool Open(const IioBufferOptions& options, std::vector<std::string>* notes,
            std::string* error);
  void Close() noexcept;

  bool is_open() const noexcept { return fd_.valid(); }
  int fd() const noexcept { return fd_.get(); }
  const std::string& dev_path() const noexcept { return dev_path_; }
  const IioScanLayout& layout() const noexcept { return layout_; }
  size_t scan_bytes() const noexcept { return layout_.scan_bytes(); }
  // Handle (in options.channels order) of each channel in layout().
  int channel_handle(size_t i) const noexcept { return channel_handles_[i]; }
  // Layout handle of the timestamp, or -1 when scans carry none / the clock
  // is not monotonic.
  int timestamp_handle() const noexcept { return timestamp_handle_; }
  // Rate the trigger reports after set-up (0 when unknown).
  double trigger_frequency_hz() const noexcept { return trigger_frequency_hz_; }
  const std::string& trigger_name() const noexcept { return trigger_name_; }

 private:
  bool SelectTrigger(const IioBufferOptions& options, std::vector<std::string>* notes,
                     std::string* error);

  IioFd fd_;
  std::string dev_path_;
  std::string device_dir_;
  std::string buffer_dir_;
  IioScanLayout layout_;
  std::vector<int> channel_handles_;
  int timestamp_handle_ = -1;
  bool buffer_enabled_ = false;
  bool trigger_attached_ = false;
  std::string created_hrtimer_dir_;
  std::string trigger_name_;
  double trigger_frequency_hz_ = 0.0;
};

}  // namespace compassd

#endif  // COMPASSD_HARDWARE_IIO_BUFFER_H_
