#include "lcm/lcm_handle.h"

#include <fcntl.h>

#include <stdexcept>
#include <utility>
#include <vector>

#include "lcm/lcm_sockets.h"

namespace compassd {
namespace {

constexpr std::string_view kKnownProviders[] = {"udpm", "memq", "file", "tcpq", "mpudpm"};

std::string_view ProviderOf(std::string_view url) {
  const size_t colon = url.find("://");
  if (colon == std::string_view::npos) return {};
  return url.substr(0, colon);
}

}  // namespace

std::string LcmHandle::ExplainOpenFailure(std::string_view url) {
  std::string message = "LCM: cannot open \"" + std::string(url) + "\": ";
  if (url.empty()) {
    return message + "the URL is empty; set [lcm] url, e.g. url = \"udpm://239.255.76.67:7667?ttl=0\"";
  }
  const std::string_view provider = ProviderOf(url);
  bool known = false;
  for (std::string_view p : kKnownProviders) known = known || (p == provider);
  if (!known) {
    return message + "unknown provider \"" + std::string(provider) +
           "\"; the URL must start with udpm://, memq://, file://, tcpq:// or mpudpm:// "
           "(default udpm://239.255.76.67:7667?ttl=0)";
  }
  if (provider == "udpm" || provider == "mpudpm") {
    return message +
           "the UDP multicast socket could not be set up (see the LCM line above). If this "
           "host has no multicast route (common in containers, fresh network namespaces and "
           "hosts without a default route), add one: ip route add 239.0.0.0/8 dev lo "
           "(local only), or ip route add 224.0.0.0/4 dev <interface> to reach other hosts; "
           "also check the group address and port in the URL";
  }
  if (provider == "file") {
    return message + "the log file could not be opened; check the path and the mode "
                     "(file:///path?mode=r|w|a)";
  }
  return message + "the provider rejected the URL; check its syntax";
}

LcmHandle LcmHandle::Open(const std::string& url) {
  if (url.empty() || ProviderOf(url).empty()) throw std::runtime_error(ExplainOpenFailure(url));
  lcm_t* lcm = lcm_create(url.c_str());
  if (lcm == nullptr) throw std::runtime_error(ExplainOpenFailure(url));
  return LcmHandle(lcm, url);
}

LcmHandle LcmHandle::OpenNonBlockingPublisher(const std::string& url, std::string* why_not) {
  if (ProviderOf(url) != "udpm") {
    *why_not = "the " + std::string(ProviderOf(url)) +
               ":// transport cannot be made non-blocking (only udpm:// can)";
    return LcmHandle();
  }
  const std::vector<int> before = OpenDescriptors();
  LcmHandle handle = Open(url);
  const std::vector<int> created = NewInetDatagramSockets(before);
  if (created.size() != 1) {
    *why_not = "cannot identify LCM's send socket (" + std::to_string(created.size()) +
               " new datagram sockets)";
    return LcmHandle();
  }
  const int send_fd = created.front();
  const int flags = ::fcntl(send_fd, F_GETFL);
  if (flags < 0 || ::fcntl(send_fd, F_SETFL, flags | O_NONBLOCK) != 0) {
    *why_not = "cannot set LCM's send socket non-blocking";
    return LcmHandle();
  }
  return handle;
}

LcmHandle& LcmHandle::operator=(LcmHandle&& other) noexcept {
  if (this != &other) {
    if (lcm_ != nullptr) lcm_destroy(lcm_);
    lcm_ = std::exchange(other.lcm_, nullptr);
    url_ = std::move(other.url_);
  }
  return *this;
}

LcmHandle::~LcmHandle() {
  if (lcm_ != nullptr) lcm_destroy(lcm_);
}

bool ValidateChannelName(std::string_view channel, std::string* error) {
  if (channel.empty()) {
    *error = "LCM channel name is empty";
    return false;
  }
  if (channel.size() > 63) {
    *error = "LCM channel name \"" + std::string(channel) + "\" is longer than 63 bytes";
    return false;
  }
  for (char c : channel) {
    if (c <= ' ' || c > '~') {
      *error = "LCM channel name \"" + std::string(channel) +
               "\" contains a space or a non-printable character; use printable ASCII "
               "without spaces, e.g. COMPASS_HEADING";
      return false;
    }
  }
  return true;
}

}  // namespace compassd
