// Bounded, seeded mutation fuzzing of the command channel's validation
// (lcm/command_listener.h: ParseCommandMessage and
// CommandListener::HandleMessage), against an independent reference
// decoder written from the rules in command_listener.h. Seed, iteration
// count and overrides: see test/fuzz_mutator.h.
//
// Inputs: valid command_t encodings (reset, save, mode rls/buffered, with
// random, zero and repeated nonces, and with unknown commands and bad
// arguments; unsigned or signed with the listener's key or another, for
// the listener's instance id, 0 or another, with a time stamp inside or
// outside the window; now and then a version-1 command_t), the same mutated
// byte-wise (flips, insertions, deletions, truncation, hostile string
// length fields, the auth byte, the MAC), and random bytes behind a valid
// fingerprint. The listener runs the "authenticated" policy on a clock that
// advances 0.25 ms per message, so nonces expire from its bounded cache and
// the cache fills. Invariants:
//   * no crash, no UB (the sanitizer build runs this too);
//   * ParseCommandMessage accepts exactly what the reference accepts, with
//     the same command, mode, nonce and utime; otherwise it rejects with the
//     reference's reason and a non-empty message;
//   * HandleMessage counts every message exactly once (accepted or rejected,
//     under the right reason -- the MAC (checked by the reference with
//     libsodium's one-shot HMAC over a zeroed copy, not the listener's
//     incremental one), instance, window, nonces within the window and a
//     full nonce cache included), delivers exactly the accepted requests through
//     TakeReset/TakeSave/TakeMode, and its log stays rate-limited.
#include <array>
#include <cstdint>
#include <map>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sodium.h>

#include "compassd/command_t.hpp"
#include "fuzz_mutator.h"
#include "lcm/command_listener.h"

namespace compassd {
namespace {

constexpr uint64_t kSeed = 0x1C3;
constexpr int kIterations = 20000;

constexpr int64_t kWindowUs = 4'000'000;

CommandKey TestKey(uint8_t first) {
  CommandKey key{};
  for (size_t i = 0; i < key.size(); ++i) key[i] = static_cast<uint8_t>(first + 7 * i);
  return key;
}

// HMAC-SHA-256 over the encoding with its mac bytes zeroed, one-shot.
std::array<uint8_t, 32> ReferenceMac(const CommandKey& key, std::string bytes) {
  std::memset(bytes.data() + 33, 0, 32);
  std::array<uint8_t, 32> mac{};
  crypto_auth_hmacsha256_state state;
  crypto_auth_hmacsha256_init(&state, key.data(), key.size());
  crypto_auth_hmacsha256_update(&state, reinterpret_cast<const uint8_t*>(bytes.data()),
                                bytes.size());
  crypto_auth_hmacsha256_final(&state, mac.data());
  return mac;
}

std::string Encode(const std::string& command, const std::string& argument, int64_t nonce,
                   int64_t utime, int64_t instance_id = 0, const CommandKey* key = nullptr) {
  command_t msg{};
  msg.utime = utime;
  msg.nonce = nonce;
  msg.instance_id = instance_id;
  msg.auth = key != nullptr ? command_t::AUTH_HMAC_SHA256 : command_t::AUTH_NONE;
  std::memset(msg.mac, 0, sizeof msg.mac);
  msg.command = command;
  msg.argument = argument;
  std::string bytes(static_cast<size_t>(msg.getEncodedSize()), '\0');
  EXPECT_EQ(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  if (key != nullptr) {
    const auto mac = ReferenceMac(*key, bytes);
    std::memcpy(bytes.data() + 33, mac.data(), mac.size());
  }
  return bytes;
}

// A version-1 command_t: fingerprint, utime, nonce, two strings.
std::string EncodeVersion1(const std::string& command, int64_t nonce) {
  std::string bytes;
  auto put = [&bytes](uint64_t v, int n) {
    for (int i = n - 1; i >= 0; --i) bytes.push_back(static_cast<char>(v >> (8 * i)));
  };
  put(kCommandV1Fingerprint, 8);
  put(1, 8);
  put(static_cast<uint64_t>(nonce), 8);
  put(command.size() + 1, 4);
  bytes += command;
  bytes.push_back('\0');
  put(1, 4);
  bytes.push_back('\0');
  return bytes;
}

// The reference decoder: the rules of command_listener.h, step by step.
struct Verdict {
  bool accepted = false;
  CommandRejection why = CommandRejection::kWrongSize;
  DaemonCommand command;
};

uint64_t BigEndian(const std::string& bytes, size_t at, int count) {
  uint64_t value = 0;
  for (int i = 0; i < count; ++i) {
    value = (value << 8) | static_cast<uint8_t>(bytes[at + static_cast<size_t>(i)]);
  }
  return value;
}

// One LCM string at *pos: int32 length counting the NUL, then the bytes.
bool ReadString(const std::string& bytes, size_t* pos, std::string* text) {
  if (*pos + 4 > bytes.size()) return false;
  const auto length = static_cast<int32_t>(static_cast<uint32_t>(BigEndian(bytes, *pos, 4)));
  *pos += 4;
  if (length < 1) return false;                                       // must count the NUL
  if (static_cast<size_t>(length) > bytes.size() - *pos) return false;  // runs past the end
  if (static_cast<size_t>(length) - 1 > CommandListener::kMaxStringChars) return false;
  if (bytes[*pos + static_cast<size_t>(length) - 1] != '\0') return false;
  text->assign(bytes, *pos, static_cast<size_t>(length) - 1);
  for (const char ch : *text) {
    if (static_cast<uint8_t>(ch) < 0x20 || static_cast<uint8_t>(ch) > 0x7e) return false;
  }
  *pos += static_cast<size_t>(length);
  return true;
}

Verdict Reference(const std::string& bytes) {
  Verdict verdict;
  constexpr size_t kSmallest = 8 + 8 + 8 + 8 + 1 + 32 + 5 + 5;
  if (bytes.size() >= 8 && BigEndian(bytes, 0, 8) == kCommandV1Fingerprint) {
    verdict.why = CommandRejection::kOldVersion;
    return verdict;
  }
  if (bytes.size() < kSmallest || bytes.size() > CommandListener::kMaxMessageBytes) {
    verdict.why = CommandRejection::kWrongSize;
    return verdict;
  }
  if (BigEndian(bytes, 0, 8) != static_cast<uint64_t>(command_t::getHash())) {
    verdict.why = CommandRejection::kWrongFingerprint;
    return verdict;
  }
  const auto auth = static_cast<uint8_t>(bytes[32]);
  if (auth > 1) {
    verdict.why = CommandRejection::kMalformed;
    return verdict;
  }
  if (auth == 0 && bytes.substr(33, 32) != std::string(32, '\0')) {
    verdict.why = CommandRejection::kMalformed;
    return verdict;
  }
  size_t pos = 65;
  std::string command;
  std::string argument;
  if (!ReadString(bytes, &pos, &command) || !ReadString(bytes, &pos, &argument)) {
    verdict.why = CommandRejection::kMalformed;
    return verdict;
  }
  if (pos != bytes.size()) {
    verdict.why = CommandRejection::kWrongSize;
    return verdict;
  }
  verdict.command.utime = static_cast<int64_t>(BigEndian(bytes, 8, 8));
  verdict.command.nonce = static_cast<int64_t>(BigEndian(bytes, 16, 8));
  verdict.command.instance_id = static_cast<int64_t>(BigEndian(bytes, 24, 8));
  verdict.command.is_signed = auth == 1;
  if (command == "reset" || command == "save") {
    verdict.command.kind = command == "reset" ? DaemonCommandKind::kReset : DaemonCommandKind::kSave;
    if (!argument.empty()) {
      verdict.why = CommandRejection::kBadArgument;
      return verdict;
    }
  } else if (command == "mode") {
    verdict.command.kind = DaemonCommandKind::kMode;
    if (argument == "rls") {
      verdict.command.mode = CalibratorMode::kRls;
    } else if (argument == "buffered") {
      verdict.command.mode = CalibratorMode::kBuffered;
    } else {
      verdict.why = CommandRejection::kBadArgument;
      return verdict;
    }
  } else {
    verdict.why = CommandRejection::kUnknownCommand;
    return verdict;
  }
  if (verdict.command.nonce == 0) {
    verdict.why = CommandRejection::kDuplicateNonce;
    return verdict;
  }
  verdict.accepted = true;
  return verdict;
}

// A random, mostly valid, command_t encoding for a listener with
// `instance_id` at `now_us`.
std::string RandomCommand(fuzz::Mutator* m, int64_t instance_id, int64_t now_us) {
  static const std::vector<std::pair<std::string, std::string>> kCommands = {
      {"reset", ""}, {"save", ""}, {"mode", "rls"}, {"mode", "buffered"}, {"mode", "fast"},
      {"reset", "x"}, {"calibrate", ""}, {"", ""}, {"mode", ""}, {"MODE", "rls"},
      {"save", std::string(32, 's')}, {std::string(33, 'r'), ""}};
  const auto& [command, argument] = m->Pick(kCommands);
  // Small nonce pool: repeats (duplicates) happen; 0 now and then.
  const int64_t nonce = m->OneIn(20) ? 0
                        : m->OneIn(2) ? static_cast<int64_t>(1 + m->Below(40))
                                      : static_cast<int64_t>(m->random()());
  if (m->OneIn(40)) return EncodeVersion1(command, nonce);
  static const CommandKey kKey = TestKey(1);
  static const CommandKey kOtherKey = TestKey(2);
  const int signing = static_cast<int>(m->Below(8));  // 0-1 unsigned, 2 other key, else ours
  const CommandKey* key = signing < 2 ? nullptr : signing == 2 ? &kOtherKey : &kKey;
  const int64_t instance = m->OneIn(8)   ? static_cast<int64_t>(m->random()() >> 1)
                           : m->OneIn(3) && key == nullptr ? 0
                                                           : instance_id;
  int64_t utime = now_us - static_cast<int64_t>(m->Below(static_cast<uint64_t>(kWindowUs)));
  if (m->OneIn(8)) utime = now_us - kWindowUs - 1 - static_cast<int64_t>(m->Below(1000000));
  if (m->OneIn(16)) utime = now_us + 1 + static_cast<int64_t>(m->Below(1000000));
  if (m->OneIn(16)) utime = static_cast<int64_t>(m->random()());
  return Encode(command, argument, nonce, utime, instance, key);
}

std::string Mutated(fuzz::Mutator* m, std::string bytes) {
  switch (m->Below(4)) {
    case 0:  // generic mutations, fingerprint kept (else nearly all fail there)
      bytes = bytes.substr(0, 8) + m->Mutate(bytes.substr(8), 3);
      break;
    case 1: {  // a hostile length field for the command or the argument string
      static const std::vector<uint32_t> kLengths = {0u, 1u, 2u, 5u, 6u, 33u, 34u, 513u,
                                                     0x7fffffffu, 0x80000000u, 0xffffffffu};
      size_t at = 65;
      if (m->OneIn(2) && bytes.size() >= 69) at = 69 + BigEndian(bytes, 65, 4);
      if (at + 4 <= bytes.size()) {
        const uint32_t length = m->Pick(kLengths);
        for (int i = 0; i < 4; ++i) {
          bytes[at + static_cast<size_t>(i)] = static_cast<char>(length >> (24 - 8 * i));
        }
      }
      break;
    }
    case 2:  // random bytes behind the fingerprint, or the auth byte / one MAC byte
      if (m->OneIn(2) && bytes.size() >= 65) {
        bytes[m->OneIn(2) ? 32 : 33 + m->Below(32)] = static_cast<char>(m->Below(256));
      } else {
        bytes = bytes.substr(0, 8) + m->RandomBytes(m->Below(120));
      }
      break;
    default:  // anything at all
      bytes = m->Mutate(bytes, 4);
      break;
  }
  return bytes;
}

TEST(CommandListenerFuzz, ReferenceAcceptsTheEncoderOutput) {
  // The reference decoder itself must accept real commands (else agreeing
  // with it would prove nothing).
  EXPECT_TRUE(Reference(Encode("reset", "", 5, 1)).accepted);
  EXPECT_TRUE(Reference(Encode("mode", "buffered", -3, 1)).accepted);
  EXPECT_EQ(Reference(Encode("mode", "fast", 3, 1)).why, CommandRejection::kBadArgument);
  EXPECT_EQ(Reference(Encode("save", "", 0, 1)).why, CommandRejection::kDuplicateNonce);
  EXPECT_EQ(Reference(EncodeVersion1("reset", 4)).why, CommandRejection::kOldVersion);
  // The reference MAC is the listener's (a signature made one way verifies the other).
  const CommandKey key = TestKey(1);
  const std::string signed_reset = Encode("reset", "", 9, 5, 77, &key);
  EXPECT_TRUE(VerifyCommandEncoding(key, reinterpret_cast<const uint8_t*>(signed_reset.data()),
                                    signed_reset.size()));
  const CommandKey other = TestKey(2);
  EXPECT_FALSE(VerifyCommandEncoding(other, reinterpret_cast<const uint8_t*>(signed_reset.data()),
                                     signed_reset.size()));
}

TEST(CommandListenerFuzz, AgreesWithTheReferenceAndCountsEveryMessage) {
  const uint64_t seed = fuzz::Seed(kSeed);
  const int iterations = fuzz::Iterations(kIterations);
  ASSERT_GE(sodium_init(), 0);
  std::vector<std::string> log;
  CommandAuthOptions auth;
  auth.policy = CommandPolicy::kAuthenticated;
  auth.has_key = true;
  auth.key = TestKey(1);
  auth.window_us = kWindowUs;
  CommandListener listener([&log](const std::string& line) { log.push_back(line); }, {}, auth);
  std::map<int64_t, int64_t> live_nonces;  // reference nonce cache: nonce -> arrival, µs
  int64_t now_us = 1'000'000'000;
  uint64_t cache_full = 0;
  uint64_t accepted = 0;
  uint64_t rejected = 0;
  std::array<uint64_t, kCommandRejectionCount> by_reason{};
  uint64_t mutated_accepted = 0;
  for (int i = 0; i < iterations; ++i) {
    fuzz::Mutator m(fuzz::IterationSeed(seed, static_cast<uint64_t>(i)), {std::string(1, '\0'), " ", "\x7f"});
    now_us += 250;
    std::string bytes = RandomCommand(&m, listener.instance_id(), now_us);
    const bool mutate = !m.OneIn(4);
    if (mutate) bytes = Mutated(&m, bytes);
    SCOPED_TRACE(fuzz::Trace(seed, i, bytes));

    const Verdict expected = Reference(bytes);
    DaemonCommand command;
    CommandRejection why = CommandRejection::kWrongSize;
    std::string error;
    const bool ok = ParseCommandMessage(bytes.empty() ? nullptr : bytes.data(), bytes.size(),
                                        &command, &why, &error);
    ASSERT_EQ(ok, expected.accepted) << "ParseCommandMessage says " << (ok ? "valid" : error);
    if (ok) {
      EXPECT_EQ(command.kind, expected.command.kind);
      if (command.kind == DaemonCommandKind::kMode) {
        EXPECT_EQ(command.mode, expected.command.mode);
      }
      EXPECT_EQ(command.nonce, expected.command.nonce);
      EXPECT_EQ(command.utime, expected.command.utime);
      EXPECT_EQ(command.instance_id, expected.command.instance_id);
      EXPECT_EQ(command.is_signed, expected.command.is_signed);
      if (mutate) ++mutated_accepted;
    } else {
      EXPECT_EQ(why, expected.why) << error;
      EXPECT_FALSE(error.empty());
    }

    // The listener: every message counted once, under the first failing
    // rule: MAC, instance (signed), window, instance (unsigned), nonce.
    bool accept = expected.accepted;
    CommandRejection refusal = expected.why;
    const DaemonCommand& c = expected.command;
    auto refuse = [&](CommandRejection reason) {
      if (accept) {
        accept = false;
        refusal = reason;
      }
    };
    if (accept && c.is_signed) {
      const auto mac = ReferenceMac(auth.key, bytes);
      if (std::memcmp(mac.data(), bytes.data() + 33, 32) != 0) refuse(CommandRejection::kBadMac);
      if (c.instance_id != listener.instance_id()) refuse(CommandRejection::kWrongInstance);
      if (now_us - c.utime < 0 || now_us - c.utime > kWindowUs) refuse(CommandRejection::kStale);
    }
    if (accept && c.instance_id != 0 && c.instance_id != listener.instance_id()) {
      refuse(CommandRejection::kWrongInstance);
    }
    if (accept) {
      std::erase_if(live_nonces, [&](const auto& e) { return now_us - e.second > kWindowUs; });
      if (live_nonces.count(c.nonce) != 0) {
        refuse(CommandRejection::kDuplicateNonce);
      } else if (live_nonces.size() >= static_cast<size_t>(CommandListener::kNonceCacheSize)) {
        refuse(CommandRejection::kDuplicateNonce);
        ++cache_full;
      }
    }
    listener.HandleMessage(bytes.empty() ? nullptr : bytes.data(), bytes.size(), now_us);
    if (accept) {
      ++accepted;
      live_nonces[c.nonce] = now_us;
      CalibratorMode mode = CalibratorMode::kRls;
      EXPECT_EQ(listener.TakeReset(), expected.command.kind == DaemonCommandKind::kReset);
      EXPECT_EQ(listener.TakeSave(), expected.command.kind == DaemonCommandKind::kSave);
      EXPECT_EQ(listener.TakeMode(&mode), expected.command.kind == DaemonCommandKind::kMode);
      if (expected.command.kind == DaemonCommandKind::kMode) {
        EXPECT_EQ(mode, expected.command.mode);
      }
      EXPECT_EQ(listener.last_nonce(), expected.command.nonce);
    } else {
      ++rejected;
      ++by_reason[static_cast<size_t>(refusal)];
      CalibratorMode mode = CalibratorMode::kRls;
      EXPECT_FALSE(listener.TakeReset()) << "a rejected message acted";
      EXPECT_FALSE(listener.TakeSave()) << "a rejected message acted";
      EXPECT_FALSE(listener.TakeMode(&mode)) << "a rejected message acted";
    }
    ASSERT_EQ(listener.accepted(), accepted);
    ASSERT_EQ(listener.rejected(), rejected);
    for (int r = 0; r < kCommandRejectionCount; ++r) {
      ASSERT_EQ(listener.rejected(static_cast<CommandRejection>(r)), by_reason[static_cast<size_t>(r)])
          << ToString(static_cast<CommandRejection>(r));
    }
    if (HasFailure()) break;
  }
  // Both outcomes exercised, and some mutations stayed valid (e.g. in utime).
  EXPECT_GT(accepted, 100u);
  EXPECT_GT(rejected, 100u);
  EXPECT_GT(mutated_accepted, 0u);
  EXPECT_GT(cache_full, 0u) << "the nonce cache never filled";
  for (int r = 0; r < kCommandRejectionCount; ++r) {
    if (static_cast<CommandRejection>(r) == CommandRejection::kNotLocal) continue;  // kernel's
    EXPECT_GT(by_reason[static_cast<size_t>(r)], 0u) << ToString(static_cast<CommandRejection>(r));
  }
  // One line per accepted command; rejections: ten per reason, then every 1000th.
  EXPECT_LE(log.size(), accepted + kCommandRejectionCount * 10 + rejected / 1000 + kCommandRejectionCount);
}

}  // namespace
}  // namespace compassd
