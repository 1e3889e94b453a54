#include "lcm/command_auth.h"

#include <fcntl.h>
#include <grp.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <mutex>

#include <sodium.h>

namespace compassd {
namespace {

std::string Errno(int error) { return std::strerror(error); }

// "owner root, group compass, mode 0640" of an existing file, or "".
std::string DescribeFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return "";
  char text[160];
  const group* g = ::getgrgid(st.st_gid);
  std::snprintf(text, sizeof text, "owner uid %u, group %s, mode %04o",
                static_cast<unsigned>(st.st_uid),
                g != nullptr ? g->gr_name : std::to_string(st.st_gid).c_str(),
                static_cast<unsigned>(st.st_mode & 07777));
  return text;
}

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

bool InitCommandCrypto() {
  static std::once_flag once;
  static bool ok = false;
  std::call_once(once, [] { ok = sodium_init() >= 0; });
  return ok;
}

bool ReadCommandKeyFile(const std::string& path, CommandKey* key, std::string* error) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    const int e = errno;
    *error = "cannot read the command key " + path + ": " + Errno(e);
    if (e == ENOENT) {
      *error += " (create it as root: compassctl create-key " + path + ")";
    } else if (e == EACCES || e == EPERM) {
      const std::string has = DescribeFile(path);
      *error += std::string(" (") + (has.empty() ? "" : "it has " + has + "; ") +
                "reading it needs root or membership of its group, normally \"" +
                kCommandKeyGroup + "\": usermod -aG " + kCommandKeyGroup +
                " $USER, then log in again)";
    }
    return false;
  }
  char text[130];
  size_t length = 0;
  for (;;) {
    const ssize_t n = ::read(fd, text + length, sizeof text - length);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      *error = "cannot read the command key " + path + ": " + Errno(e);
      return false;
    }
    if (n == 0 || length + static_cast<size_t>(n) == sizeof text) {
      length += static_cast<size_t>(n);
      break;
    }
    length += static_cast<size_t>(n);
  }
  ::close(fd);
  while (length > 0 && (text[length - 1] == '\n' || text[length - 1] == '\r' ||
                        text[length - 1] == ' ')) {
    --length;
  }
  if (length == 7 && std::memcmp(text, "missing", 7) == 0) {
    *error = "no command key installed: " + path + " is systemd's fallback (SetCredential=" +
             "command.key:missing in compassd.service) because LoadCredential= found no " +
             kDefaultCommandKeyFile + "; create it as root: compassctl create-key, then " +
             "systemctl restart compassd";
    return false;
  }
  const std::string form = "the command key " + path +
                           " must hold 64 hexadecimal digits (32 random bytes; make a new one "
                           "with: compassctl create-key --force " + path + ")";
  if (length != 2 * key->size()) {
    *error = form + ", it holds " + std::to_string(length) + " characters";
    return false;
  }
  for (size_t i = 0; i < key->size(); ++i) {
    const int hi = HexDigit(text[2 * i]);
    const int lo = HexDigit(text[2 * i + 1]);
    if (hi < 0 || lo < 0) {
      sodium_memzero(text, sizeof text);
      *error = form + ", a character is not a hexadecimal digit";
      return false;
    }
    (*key)[i] = static_cast<uint8_t>(hi << 4 | lo);
  }
  sodium_memzero(text, sizeof text);
  return true;
}

bool CreateCommandKeyFile(const std::string& path, const std::string& group_name, bool force,
                          std::string* note, std::string* error) {
  if (!InitCommandCrypto()) {
    *error = "libsodium could not be initialised";
    return false;
  }
  struct stat st {};
  if (!force && ::lstat(path.c_str(), &st) == 0) {
    *note = path + " exists; left as it is (--force makes a new key)";
    return true;
  }
  gid_t gid = 0;
  if (const group* g = ::getgrnam(group_name.c_str()); g != nullptr) {
    gid = g->gr_gid;
  } else {
    *note = "group \"" + group_name + "\" does not exist (systemd-sysusers creates it); " + path +
            " is readable by root only until: chgrp " + group_name + " " + path;
  }
  const std::string temporary = path + ".new";
  ::unlink(temporary.c_str());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    *error = "cannot create " + temporary + ": " + Errno(errno);
    return false;
  }
  CommandKey key{};
  randombytes_buf(key.data(), key.size());
  char hex[2 * 32 + 2];
  sodium_bin2hex(hex, sizeof hex, key.data(), key.size());
  hex[64] = '\n';
  sodium_memzero(key.data(), key.size());
  bool ok = ::write(fd, hex, 65) == 65;
  int e = errno;
  sodium_memzero(hex, sizeof hex);
  if (ok && ::fchown(fd, static_cast<uid_t>(-1), gid) != 0 && gid != 0) {
    *note = "cannot give " + path + " to group " + group_name + ": " + Errno(errno);
  }
  if (ok && (::fchmod(fd, 0640) != 0 || ::fsync(fd) != 0)) {
    ok = false;
    e = errno;
  }
  ::close(fd);
  if (!ok || ::rename(temporary.c_str(), path.c_str()) != 0) {
    if (ok) e = errno;
    ::unlink(temporary.c_str());
    *error = "cannot write " + path + ": " + Errno(e);
    return false;
  }
  return true;
}

CommandMac ComputeCommandMac(const CommandKey& key, const uint8_t* encoding, size_t size) {
  static const uint8_t kZeros[32] = {};
  crypto_auth_hmacsha256_state state;
  crypto_auth_hmacsha256_init(&state, key.data(), key.size());
  crypto_auth_hmacsha256_update(&state, encoding, kCommandMacOffset);
  crypto_auth_hmacsha256_update(&state, kZeros, sizeof kZeros);
  crypto_auth_hmacsha256_update(&state, encoding + kCommandMacOffset + 32,
                                size - kCommandMacOffset - 32);
  CommandMac mac{};
  crypto_auth_hmacsha256_final(&state, mac.data());
  sodium_memzero(&state, sizeof state);
  return mac;
}

void SignCommandEncoding(const CommandKey& key, uint8_t* encoding, size_t size) {
  const CommandMac mac = ComputeCommandMac(key, encoding, size);
  std::memcpy(encoding + kCommandMacOffset, mac.data(), mac.size());
}

bool VerifyCommandEncoding(const CommandKey& key, const uint8_t* encoding, size_t size) {
  const CommandMac mac = ComputeCommandMac(key, encoding, size);
  return crypto_verify_32(mac.data(), encoding + kCommandMacOffset) == 0;
}

int64_t NewCommandInstanceId() {
  InitCommandCrypto();
  uint64_t id = 0;
  while (id == 0) {
    randombytes_buf(&id, sizeof id);
    id >>= 1;
  }
  return static_cast<int64_t>(id);
}

}  // namespace compassd
