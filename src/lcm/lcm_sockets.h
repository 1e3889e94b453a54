// compassd — the kernel-side tuning of LCM's UDP sockets.
//
// LCM's C API hides its sockets, yet two things the daemon needs are socket
// options:
//
//  1. A non-blocking send socket for the realtime loop (LcmHandle::
//     OpenNonBlockingPublisher): a full socket buffer must drop a message,
//     never stall the loop.
//  2. A kernel filter on the command listener's receive socket. udpm:// is
//     one multicast group for every channel, and LCM filters channels in
//     user space: the listener's thread would wake for every heading the
//     daemon itself publishes (100 a second, loopback delivers our own
//     packets to us) only to discard it. A classic BPF socket filter
//     (SO_ATTACH_FILTER, socket(7)) that accepts only packets of the command
//     channel lets the kernel drop the rest before anyone wakes.
//
// The sockets are found by what LCM creates: list the descriptors open
// before a call (OpenDescriptors), call lcm_create()/lcm_subscribe(), and
// take the AF_INET datagram sockets that appeared (NewInetDatagramSockets).
//
// The filter follows the LCM UDP wire format (lcm-proj.github.io, "UDP
// multicast protocol"): a short message is one datagram
//   magic "LC02" (4 bytes) | sequence number (4) | channel, NUL-terminated |
//   payload,
// and a fragmented one starts with "LC03" (commands are a few dozen bytes,
// never fragmented: those are dropped). A socket filter on a UDP socket sees
// the datagram from its UDP header (8 bytes), so the magic is at offset 8
// and the channel at 16. The program compares magic, channel and its NUL:
// at most 2 + 64/4 + 2 instructions' worth of loads, and a packet too short
// for a load is dropped by the kernel (out-of-range loads end the program
// with 0).
#ifndef COMPASSD_LCM_LCM_SOCKETS_H_
#define COMPASSD_LCM_LCM_SOCKETS_H_

#include <linux/filter.h>

#include <string>
#include <string_view>
#include <vector>

namespace compassd {

// The descriptors open in this process, ascending (/proc/self/fd; without
// /proc, every descriptor below the limit is probed).
std::vector<int> OpenDescriptors();

// The AF_INET datagram sockets open now that were not in `before` (a sorted
// list from OpenDescriptors()).
std::vector<int> NewInetDatagramSockets(const std::vector<int>& before);

// The classic BPF program accepting exactly the LCM short messages of
// `channel` (1..63 bytes) on a UDP socket; empty if the name is invalid.
std::vector<sock_filter> LcmChannelFilterProgram(std::string_view channel);

// Attaches that program to `socket_fd`. False with *error (errno text) on
// failure; the socket then receives every channel, as without a filter.
bool AttachLcmChannelFilter(int socket_fd, std::string_view channel, std::string* error);

// The command listener's filter: LcmChannelFilterProgram's channel match,
// then a test of where the datagram comes from, because LCM does not tell
// the receiver who sent a message and the command policy must (issue 14).
//
// A datagram is from this host when the kernel marks it so, which no other
// host can cause:
//   * pkt_type PACKET_LOOPBACK (SKF_AD_PKTTYPE): the copy of a multicast
//     datagram this host sent, looped back to its own listeners by
//     ip_mc_output() -> dev_loopback_xmit() (whatever interface the
//     multicast route names: lo with ttl=0, or a LAN interface), or
//   * arrived on the loopback interface (SKF_AD_IFINDEX equals
//     loopback_ifindex): lo carries only this host's own packets (the
//     kernel drops martian packets with a loopback source from elsewhere).
// Not a source address test: any host can forge a UDP source address; it
// cannot set these. A datagram from elsewhere is passed whole only when
// `allow_signed_from_network` and the command_t's auth byte (payload
// offset kCommandAuthOffset, after the channel's NUL) is non-zero, i.e. it
// claims a MAC, which the listener then checks. Any other datagram from
// elsewhere is cut to its LCM header and channel (an empty payload): the
// listener sees an empty message and counts it as "not local". So an
// unsigned command the listener receives came from this host.
//
// A datagram too short for a load is dropped by the kernel (no command_t
// is that short).
std::vector<sock_filter> LcmCommandFilterProgram(std::string_view channel,
                                                 bool allow_signed_from_network,
                                                 int loopback_ifindex);
// Attaches it; the loopback interface's index is looked up ("lo").
bool AttachLcmCommandFilter(int socket_fd, std::string_view channel,
                            bool allow_signed_from_network, std::string* error);

}  // namespace compassd

#endif  // COMPASSD_LCM_LCM_SOCKETS_H_
