// The libgpiod-backed driver on a real chip (gpio-sim on a laptop: `modprobe gpio-sim` and a configfs bank).
// Skipped visibly where /dev/gpiochip0 does not exist (these CI machines). CAIRN_GPIOCHIP selects another chip,
// CAIRN_GPIO_OUT / CAIRN_GPIO_IN the line offsets (defaults 0 and 1).
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdlib>
#include <string>

#include "cairn/gpiod/gpio_outputs.hpp"
#include "cairn/gpiod/gpiod_gpio.hpp"
#include "cairn/gpiod/libgpiod_chip.hpp"
#include "cairn/clock/monotonic_clock.hpp"

namespace cairn::gpiod {
namespace {

std::string env_or(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::string(v) : std::string(fallback);
}

TEST(GpiodRealChip, RequestsLinesTogglesAnOutputAndReadsEdgesWithoutBlocking) {
  const std::string chip_path = env_or("CAIRN_GPIOCHIP", "/dev/gpiochip0");
  if (access(chip_path.c_str(), R_OK | W_OK) != 0) {
    GTEST_SKIP() << chip_path << " does not exist or is not accessible: no GPIO chip here "
                 << "(load gpio-sim and create a bank to run this test)";
  }
  LibgpiodChip chip;
  GpiodConfig cfg;
  cfg.chip = chip_path;
  cfg.consumer = "cairn-test";
  cfg.outputs = {{static_cast<std::uint32_t>(std::stoul(env_or("CAIRN_GPIO_OUT", "0"))), false}};
  cfg.inputs = {static_cast<std::uint32_t>(std::stoul(env_or("CAIRN_GPIO_IN", "1")))};
  GpiodGpio gpio(cfg, chip);
  ASSERT_EQ(gpio.init(), Status::kOk) << "could not request the lines on " << chip_path;
  cairn::clock::MonotonicClock clock;
  TriggerPulse pulse(gpio, 0, Duration::microseconds(100), clock);
  ASSERT_EQ(pulse.fire(), Status::kOk);
  (void)clock.sleep_until(clock.now() + Duration::microseconds(200));
  ASSERT_EQ(pulse.poll(), Status::kOk);
  EXPECT_FALSE(pulse.high());
  EXPECT_EQ(gpio.counters().writes, 2u);
  EXPECT_GE(gpio.input_fd(0), 0);
  std::array<hal::GpioEdge, 16> edges{};
  std::size_t n = 0;
  const Timestamp before = clock.now();
  EXPECT_EQ(gpio.read_edges(edges, n), Status::kOk);
  EXPECT_LT(clock.now() - before, Duration::milliseconds(50)) << "reading edges must not block";
  for (std::size_t i = 0; i < n; ++i) EXPECT_LE(edges[i].time, clock.now()) << "kernel stamps are CLOCK_MONOTONIC";
}

}  // namespace
}  // namespace cairn::gpiod
