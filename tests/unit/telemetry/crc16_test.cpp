// CRC-16/CCITT-FALSE (requirement TLM-04).
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "cairn/telemetry/crc16.hpp"

namespace cairn::telemetry {
namespace {

std::span<const std::uint8_t> bytes_of(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

// Bit-by-bit reference straight from the definition (poly 0x1021, MSB first), independent of the table.
std::uint16_t crc_bitwise(std::span<const std::uint8_t> data) {
  std::uint16_t crc = 0xFFFF;
  for (const std::uint8_t byte : data) {
    for (int bit = 7; bit >= 0; --bit) {
      const bool in = ((byte >> bit) & 1) != 0;
      const bool top = (crc & 0x8000) != 0;
      crc = static_cast<std::uint16_t>(crc << 1);
      if (in != top) crc ^= 0x1021;
    }
  }
  return crc;
}

TEST(Crc16CcittFalse, MatchesTheCatalogueCheckValue) {
  EXPECT_EQ(crc16_ccitt_false(bytes_of("123456789")), 0x29B1);
  static_assert(crc16_ccitt_false(std::span<const std::uint8_t>{}) == 0xFFFF, "init value, no final xor");
}

TEST(Crc16CcittFalse, TableAgreesWithTheBitwiseDefinition) {
  std::array<std::uint8_t, 257> data{};
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<std::uint8_t>(i * 37 + 11);
  for (std::size_t n = 0; n <= data.size(); n += 13) {
    EXPECT_EQ(crc16_ccitt_false(std::span(data).first(n)), crc_bitwise(std::span(data).first(n))) << n;
  }
}

TEST(Crc16CcittFalse, CanBeContinuedAcrossChunks) {
  const auto all = bytes_of("cairn telemetry packet");
  const std::uint16_t head = crc16_ccitt_false(all.first(7));
  EXPECT_EQ(crc16_ccitt_false(all.subspan(7), head), crc16_ccitt_false(all));
}

}  // namespace
}  // namespace cairn::telemetry
