// libFuzzer harness: the command channel (lcm/command_listener.h). The
// first input byte picks how the rest is used:
//   even: the bytes as received on the channel (fingerprint included);
//   odd:  command_t's own fingerprint followed by the bytes, so that the
//         fuzzer explores the decoded command_t whole — every field lcm-gen
//         decodes, including any added to command_t.lcm later — instead of
//         stopping at the fingerprint check.
// Each message goes through ParseCommandMessage and through
// CommandListener::HandleMessage (counting, nonce memory, logging).
// Invariants: no crash, no UB, no exception; ParseCommandMessage rejects
// with a non-empty message; HandleMessage counts every message exactly once.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "compassd/command_t.hpp"
#include "fuzz_check.h"
#include "lcm/command_listener.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  std::vector<uint8_t> message;
  if ((data[0] & 1) != 0) {
    const uint64_t hash = static_cast<uint64_t>(compassd::command_t::getHash());
    for (int i = 7; i >= 0; --i) message.push_back(static_cast<uint8_t>(hash >> (8 * i)));
  }
  message.insert(message.end(), data + 1, data + size);
  compassd::DaemonCommand command;
  compassd::CommandRejection rejection = compassd::CommandRejection::kWrongSize;
  std::string error;
  if (!compassd::ParseCommandMessage(message.data(), message.size(), &command, &rejection,
                                     &error)) {
    FUZZ_CHECK(!error.empty(), "a rejection explains itself");
  }
  static compassd::CommandListener listener([](const std::string&) {});
  const compassd::CommandStatistics before = compassd::ProcessCommandStatistics();
  listener.HandleMessage(message.data(), message.size());
  const compassd::CommandStatistics after = compassd::ProcessCommandStatistics();
  FUZZ_CHECK(after.accepted + after.rejected == before.accepted + before.rejected + 1,
             "every message counted once");
  listener.TakeReset();
  listener.TakeSave();
  compassd::CalibratorMode mode;
  listener.TakeMode(&mode);
  return 0;
}
