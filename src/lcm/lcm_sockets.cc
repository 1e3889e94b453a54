#include "lcm/lcm_sockets.h"

#include <dirent.h>
#include <fcntl.h>
#include <linux/if_packet.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>

namespace compassd {
namespace {

constexpr uint32_t kUdpHeaderBytes = 8;
constexpr uint32_t kLcmShortMagic = 0x4c433032;  // "LC02", big-endian as BPF loads it
constexpr uint32_t kMagicOffset = kUdpHeaderBytes;
constexpr uint32_t kChannelOffset = kUdpHeaderBytes + 8;  // after magic and sequence number

bool IsInetDatagramSocket(int fd) {
  int type = 0;
  int domain = 0;
  socklen_t length = sizeof type;
  if (::getsockopt(fd, SOL_SOCKET, SO_TYPE, &type, &length) != 0) return false;
  length = sizeof domain;
  if (::getsockopt(fd, SOL_SOCKET, SO_DOMAIN, &domain, &length) != 0) return false;
  return type == SOCK_DGRAM && domain == AF_INET;
}

sock_filter Statement(uint16_t code, uint32_t k) { return sock_filter{code, 0, 0, k}; }

}  // namespace

std::vector<int> OpenDescriptors() {
  std::vector<int> fds;
  if (DIR* dir = ::opendir("/proc/self/fd")) {
    const int own = ::dirfd(dir);
    while (const dirent* entry = ::readdir(dir)) {
      if (entry->d_name[0] < '0' || entry->d_name[0] > '9') continue;
      const int fd = std::atoi(entry->d_name);
      if (fd != own) fds.push_back(fd);
    }
    ::closedir(dir);
  } else {
    const long max = std::min(::sysconf(_SC_OPEN_MAX), 65536L);
    for (int fd = 0; fd < max; ++fd) {
      if (::fcntl(fd, F_GETFD) != -1) fds.push_back(fd);
    }
  }
  std::sort(fds.begin(), fds.end());
  return fds;
}

std::vector<int> NewInetDatagramSockets(const std::vector<int>& before) {
  std::vector<int> created;
  for (int fd : OpenDescriptors()) {
    if (!std::binary_search(before.begin(), before.end(), fd) && IsInetDatagramSocket(fd)) {
      created.push_back(fd);
    }
  }
  return created;
}

std::vector<sock_filter> LcmChannelFilterProgram(std::string_view channel) {
  if (channel.empty() || channel.size() > 63 || channel.find('\0') != std::string_view::npos) {
    return {};
  }
  // The bytes to match: the channel and its terminating NUL.
  std::string bytes(channel);
  bytes.push_back('\0');
  // Each check is "load; if equal, go on, else jump to the drop at the end".
  // Conditional jumps are relative, so they are patched once the length is
  // known.
  std::vector<sock_filter> program;
  std::vector<size_t> checks;
  auto check = [&](uint16_t load_size, uint32_t offset, uint32_t expected) {
    program.push_back(Statement(BPF_LD | load_size | BPF_ABS, offset));
    checks.push_back(program.size());
    program.push_back(sock_filter{BPF_JMP | BPF_JEQ | BPF_K, 0, 0, expected});
  };
  check(BPF_W, kMagicOffset, kLcmShortMagic);
  size_t i = 0;
  auto byte_at = [&](size_t k) { return static_cast<uint32_t>(static_cast<uint8_t>(bytes[k])); };
  for (; i + 4 <= bytes.size(); i += 4) {
    check(BPF_W, kChannelOffset + static_cast<uint32_t>(i),
          byte_at(i) << 24 | byte_at(i + 1) << 16 | byte_at(i + 2) << 8 | byte_at(i + 3));
  }
  if (i + 2 <= bytes.size()) {
    check(BPF_H, kChannelOffset + static_cast<uint32_t>(i), byte_at(i) << 8 | byte_at(i + 1));
    i += 2;
  }
  if (i < bytes.size()) check(BPF_B, kChannelOffset + static_cast<uint32_t>(i), byte_at(i));
  program.push_back(Statement(BPF_RET | BPF_K, 0xFFFFFFFFu));  // accept the whole datagram
  const size_t drop = program.size();
  program.push_back(Statement(BPF_RET | BPF_K, 0));  // drop
  for (size_t at : checks) program[at].jf = static_cast<uint8_t>(drop - at - 1);
  return program;
}

// Attaches a classic BPF program (empty = an invalid channel name) to the socket.
static bool AttachFilterProgram(int socket_fd, std::vector<sock_filter>* program,
                                std::string* error) {
  if (program->empty()) {
    *error = "invalid channel name";
    return false;
  }
  sock_fprog fprog{};
  fprog.len = static_cast<unsigned short>(program->size());
  fprog.filter = program->data();
  if (::setsockopt(socket_fd, SOL_SOCKET, SO_ATTACH_FILTER, &fprog, sizeof fprog) != 0) {
    *error = std::string("setsockopt(SO_ATTACH_FILTER): ") + std::strerror(errno);
    return false;
  }
  return true;
}

bool AttachLcmChannelFilter(int socket_fd, std::string_view channel, std::string* error) {
  std::vector<sock_filter> program = LcmChannelFilterProgram(channel);
  return AttachFilterProgram(socket_fd, &program, error);
}

std::vector<sock_filter> LcmCommandFilterProgram(std::string_view channel,
                                                 bool allow_signed_from_network,
                                                 int loopback_ifindex) {
  std::vector<sock_filter> program = LcmChannelFilterProgram(channel);
  if (program.empty()) return {};
  // LcmChannelFilterProgram ends "accept; drop", every check jumping to the
  // drop on a mismatch. Replace the accept by the origin test, then move
  // the drop (and re-aim the jumps) to the new end.
  program.resize(program.size() - 2);
  const size_t checks_end = program.size();
  const uint32_t header_bytes = kChannelOffset + static_cast<uint32_t>(channel.size()) + 1;
  // Index of the accept/truncate/drop returns, known once the body is laid out.
  const size_t body = 2 /*pkttype*/ + 2 /*ifindex*/ + (allow_signed_from_network ? 2 : 0);
  const size_t truncate = checks_end + body;
  const size_t accept = truncate + 1;
  const size_t drop = accept + 1;
  auto jump_to = [&](size_t target) {
    return static_cast<uint8_t>(target - program.size() - 1);
  };
  program.push_back(Statement(BPF_LD | BPF_W | BPF_ABS,
                              static_cast<uint32_t>(SKF_AD_OFF + SKF_AD_PKTTYPE)));
  program.push_back(sock_filter{BPF_JMP | BPF_JEQ | BPF_K, jump_to(accept), 0, PACKET_LOOPBACK});
  program.push_back(Statement(BPF_LD | BPF_W | BPF_ABS,
                              static_cast<uint32_t>(SKF_AD_OFF + SKF_AD_IFINDEX)));
  program.push_back(sock_filter{BPF_JMP | BPF_JEQ | BPF_K, jump_to(accept), 0,
                                static_cast<uint32_t>(loopback_ifindex)});
  if (allow_signed_from_network) {
    program.push_back(Statement(BPF_LD | BPF_B | BPF_ABS, header_bytes + 32));
    // auth == 0 (unsigned): truncate; else accept
    program.push_back(sock_filter{BPF_JMP | BPF_JEQ | BPF_K, 0, jump_to(accept), 0});
  }
  program.push_back(Statement(BPF_RET | BPF_K, header_bytes));  // empty payload
  program.push_back(Statement(BPF_RET | BPF_K, 0xFFFFFFFFu));   // the whole datagram
  program.push_back(Statement(BPF_RET | BPF_K, 0));             // drop
  for (size_t at = 0; at < checks_end; ++at) {
    if (BPF_CLASS(program[at].code) == BPF_JMP) program[at].jf = static_cast<uint8_t>(drop - at - 1);
  }
  return program;
}

bool AttachLcmCommandFilter(int socket_fd, std::string_view channel,
                            bool allow_signed_from_network, std::string* error) {
  const unsigned loopback = ::if_nametoindex("lo");
  if (loopback == 0) {
    *error = std::string("no loopback interface \"lo\": ") + std::strerror(errno);
    return false;
  }
  std::vector<sock_filter> program =
      LcmCommandFilterProgram(channel, allow_signed_from_network, static_cast<int>(loopback));
  return AttachFilterProgram(socket_fd, &program, error);
}

}  // namespace compassd
