#include "daemon/wakeup.h"

#include <poll.h>

#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

namespace compassd {
namespace {

TEST(WakeupTest, TimesOutWhenNotNotified) {
  Wakeup wakeup;
  EXPECT_FALSE(wakeup.Wait(0));
  EXPECT_FALSE(wakeup.Wait(5));
  EXPECT_FALSE(wakeup.Consume());
}

TEST(WakeupTest, NotificationBeforeTheWaitIsNotLost) {
  Wakeup wakeup;
  wakeup.Notify();
  EXPECT_TRUE(wakeup.Wait(-1));  // returns at once
  EXPECT_FALSE(wakeup.Wait(0));  // consumed
}

TEST(WakeupTest, SeveralNotificationsWakeOnce) {
  Wakeup wakeup;
  for (int i = 0; i < 5; ++i) wakeup.Notify();
  EXPECT_TRUE(wakeup.Wait(0));
  EXPECT_FALSE(wakeup.Wait(0));
}

TEST(WakeupTest, WakesAWaitingThread) {
  Wakeup wakeup;
  std::atomic<bool> woke{false};
  std::thread waiter([&] { woke = wakeup.Wait(10'000); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  wakeup.Notify();
  waiter.join();
  EXPECT_TRUE(woke.load());
}

TEST(WakeupTest, DescriptorPollsReadableWhileNotified) {
  Wakeup wakeup;
  pollfd pfd{wakeup.fd(), POLLIN, 0};
  EXPECT_EQ(::poll(&pfd, 1, 0), 0);
  wakeup.Notify();
  EXPECT_EQ(::poll(&pfd, 1, 0), 1);
  EXPECT_TRUE(wakeup.Consume());
  EXPECT_EQ(::poll(&pfd, 1, 0), 0);
}

}  // namespace
}  // namespace compassd
