// compassd — an owned lcm_t (RAII) whose creation failure explains itself.
//
// lcm_create() returns NULL with nothing but a line on stderr when the URL is
// malformed or the transport cannot be set up. The most common cause with
// the default udpm:// URL is a host (or container, or fresh network
// namespace) without a route for multicast: the socket cannot join the group.
// LcmHandle::Open() turns every failure into a std::runtime_error that names
// the URL and the fix, e.g.
//
//   LCM: cannot open "udpm://239.255.76.67:7667?ttl=0": ...; if this host has
//   no multicast route, add one: ip route add 239.0.0.0/8 dev lo (or
//   224.0.0.0/4 dev <interface> to reach other hosts)
//
// Not thread-safe by itself: one thread publishes, or one thread handles.
#ifndef COMPASSD_LCM_LCM_HANDLE_H_
#define COMPASSD_LCM_LCM_HANDLE_H_

#include <string>
#include <string_view>

#include <lcm/lcm.h>

namespace compassd {

class LcmHandle {
 public:
  // Creates the LCM instance for url. Throws std::runtime_error (message
  // names the URL and the fix) if url is empty, has an unknown provider, or
  // lcm_create() fails.
  static LcmHandle Open(const std::string& url);

  // Like Open(), for a handle that only publishes, from a thread that must
  // never block (the realtime loop): the transport's send socket is set
  // O_NONBLOCK, so a full socket buffer makes lcm_publish() fail at once
  // (the message is dropped and counted) instead of waiting for space.
  //
  // LCM has no API for its sockets, so the socket is found by what LCM
  // creates: udpm:// opens exactly one AF_INET datagram socket for sending
  // in lcm_create() (and, until something subscribes, nothing to receive);
  // the descriptors open before and after are compared. Only udpm:// is
  // supported. For any other provider, or if not exactly one new datagram
  // socket appeared (another thread opened one at the same moment), the
  // returned handle is empty (get() == nullptr) and *why_not says why.
  // Open failures throw as Open() does.
  static LcmHandle OpenNonBlockingPublisher(const std::string& url, std::string* why_not);

  // An empty handle (get() == nullptr).
  LcmHandle() = default;
  LcmHandle(LcmHandle&& other) noexcept : lcm_(other.lcm_), url_(std::move(other.url_)) {
    other.lcm_ = nullptr;
  }
  LcmHandle& operator=(LcmHandle&& other) noexcept;
  LcmHandle(const LcmHandle&) = delete;
  LcmHandle& operator=(const LcmHandle&) = delete;
  ~LcmHandle();

  lcm_t* get() const noexcept { return lcm_; }
  const std::string& url() const noexcept { return url_; }

  // The explanation Open() throws for url (exposed for tests and tools).
  static std::string ExplainOpenFailure(std::string_view url);

 private:
  LcmHandle(lcm_t* lcm, std::string url) : lcm_(lcm), url_(std::move(url)) {}

  lcm_t* lcm_ = nullptr;
  std::string url_;
};

// Checks a channel name ([lcm] *_channel): non-empty, at most 63 bytes
// (LCM's limit), printable ASCII without spaces. Returns false and explains
// in *error.
bool ValidateChannelName(std::string_view channel, std::string* error);

}  // namespace compassd

#endif  // COMPASSD_LCM_LCM_HANDLE_H_
