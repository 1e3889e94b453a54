// Command-channel validation: valid commands act once, garbage of every kind
// is ignored and counted (run under ASan/UBSan in the sanitizer build).
#include "lcm/command_listener.h"

#include <cstring>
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
  const size_t length_at = 24;  // hash, utime, nonce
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
      // Mutations that only touch utime/nonce yield valid commands: skip them.
      if (std::memcmp(bytes.data() + 24, valid.data() + 24, valid.size() - 24) == 0) continue;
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
  EXPECT_LE(log_.size(), 10u + fed / 1000u);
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
