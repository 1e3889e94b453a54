// The kernel-side LCM socket tuning (lcm/lcm_sockets.h) against the real
// kernel: a BPF channel filter on a loopback UDP socket, and the
// non-blocking send socket of a udpm:// publisher handle.
#include "lcm/lcm_sockets.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "lcm/lcm_handle.h"

namespace compassd {
namespace {

// A receiver on 127.0.0.1 (ephemeral port) and a sender aimed at it.
class LoopbackPair {
 public:
  LoopbackPair() {
    receiver_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sender_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    EXPECT_EQ(::bind(receiver_, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
    socklen_t length = sizeof address;
    EXPECT_EQ(::getsockname(receiver_, reinterpret_cast<sockaddr*>(&address), &length), 0);
    EXPECT_EQ(::connect(sender_, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  }
  ~LoopbackPair() {
    ::close(receiver_);
    ::close(sender_);
  }
  int receiver() const { return receiver_; }

  void Send(const std::string& datagram) {
    ASSERT_EQ(::send(sender_, datagram.data(), datagram.size(), 0),
              static_cast<ssize_t>(datagram.size()));
  }
  // Every datagram waiting at the receiver (loopback delivers synchronously).
  std::vector<std::string> Drain() {
    std::vector<std::string> out;
    char buffer[2048];
    for (;;) {
      const ssize_t n = ::recv(receiver_, buffer, sizeof buffer, MSG_DONTWAIT);
      if (n < 0) break;
      out.emplace_back(buffer, static_cast<size_t>(n));
    }
    return out;
  }

 private:
  int receiver_ = -1;
  int sender_ = -1;
};

// An LCM datagram as lcm_udpm_publish() frames it.
std::string LcmDatagram(const std::string& magic, const std::string& channel,
                        const std::string& payload) {
  std::string d = magic;
  d += std::string("\x00\x00\x00\x07", 4);  // sequence number
  d += channel;
  d.push_back('\0');
  d += payload;
  return d;
}

TEST(LcmChannelFilterTest, PassesOnlyTheChannelsShortMessages) {
  LoopbackPair pair;
  std::string error;
  ASSERT_TRUE(AttachLcmChannelFilter(pair.receiver(), "COMPASS_COMMAND", &error)) << error;
  pair.Send(LcmDatagram("LC02", "COMPASS_HEADING", "heading bytes"));
  pair.Send(LcmDatagram("LC02", "COMPASS_COMMAND", "command 1"));
  pair.Send(LcmDatagram("LC02", "COMPASS_COMMANDX", "longer name"));
  pair.Send(LcmDatagram("LC02", "COMPASS_COMMAN", "shorter name"));
  pair.Send(LcmDatagram("LC03", "COMPASS_COMMAND", "fragment"));
  pair.Send("LC02");  // too short for the channel loads
  pair.Send(LcmDatagram("LC02", "compass_command", "case differs"));
  pair.Send(LcmDatagram("LC02", "COMPASS_COMMAND", ""));
  const std::vector<std::string> got = pair.Drain();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], LcmDatagram("LC02", "COMPASS_COMMAND", "command 1"));
  EXPECT_EQ(got[1], LcmDatagram("LC02", "COMPASS_COMMAND", ""));
}

// ---- the command listener's origin filter (issue 14) -------------------------

bool AttachProgram(int fd, std::vector<sock_filter> program) {
  sock_fprog fprog{};
  fprog.len = static_cast<unsigned short>(program.size());
  fprog.filter = program.data();
  return ::setsockopt(fd, SOL_SOCKET, SO_ATTACH_FILTER, &fprog, sizeof fprog) == 0;
}

// A command_t-sized payload whose auth byte (offset 32) is `auth`.
std::string CommandPayload(char auth) {
  std::string payload(80, '\x01');
  payload[32] = auth;
  return payload;
}

TEST(LcmCommandFilterTest, ThisHostsDatagramsPassWhole) {
  // Loopback unicast arrives on lo: from this host.
  for (const bool signed_from_network : {false, true}) {
    LoopbackPair pair;
    std::string error;
    ASSERT_TRUE(AttachLcmCommandFilter(pair.receiver(), "COMPASS_COMMAND", signed_from_network,
                                       &error))
        << error;
    pair.Send(LcmDatagram("LC02", "COMPASS_COMMAND", CommandPayload(0)));
    pair.Send(LcmDatagram("LC02", "COMPASS_HEADING", CommandPayload(0)));
    pair.Send(LcmDatagram("LC03", "COMPASS_COMMAND", CommandPayload(1)));
    const std::vector<std::string> got = pair.Drain();
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0], LcmDatagram("LC02", "COMPASS_COMMAND", CommandPayload(0)));
  }
}

TEST(LcmCommandFilterTest, OtherHostsDatagramsAreEmptiedUnlessSignedAndAllowed) {
  // The same program with a loopback index no interface has: lo's
  // datagrams now count as another host's (pkt_type is PACKET_HOST for
  // unicast), so the kernel runs the other branch. The real other host is
  // test/integration/command_auth_test.py (two namespaces, a veth).
  const std::string empty = LcmDatagram("LC02", "COMPASS_COMMAND", "");
  {
    LoopbackPair pair;
    ASSERT_TRUE(AttachProgram(pair.receiver(), LcmCommandFilterProgram("COMPASS_COMMAND", true, -7)));
    pair.Send(LcmDatagram("LC02", "COMPASS_COMMAND", CommandPayload(0)));   // unsigned
    pair.Send(LcmDatagram("LC02", "COMPASS_COMMAND", CommandPayload(1)));   // claims a MAC
    pair.Send(LcmDatagram("LC02", "COMPASS_COMMAND", std::string(20, 'x')));  // too short
    pair.Send(LcmDatagram("LC02", "COMPASS_STATUS", CommandPayload(1)));    // another channel
    const std::vector<std::string> got = pair.Drain();
    ASSERT_EQ(got.size(), 2u);
    EXPECT_EQ(got[0], empty);
    EXPECT_EQ(got[1], LcmDatagram("LC02", "COMPASS_COMMAND", CommandPayload(1)));
  }
  {
    LoopbackPair pair;
    ASSERT_TRUE(AttachProgram(pair.receiver(), LcmCommandFilterProgram("COMPASS_COMMAND", false, -7)));
    pair.Send(LcmDatagram("LC02", "COMPASS_COMMAND", CommandPayload(0)));
    pair.Send(LcmDatagram("LC02", "COMPASS_COMMAND", CommandPayload(1)));
    const std::vector<std::string> got = pair.Drain();
    ASSERT_EQ(got.size(), 2u);
    EXPECT_EQ(got[0], empty);
    EXPECT_EQ(got[1], empty);
  }
}

TEST(LcmChannelFilterTest, EveryNameLengthMatchesExactly) {
  // Lengths 1..9 cover every remainder of the word/half/byte loads; 63 is
  // LCM's maximum.
  std::vector<size_t> lengths = {1, 2, 3, 4, 5, 6, 7, 8, 9, 62, 63};
  for (size_t length : lengths) {
    SCOPED_TRACE(length);
    std::string channel;
    for (size_t i = 0; i < length; ++i) channel.push_back(static_cast<char>('A' + i % 26));
    LoopbackPair pair;
    std::string error;
    ASSERT_TRUE(AttachLcmChannelFilter(pair.receiver(), channel, &error)) << error;
    std::string other = channel;
    other.back() = other.back() == 'Z' ? 'Y' : 'Z';
    pair.Send(LcmDatagram("LC02", other, "x"));
    pair.Send(LcmDatagram("LC02", channel + "Q", "x"));
    if (length > 1) pair.Send(LcmDatagram("LC02", channel.substr(0, length - 1), "x"));
    pair.Send(LcmDatagram("LC02", channel, "payload"));
    const std::vector<std::string> got = pair.Drain();
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0], LcmDatagram("LC02", channel, "payload"));
  }
}

TEST(LcmChannelFilterTest, RejectsInvalidNames) {
  EXPECT_TRUE(LcmChannelFilterProgram("").empty());
  EXPECT_TRUE(LcmChannelFilterProgram(std::string(64, 'A')).empty());
  LoopbackPair pair;
  std::string error;
  EXPECT_FALSE(AttachLcmChannelFilter(pair.receiver(), "", &error));
  EXPECT_FALSE(error.empty());
}

TEST(LcmSocketsTest, FindsTheSocketsOpenedSince) {
  const std::vector<int> before = OpenDescriptors();
  const int udp = ::socket(AF_INET, SOCK_DGRAM, 0);
  const int tcp = ::socket(AF_INET, SOCK_STREAM, 0);
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  const std::vector<int> created = NewInetDatagramSockets(before);
  EXPECT_EQ(created, std::vector<int>{udp});
  ::close(udp);
  ::close(tcp);
  ::close(pipe_fds[0]);
  ::close(pipe_fds[1]);
}

TEST(LcmNonBlockingPublisherTest, OnlyUdpmQualifies) {
  std::string why_not;
  LcmHandle memq = LcmHandle::OpenNonBlockingPublisher("memq://", &why_not);
  EXPECT_EQ(memq.get(), nullptr);
  EXPECT_NE(why_not.find("memq"), std::string::npos) << why_not;
}

TEST(LcmNonBlockingPublisherTest, UdpmSendSocketIsNonBlocking) {
  const std::vector<int> before = OpenDescriptors();
  std::string why_not;
  LcmHandle handle;
  try {
    handle = LcmHandle::OpenNonBlockingPublisher("udpm://239.255.76.67:7667?ttl=0", &why_not);
  } catch (const std::exception& e) {
    GTEST_SKIP() << "no multicast route on this host: " << e.what();
  }
  ASSERT_NE(handle.get(), nullptr) << why_not;
  const std::vector<int> created = NewInetDatagramSockets(before);
  ASSERT_EQ(created.size(), 1u);
  EXPECT_NE(::fcntl(created.front(), F_GETFL) & O_NONBLOCK, 0);
  const char payload[] = "x";
  EXPECT_EQ(lcm_publish(handle.get(), "COMPASSD_TEST", payload, 1), 0);
}

}  // namespace
}  // namespace compassd
