// compassd — the cryptography of the command channel: the key file, the
// message authentication code of a command_t, the per-start instance id.
//
// The key is 32 random bytes, stored as 64 hexadecimal digits (and an
// optional newline) in a file readable by root, the daemon and the group of
// users allowed to command (default /etc/compassd/command.key, mode 0640,
// group "compass"; `compassctl create-key` writes one). 32 bytes is the
// block-size-independent key length HMAC-SHA-256 is specified for (RFC 2104:
// at least the output length, 32 bytes).
//
// The MAC (types/command_t.lcm states it for other languages):
//   mac = HMAC-SHA-256(key, E)
// where E is the complete LCM encoding of the command_t (8-byte fingerprint
// first) with its 32 mac bytes, at kCommandMacOffset, set to zero. libsodium
// computes it (crypto_auth_hmacsha256) and compares it in constant time
// (crypto_verify_32); no primitive is implemented here.
//
// The instance id is 63 random bits (randombytes_buf, the kernel's
// getrandom), never 0, drawn at every listener start: a captured command
// names the instance it was made for, so it is refused after a restart.
#ifndef COMPASSD_LCM_COMMAND_AUTH_H_
#define COMPASSD_LCM_COMMAND_AUTH_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace compassd {

using CommandKey = std::array<uint8_t, 32>;
using CommandMac = std::array<uint8_t, 32>;

// Byte offsets in the LCM encoding of command_t (fingerprint at 0).
inline constexpr size_t kCommandAuthOffset = 32;  // int8_t auth
inline constexpr size_t kCommandMacOffset = 33;   // byte mac[32]
inline constexpr size_t kCommandFixedBytes = 65;  // fingerprint .. mac

// The key file the daemon and compassctl use when none is configured.
inline constexpr const char* kDefaultCommandKeyFile = "/etc/compassd/command.key";
// The group of users allowed to read the key (and so to command from the
// network); compassd.sysusers creates it.
inline constexpr const char* kCommandKeyGroup = "compass";

// Initialises libsodium once (thread-safe); false if it cannot.
bool InitCommandCrypto();

// Reads a key file. False with *error naming the file, what is wrong and
// the fix (missing file: how to create it; no permission: the owner, group
// and mode it has and that the reader needs to be root or in its group).
bool ReadCommandKeyFile(const std::string& path, CommandKey* key, std::string* error);

// Writes a new random key to path (mode 0640, group `group` if it exists,
// else root's group with a note in *note). Does nothing and returns true
// when path exists and force is false (*note says so). False with *error.
bool CreateCommandKeyFile(const std::string& path, const std::string& group, bool force,
                          std::string* note, std::string* error);

// The MAC of an encoded command_t (size >= kCommandFixedBytes; its mac
// bytes are ignored, taken as zero).
CommandMac ComputeCommandMac(const CommandKey& key, const uint8_t* encoding, size_t size);
// Signs in place: writes the MAC into the encoding's mac bytes.
void SignCommandEncoding(const CommandKey& key, uint8_t* encoding, size_t size);
// Constant-time check of the MAC carried in the encoding.
bool VerifyCommandEncoding(const CommandKey& key, const uint8_t* encoding, size_t size);

// A fresh random instance id in [1, 2^63 - 1].
int64_t NewCommandInstanceId();

}  // namespace compassd

#endif  // COMPASSD_LCM_COMMAND_AUTH_H_
