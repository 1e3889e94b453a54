// The command listener's cost per command on its own thread (issue 14):
// CommandListener::HandleMessage for a typical 80-byte "save" command,
//   BM_UnsignedLocal        the "local" path: parse, nonce cache
//   BM_SignedAccepted       "authenticated": + HMAC-SHA-256 verification,
//                           instance, window (a fresh nonce each time)
//   BM_SignedBadMac         a forgery: parse + HMAC, refused (the cost an
//                           attacker on the LAN can make the listener pay
//                           per datagram; its log line is rate-limited)
//   BM_HmacOnly             VerifyCommandEncoding alone
// The nonce cache is kept from filling by advancing the clock past the
// window every 200 commands (cache: 256 entries). Ratios to BM_UnsignedLocal
// are what to read; run:
//   build/test/bench/command_auth_benchmark --benchmark_repetitions=3
// or, for instruction counts that a busy machine does not disturb (Ir of
// HandleMessage divided by its call count, both in callgrind_annotate
// --tree=caller --inclusive=yes):
//   valgrind --tool=callgrind
//     --toggle-collect='compassd::CommandListener::HandleMessage(void const*, unsigned long, long)'
//     build/test/bench/command_auth_benchmark --benchmark_filter='^BM_SignedAccepted$'
//     --benchmark_min_time=0.02
// (one command line).
#include <cstring>
#include <vector>

#include <benchmark/benchmark.h>

#include "compassd/command_t.hpp"
#include "lcm/command_auth.h"
#include "lcm/command_listener.h"

namespace compassd {
namespace {

constexpr int64_t kWindowUs = 10'000'000;

CommandKey Key() {
  CommandKey key{};
  for (size_t i = 0; i < key.size(); ++i) key[i] = static_cast<uint8_t>(i * 13 + 1);
  return key;
}

std::vector<uint8_t> Encode(int64_t nonce, int64_t instance, int64_t utime, const CommandKey* key) {
  command_t msg{};
  msg.utime = utime;
  msg.nonce = nonce;
  msg.instance_id = instance;
  msg.auth = key != nullptr ? command_t::AUTH_HMAC_SHA256 : command_t::AUTH_NONE;
  msg.command = "save";
  msg.argument = "";
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  if (key != nullptr) SignCommandEncoding(*key, bytes.data(), bytes.size());
  return bytes;
}

CommandAuthOptions Authenticated() {
  CommandAuthOptions auth;
  auth.policy = CommandPolicy::kAuthenticated;
  auth.has_key = true;
  auth.key = Key();
  auth.window_us = kWindowUs;
  return auth;
}

void Run(benchmark::State& state, bool sign, bool forge) {
  CommandListener listener([](const std::string&) {}, {},
                           sign ? Authenticated() : CommandAuthOptions{}, true);
  const CommandKey key = Key();
  CommandKey wrong = key;
  wrong[0] ^= 1;
  // Pre-built messages (encoding and signing are the sender's cost).
  std::vector<std::vector<uint8_t>> messages;
  int64_t now_us = 1'000'000'000;
  for (int i = 0; i < 200; ++i) {
    messages.push_back(Encode(1000 + i, listener.instance_id(), now_us,
                              sign ? (forge ? &wrong : &key) : nullptr));
  }
  size_t i = 0;
  for (auto _ : state) {
    listener.HandleMessage(messages[i].data(), messages[i].size(), now_us);
    if (++i == messages.size()) {
      // Let the nonces expire, and re-sign for the new time stamp.
      state.PauseTiming();
      i = 0;
      now_us += kWindowUs + 1;
      for (int k = 0; k < 200; ++k) {
        messages[static_cast<size_t>(k)] = Encode(1000 + k, listener.instance_id(), now_us,
                                                  sign ? (forge ? &wrong : &key) : nullptr);
      }
      state.ResumeTiming();
    }
    (void)listener.TakeSave();
  }
  state.counters["accepted"] = static_cast<double>(listener.accepted());
  state.counters["rejected"] = static_cast<double>(listener.rejected());
}

void BM_UnsignedLocal(benchmark::State& state) { Run(state, false, false); }
void BM_SignedAccepted(benchmark::State& state) { Run(state, true, false); }
void BM_SignedBadMac(benchmark::State& state) { Run(state, true, true); }

void BM_HmacOnly(benchmark::State& state) {
  InitCommandCrypto();
  const CommandKey key = Key();
  const std::vector<uint8_t> message = Encode(7, 9, 11, &key);
  for (auto _ : state) {
    benchmark::DoNotOptimize(VerifyCommandEncoding(key, message.data(), message.size()));
  }
}

BENCHMARK(BM_UnsignedLocal);
BENCHMARK(BM_SignedAccepted);
BENCHMARK(BM_SignedBadMac);
BENCHMARK(BM_HmacOnly);

}  // namespace
}  // namespace compassd

BENCHMARK_MAIN();
