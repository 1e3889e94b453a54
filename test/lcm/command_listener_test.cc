// Command-channel validation: valid commands act once, garbage of every kind
// is ignored and counted (run under ASan/UBSan in the sanitizer build).
#include "lcm/command_listener.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "compassd/command_t.hpp"
#include "compassd/heading_t.hpp"

namespace compassd {
namespace {

std::vector<uint8_t> Encode(const std::string& command, const std::string& argument,
                            int64_t nonce) {
  command_t msg{};
  msg.utime = 1700000000000000;
  msg.nonce = nonce;
  msg.command = command;
  msg.argument = argument;
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  return bytes;
}

class CommandListenerTest : public ::testing::Test {
 protected:
  CommandListener listener_{[this](const std::string& line) { log_.push_back(line); }};
  std::vector<std::string> log_;

  void Feed(const std::vector<uint8_t>& bytes) { listener_.HandleMessage(bytes.data(), bytes.size()); }
};

TEST_F(CommandListenerTest, ResetIsDeliveredOnce) {
  Feed(Encode("reset", "", 11));
  EXPECT_EQ(listener_.accepted(), 1u);
  EXPECT_EQ(listener_.last_nonce(), 11);
  EXPECT_TRUE(listener_.TakeReset());
  EXPECT_FALSE(listener_.TakeReset());
  EXPECT_FALSE(listener_.TakeSave());
  ASSERT_EQ(log_.size(), 1u);
  EXPECT_NE(log_[0].find("reset"), std::string::npos);
}

TEST_F(CommandListenerTest, SaveAndMode) {
  Feed(Encode("save", "", 1));
  Feed(Encode("mode", "buffered", 2));
  EXPECT_TRUE(listener_.TakeSave());
  CalibratorMode mode = CalibratorMode::kRls;
  EXPECT_TRUE(listener_.TakeMode(&mode));
  EXPECT_EQ(mode, CalibratorMode::kBuffered);
  EXPECT_FALSE(listener_.TakeMode(&mode));
  EXPECT_EQ(listener_.accepted(), 2u);
  EXPECT_EQ(listener_.rejected(), 0u);
}

TEST_F(CommandListenerTest, HandlerSeesEveryAcceptedCommand) {
  std::vector<DaemonCommand> seen;
  CommandListener listener([](const std::string&) {},
                           [&seen](const DaemonCommand& c) { seen.push_back(c); });
  auto bytes = Encode("mode", "rls", 5);
  listener.HandleMessage(bytes.data(), bytes.size());
  bytes = Encode("bogus", "", 6);
  listener.HandleMessage(bytes.data(), bytes.size());
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_EQ(seen[0].kind, DaemonCommandKind::kMode);
  EXPECT_EQ(seen[0].mode, CalibratorMode::kRls);
  EXPECT_EQ(seen[0].nonce, 5);
}

TEST_F(CommandListenerTest, UnknownCommandIgnoredAndCounted) {
  Feed(Encode("format_disk", "", 3));
  Feed(Encode("RESET", "", 4));  // commands are lower case
  EXPECT_EQ(listener_.accepted(), 0u);
  EXPECT_EQ(listener_.rejected(CommandRejection::kUnknownCommand), 2u);
  EXPECT_FALSE(listener_.TakeReset());
  ASSERT_FALSE(log_.empty());
  EXPECT_NE(log_[0].find("unknown command \"format_disk\""), std::string::npos) << log_[0];
}

TEST_F(CommandListenerTest, BadArgumentsIgnored) {
  Feed(Encode("mode", "fast", 1));
  Feed(Encode("mode", "", 2));
  Feed(Encode("reset", "now", 3));
  EXPECT_EQ(listener_.rejected(CommandRejection::kBadArgument), 3u);
  EXPECT_EQ(listener_.accepted(), 0u);
  CalibratorMode mode;
  EXPECT_FALSE(listener_.TakeMode(&mode));
  EXPECT_FALSE(listener_.TakeReset());
}

TEST_F(CommandListenerTest, DuplicateAndZeroNoncesIgnored) {
  Feed(Encode("save", "", 77));
  Feed(Encode("save", "", 77));
  Feed(Encode("reset", "", 0));
  EXPECT_EQ(listener_.accepted(), 1u);
  EXPECT_EQ(listener_.rejected(CommandRejection::kDuplicateNonce), 2u);
  EXPECT_FALSE(listener_.TakeReset());
}

TEST_F(CommandListenerTest, WrongFingerprintIgnored) {
  heading_t heading{};  // another type on the command channel
  std::vector<uint8_t> bytes(static_cast<size_t>(heading.getEncodedSize()));
  heading.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  Feed(bytes);
  auto cmd = Encode("reset", "", 9);
  cmd[3] ^= 0x01;  // a different version of command_t
  Feed(cmd);
  EXPECT_EQ(listener_.rejected(CommandRejection::kWrongFingerprint), 2u);
  EXPECT_EQ(listener_.accepted(), 0u);
}

TEST_F(CommandListenerTest, EveryTruncationAndExtensionIgnored) {
  const auto valid = Encode("mode", "buffered", 123);
  for (size_t n = 0; n < valid.size(); ++n) {
    std::vector<uint8_t> cut(valid.begin(), valid.begin() + static_cast<long>(n));
    listener_.HandleMessage(cut.empty() ? nullptr : cut.data(), cut.size());
  }
  auto longer = valid;
  longer.push_back(0);
  Feed(longer);
  EXPECT_EQ(listener_.accepted(), 0u);
  EXPECT_EQ(listener_.rejected(), valid.size() + 1);
  EXPECT_GT(listener_.rejected(CommandRejection::kWrongSize), 0u);
  EXPECT_GT(listener_.rejected(CommandRejection::kMalformed), 0u);
}

TEST_F(CommandListenerTest, HostileStringLengthsIgnored) {
  // The lcm-gen 1.3.1 decoder would read SIZE_MAX bytes for length 0 and
  // trust a negative one: these must be caught before it runs.
  auto valid = Encode("reset", "", 5);
  const size_t length_at = 65;  // hash, utime, nonce, instance_id, auth, mac
  for (uint32_t length : {0u, 0xffffffffu, 0x80000000u, 1000u, 7u}) {
    auto bytes = valid;
    bytes[length_at + 0] = static_cast<uint8_t>(length >> 24);
    bytes[length_at + 1] = static_cast<uint8_t>(length >> 16);
    bytes[length_at + 2] = static_cast<uint8_t>(length >> 8);
    bytes[length_at + 3] = static_cast<uint8_t>(length);
    Feed(bytes);
  }
  auto no_nul = valid;
  no_nul[length_at + 4 + 5] = 'x';  // "reset" without its NUL
  Feed(no_nul);
  auto control = valid;
  control[length_at + 4] = '\n';
  Feed(control);
  EXPECT_EQ(listener_.accepted(), 0u);
  EXPECT_EQ(listener_.rejected(), 7u);
  EXPECT_FALSE(listener_.TakeReset());
}

TEST_F(CommandListenerTest, TooLongStringIgnored) {
  Feed(Encode(std::string(CommandListener::kMaxStringChars + 1, 'r'), "", 1));
  Feed(Encode("reset", std::string(400, 'a'), 2));
  EXPECT_EQ(listener_.rejected(CommandRejection::kMalformed), 2u);
}

TEST_F(CommandListenerTest, RandomBytesAndMutationsNeverAct) {
  std::mt19937 random(20261213);
  const auto valid = Encode("save", "", 1);
  uint64_t fed = 0;
  for (int i = 0; i < 20000; ++i) {
    std::vector<uint8_t> bytes;
    if (i % 2 == 0) {  // random bytes, random length
      bytes.resize(random() % 700);
      for (auto& b : bytes) b = static_cast<uint8_t>(random());
    } else {  // a valid message with the fingerprint intact and 1–4 bytes flipped after it
      bytes = valid;
      const int flips = 1 + static_cast<int>(random() % 4);
      for (int f = 0; f < flips; ++f) {
        bytes[8 + random() % (bytes.size() - 8)] ^= static_cast<uint8_t>(1 + random() % 255);
      }
      // Mutations that only touch utime/nonce yield valid commands, and so
      // does auth 0 -> 1 whatever the MAC (a "signed" command from this
      // host, whose MAC the "local" policy does not check): skip them.
      const bool strings_and_instance_kept =
          std::memcmp(bytes.data() + 24, valid.data() + 24, 8) == 0 &&
          std::memcmp(bytes.data() + 65, valid.data() + 65, valid.size() - 65) == 0;
      const bool mac_kept = std::memcmp(bytes.data() + 33, valid.data() + 33, 32) == 0;
      if (strings_and_instance_kept && (bytes[32] == 1 || (bytes[32] == 0 && mac_kept))) continue;
    }
    ++fed;
    Feed(bytes);
  }
  EXPECT_EQ(listener_.rejected(), fed);
  // A mutated string may spell "reset"/"mode" only by astronomically rare
  // chance; none of these can be a valid, accepted command.
  EXPECT_EQ(listener_.accepted(), 0u);
  EXPECT_FALSE(listener_.TakeSave());
  // The log is rate-limited: ten lines, then every 1000th.
  EXPECT_LE(log_.size(), 10u * kCommandRejectionCount + fed / 1000u + kCommandRejectionCount);
}

// ---- authentication (issue 14) ---------------------------------------------

CommandKey KeyOf(uint8_t seed) {
  CommandKey key{};
  for (size_t i = 0; i < key.size(); ++i) key[i] = static_cast<uint8_t>(seed * 31 + i);
  return key;
}

std::vector<uint8_t> Signed(const CommandKey& key, const std::string& command, int64_t nonce,
                            int64_t instance_id, int64_t utime) {
  command_t msg{};
  msg.utime = utime;
  msg.nonce = nonce;
  msg.instance_id = instance_id;
  msg.auth = command_t::AUTH_HMAC_SHA256;
  msg.command = command;
  msg.argument = "";
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  SignCommandEncoding(key, bytes.data(), bytes.size());
  return bytes;
}

class AuthenticatedListenerTest : public ::testing::Test {
 protected:
  static constexpr int64_t kNow = 5'000'000'000;
  static CommandAuthOptions Auth() {
    CommandAuthOptions auth;
    auth.policy = CommandPolicy::kAuthenticated;
    auth.has_key = true;
    auth.key = KeyOf(3);
    auth.window_us = 10'000'000;
    return auth;
  }
  // origin unknown: as a command from the network (the kernel filter's
  // guarantee is tested with real sockets in command_auth_test.py).
  CommandListener listener_{[this](const std::string& line) { log_.push_back(line); }, {}, Auth(),
                            /*origin_is_local=*/false};
  std::vector<std::string> log_;
  void Feed(const std::vector<uint8_t>& bytes) {
    listener_.HandleMessage(bytes.data(), bytes.size(), kNow);
  }
};

TEST_F(AuthenticatedListenerTest, CorrectlySignedIsAccepted) {
  Feed(Signed(KeyOf(3), "reset", 41, listener_.instance_id(), kNow - 900'000));
  EXPECT_EQ(listener_.accepted(), 1u);
  EXPECT_TRUE(listener_.TakeReset());
}

TEST_F(AuthenticatedListenerTest, EveryForgeryIsRefusedUnderItsReason) {
  const int64_t id = listener_.instance_id();
  Feed(Encode("reset", "", 1));                                   // unsigned, from elsewhere
  Feed(Signed(KeyOf(4), "reset", 2, id, kNow));                   // another key
  Feed(Signed(KeyOf(3), "reset", 3, id + 1, kNow));               // another instance
  Feed(Signed(KeyOf(3), "reset", 4, id, kNow - 10'000'001));      // too old
  Feed(Signed(KeyOf(3), "reset", 5, id, kNow + 1));               // from the future
  auto tampered = Signed(KeyOf(3), "save", 6, id, kNow);
  tampered[20] ^= 1;  // the nonce changed after signing
  Feed(tampered);
  const auto good = Signed(KeyOf(3), "save", 7, id, kNow);
  Feed(good);
  Feed(good);  // the replay
  EXPECT_EQ(listener_.accepted(), 1u);
  EXPECT_EQ(listener_.rejected(CommandRejection::kNotLocal), 1u);
  EXPECT_EQ(listener_.rejected(CommandRejection::kBadMac), 2u);
  EXPECT_EQ(listener_.rejected(CommandRejection::kWrongInstance), 1u);
  EXPECT_EQ(listener_.rejected(CommandRejection::kStale), 2u);
  EXPECT_EQ(listener_.rejected(CommandRejection::kDuplicateNonce), 1u);
  EXPECT_EQ(listener_.rejected(), 7u);
  EXPECT_TRUE(listener_.TakeSave());
  EXPECT_FALSE(listener_.TakeReset());
  const CommandStatistics process = ProcessCommandStatistics();
  EXPECT_EQ(process.last_rejected_nonce, 7);
  EXPECT_EQ(process.last_rejection, static_cast<int>(CommandRejection::kDuplicateNonce));
  EXPECT_NE(DescribeRejection(CommandRejection::kBadMac).find("key"), std::string::npos);
}

TEST_F(AuthenticatedListenerTest, OldVersionIsNamed) {
  // compassd 0.1's command_t: fingerprint, utime, nonce, "reset", "".
  std::vector<uint8_t> old = {0xe6, 0xd2, 0xf3, 0x53, 0x65, 0x25, 0x42, 0xfa};
  for (int i = 0; i < 15; ++i) old.push_back(0);
  old.push_back(9);
  for (int b : {0, 0, 0, 6, int{'r'}, int{'e'}, int{'s'}, int{'e'}, int{'t'}, 0, 0, 0, 0, 1, 0}) {
    old.push_back(static_cast<uint8_t>(b));
  }
  Feed(old);
  EXPECT_EQ(listener_.rejected(CommandRejection::kOldVersion), 1u);
  ASSERT_FALSE(log_.empty());
  EXPECT_NE(log_.back().find("version 1"), std::string::npos) << log_.back();
}

TEST(CommandListenerPolicy, LocalPolicyAcceptsUnsignedFromTheHostOnly) {
  CommandListener local([](const std::string&) {}, {}, CommandAuthOptions{}, true);
  const auto reset = Encode("reset", "", 8);
  local.HandleMessage(reset.data(), reset.size());
  EXPECT_EQ(local.accepted(), 1u);
  CommandListener unknown([](const std::string&) {}, {}, CommandAuthOptions{}, false);
  unknown.HandleMessage(reset.data(), reset.size());
  EXPECT_EQ(unknown.rejected(CommandRejection::kNotLocal), 1u);
}

TEST(CommandListenerPolicy, NoKeyRefusesSignedCommands) {
  CommandAuthOptions auth;
  auth.policy = CommandPolicy::kAuthenticated;
  CommandListener listener([](const std::string&) {}, {}, auth, true);
  const auto bytes = Signed(KeyOf(3), "reset", 12, listener.instance_id(), 1);
  listener.HandleMessage(bytes.data(), bytes.size(), 2);
  EXPECT_EQ(listener.rejected(CommandRejection::kBadMac), 1u);
}

TEST(CommandListenerPolicy, InstanceIdsDifferPerStart) {
  CommandListener a([](const std::string&) {});
  CommandListener b([](const std::string&) {});
  EXPECT_NE(a.instance_id(), 0);
  EXPECT_NE(a.instance_id(), b.instance_id());
}

TEST(CommandKeyFile, CreateReadAndExplainFailures) {
  char dir_template[] = "/tmp/compassd-key-XXXXXX";
  ASSERT_NE(::mkdtemp(dir_template), nullptr);
  const std::string dir = dir_template;
  const std::string path = dir + "/command.key";
  std::string note;
  std::string error;
  CommandKey key{};
  EXPECT_FALSE(ReadCommandKeyFile(path, &key, &error));
  EXPECT_NE(error.find(path), std::string::npos) << error;
  EXPECT_NE(error.find("create-key"), std::string::npos) << error;
  ASSERT_TRUE(CreateCommandKeyFile(path, "root", false, &note, &error)) << error;
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
  ASSERT_TRUE(ReadCommandKeyFile(path, &key, &error)) << error;
  CommandKey again{};
  ASSERT_TRUE(CreateCommandKeyFile(path, "root", false, &note, &error));  // kept
  EXPECT_NE(note.find("left as it is"), std::string::npos);
  ASSERT_TRUE(ReadCommandKeyFile(path, &again, &error));
  EXPECT_EQ(key, again);
  ASSERT_TRUE(CreateCommandKeyFile(path, "root", true, &note, &error));  // rotated
  ASSERT_TRUE(ReadCommandKeyFile(path, &again, &error));
  EXPECT_NE(key, again);
  std::ofstream(path) << "not hex\n";
  EXPECT_FALSE(ReadCommandKeyFile(path, &key, &error));
  EXPECT_NE(error.find("64 hexadecimal digits"), std::string::npos) << error;
  std::ofstream(path) << "missing";
  EXPECT_FALSE(ReadCommandKeyFile(path, &key, &error));
  EXPECT_NE(error.find("LoadCredential"), std::string::npos) << error;
  if (::geteuid() != 0) {  // root reads anything: EACCES only for others
    ::chmod(path.c_str(), 0);
    EXPECT_FALSE(ReadCommandKeyFile(path, &key, &error));
    EXPECT_NE(error.find("group"), std::string::npos) << error;
  }
  ::unlink(path.c_str());
  ::rmdir(dir.c_str());
}

TEST(CommandListenerLcm, BadUrlNamesTheUrlAndTheFix) {
  try {
    CommandListener listener("bogus://nowhere", "COMPASS_COMMAND");
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bogus://nowhere"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("udpm://"), std::string::npos) << e.what();
  }
}

TEST(CommandListenerLcm, BadChannelRejected) {
  EXPECT_THROW(CommandListener("memq://", "has space"), std::runtime_error);
  EXPECT_THROW(CommandListener("memq://", ""), std::runtime_error);
}

TEST(CommandListenerLcm, StartsAndStopsOnMemq) {
  CommandListener listener("memq://", "COMPASS_COMMAND", [](const std::string&) {});
  listener.Start();
  listener.Start();  // idempotent
  listener.Stop();
  listener.Stop();
  EXPECT_EQ(listener.accepted(), 0u);
}

}  // namespace
}  // namespace compassd
