// Every vector kernel table this build has and this CPU runs (simd.hpp) gives the scalar reference's result bit
// for bit: random, saturated and near-threshold images, widths that are and are not multiples of the vector
// widths, the smallest images a kernel accepts, every position with the minimal border. Each image lives in a
// buffer of exactly its size, so that a read past the border fails under AddressSanitizer.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "cairn/vision/matching.hpp"
#include "cairn/vision/orb_descriptor.hpp"
#include "cairn/vision/simd.hpp"

namespace cairn::vision {
namespace {

using simd::Kernels;

enum class Pattern { kUniform, kBinary, kNearFlat, kBrightSpots, kDarkSpots, kBlocks };
constexpr Pattern kPatterns[] = {Pattern::kUniform,     Pattern::kBinary,    Pattern::kNearFlat,
                                 Pattern::kBrightSpots, Pattern::kDarkSpots, Pattern::kBlocks};

const char* name(Pattern p) {
  switch (p) {
    case Pattern::kUniform: return "uniform";
    case Pattern::kBinary: return "binary 0/255";
    case Pattern::kNearFlat: return "near flat";
    case Pattern::kBrightSpots: return "bright spots on 0";
    case Pattern::kDarkSpots: return "dark spots on 255";
    case Pattern::kBlocks: return "blocks";
  }
  return "?";
}

struct Image {
  std::int32_t width = 0;
  std::int32_t height = 0;
  std::vector<std::uint8_t> pixels;  // exactly width * height
  [[nodiscard]] const std::uint8_t* at(std::int32_t x, std::int32_t y) const {
    return pixels.data() + static_cast<std::ptrdiff_t>(y) * width + x;
  }
};

Image make_image(std::int32_t w, std::int32_t h, Pattern pattern, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> small(-25, 25);
  std::uniform_int_distribution<int> percent(0, 99);
  Image img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * static_cast<std::size_t>(h))};
  const int block_value[4] = {byte(rng), byte(rng), byte(rng), byte(rng)};
  const int bw = 3 + static_cast<int>(seed % 7);
  for (std::int32_t y = 0; y < h; ++y) {
    for (std::int32_t x = 0; x < w; ++x) {
      int v = 0;
      switch (pattern) {
        case Pattern::kUniform: v = byte(rng); break;
        case Pattern::kBinary: v = byte(rng) < 128 ? 0 : 255; break;
        case Pattern::kNearFlat: v = 128 + small(rng); break;
        case Pattern::kBrightSpots: v = percent(rng) < 12 ? 255 : 0; break;
        case Pattern::kDarkSpots: v = percent(rng) < 12 ? 0 : 255; break;
        case Pattern::kBlocks: v = block_value[((x / bw) + 2 * (y / (bw + 1))) % 4]; break;
      }
      img.pixels[static_cast<std::size_t>(y * w + x)] = static_cast<std::uint8_t>(v);
    }
  }
  return img;
}

// The vector tables to check, each against the scalar reference (the first of available_kernels()).
std::vector<const Kernels*> vector_tables() {
  std::vector<const Kernels*> out;
  for (const Kernels* k : simd::available_kernels()) {
    if (k->isa != SimdIsa::kScalar) out.push_back(k);
  }
  return out;
}

#define REQUIRE_VECTOR_TABLES(tables)                                                                   \
  const std::vector<const Kernels*> tables = vector_tables();                                           \
  if (tables.empty()) GTEST_SKIP() << "this build has no vector kernel table (only the scalar reference)"

const std::vector<std::int32_t> kWidths = {7, 8, 9, 10, 11, 15, 16, 17, 22, 23, 31, 32, 33, 37, 38, 39,
                                           40, 41, 47, 48, 63, 64, 65, 70, 71, 97, 129, 200, 752};

TEST(SimdKernels, TheScalarTableIsTheReferenceAndAutoIsTheWidestAvailable) {
  const auto all = simd::available_kernels();
  ASSERT_FALSE(all.empty());
  EXPECT_EQ(all.front(), &simd::scalar_kernels());
  EXPECT_EQ(&simd::kernels(SimdMode::kScalar), &simd::scalar_kernels());
  EXPECT_EQ(&simd::kernels(SimdMode::kAuto), all.back());
#if defined(__x86_64__) || defined(__aarch64__)
  EXPECT_GE(all.size(), 2u) << "x86-64 has SSE2 and aarch64 NEON in every CPU";
#endif
  for (const Kernels* k : all) std::printf("[ measure  ] kernel table: %s\n", simd_isa_name(k->isa));
}

TEST(SimdKernels, TheSse2ModeNamesTheSse2TableWhereTheBuildHasIt) {
#if defined(__x86_64__)
  ASSERT_TRUE(simd::has_table(SimdMode::kSse2));
  EXPECT_EQ(simd::kernels(SimdMode::kSse2).isa, SimdIsa::kSse2);
  const auto all = simd::available_kernels();
  EXPECT_NE(std::find(all.begin(), all.end(), &simd::kernels(SimdMode::kSse2)), all.end());
#else
  EXPECT_FALSE(simd::has_table(SimdMode::kSse2));
  EXPECT_EQ(&simd::kernels(SimdMode::kSse2), &simd::scalar_kernels());
#endif
  EXPECT_TRUE(simd::has_table(SimdMode::kAuto));
  EXPECT_TRUE(simd::has_table(SimdMode::kScalar));
}

TEST(SimdKernels, BinomialRowMatchesTheScalarReferenceAtEveryWidth) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  for (const Kernels* k : tables) {
    for (std::int32_t w = 1; w <= 80; ++w) {
      for (Pattern p : kPatterns) {
        const Image img = make_image(w, 1, p, static_cast<std::uint64_t>(w));
        std::vector<std::uint16_t> expected(static_cast<std::size_t>(w));
        std::vector<std::uint16_t> got(static_cast<std::size_t>(w));
        ref.binomial_row(img.pixels.data(), w, expected.data());
        k->binomial_row(img.pixels.data(), w, got.data());
        ASSERT_EQ(got, expected) << simd_isa_name(k->isa) << " width " << w << " " << name(p);
      }
    }
  }
}

TEST(SimdKernels, BinomialColumnMatchesTheScalarReferenceUpToTheLargestSum) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int> tap(0, 16 * 255);  // a row sum of binomial_row
  for (const Kernels* k : tables) {
    for (std::int32_t w = 1; w <= 80; ++w) {
      for (int variant = 0; variant < 3; ++variant) {
        std::vector<std::vector<std::uint16_t>> rows(5, std::vector<std::uint16_t>(static_cast<std::size_t>(w)));
        for (auto& r : rows) {
          for (auto& v : r) v = static_cast<std::uint16_t>(variant == 0 ? tap(rng) : (variant == 1 ? 16 * 255 : 0));
        }
        const std::uint16_t* ptrs[5] = {rows[0].data(), rows[1].data(), rows[2].data(), rows[3].data(),
                                        rows[4].data()};
        std::vector<std::uint8_t> expected(static_cast<std::size_t>(w));
        std::vector<std::uint8_t> got(static_cast<std::size_t>(w));
        ref.binomial_column(ptrs, w, expected.data());
        k->binomial_column(ptrs, w, got.data());
        ASSERT_EQ(got, expected) << simd_isa_name(k->isa) << " width " << w << " variant " << variant;
      }
    }
  }
}

TEST(SimdKernels, DecimationMatchesTheScalarReferenceAtEveryWidth) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  for (const Kernels* k : tables) {
    for (std::int32_t w = 2; w <= 160; ++w) {
      const Image img = make_image(w, 1, Pattern::kUniform, static_cast<std::uint64_t>(w));
      std::vector<std::uint8_t> expected(static_cast<std::size_t>(w / 2));
      std::vector<std::uint8_t> got(static_cast<std::size_t>(w / 2));
      ref.decimate_row(img.pixels.data(), w / 2, expected.data());
      k->decimate_row(img.pixels.data(), w / 2, got.data());
      ASSERT_EQ(got, expected) << simd_isa_name(k->isa) << " width " << w;
    }
  }
}

TEST(SimdKernels, FastRowFindsTheScalarCornersAndScoresAtEveryThreshold) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  long corners = 0;
  for (const Kernels* k : tables) {
    for (std::int32_t w : kWidths) {
      for (Pattern p : kPatterns) {
        const Image img = make_image(w, 7, p, static_cast<std::uint64_t>(w) * 7 + static_cast<std::uint64_t>(p));
        for (std::int32_t t : {1, 2, 7, 12, 20, 33, 60, 100, 127, 128, 200, 253, 254}) {
          // Row 3 with the smallest border (3) and a few other spans, including empty and one-pixel ones.
          for (const auto& [x0, x1] : {std::pair{3, w - 3}, std::pair{4, w - 5}, std::pair{3, 4}, std::pair{5, 5}}) {
            if (x1 < x0 || x0 < 3 || x1 > w - 3) continue;
            std::vector<std::uint8_t> s_ref(static_cast<std::size_t>(w), 0);
            std::vector<std::uint8_t> s_got(static_cast<std::size_t>(w), 0);
            std::vector<std::int16_t> xs_ref(static_cast<std::size_t>(w));
            std::vector<std::int16_t> xs_got(static_cast<std::size_t>(w));
            const std::int32_t n_ref = ref.fast_row(img.at(0, 3), w, x0, x1, t, s_ref.data(), xs_ref.data());
            const std::int32_t n_got = k->fast_row(img.at(0, 3), w, x0, x1, t, s_got.data(), xs_got.data());
            ASSERT_EQ(n_got, n_ref) << simd_isa_name(k->isa) << " width " << w << " " << name(p) << " t " << t
                                    << " x " << x0 << ".." << x1;
            xs_ref.resize(static_cast<std::size_t>(n_ref));
            xs_got.resize(static_cast<std::size_t>(n_got));
            ASSERT_EQ(xs_got, xs_ref) << simd_isa_name(k->isa) << " width " << w << " " << name(p) << " t " << t;
            ASSERT_EQ(s_got, s_ref) << simd_isa_name(k->isa) << " width " << w << " " << name(p) << " t " << t;
            corners += n_ref;
          }
        }
      }
    }
  }
  std::printf("[ measure  ] %ld corners compared\n", corners);
  EXPECT_GT(corners, 1000) << "the images must hold corners for the comparison to mean something";
}

// Every pixel of every image at which a window kernel may run (border = what it needs).
template <typename F>
void for_each_position(std::int32_t border, F&& f) {
  for (std::int32_t w : kWidths) {
    if (w > 200) continue;
    const std::int32_t h = 2 * border + 3;
    for (Pattern p : kPatterns) {
      const Image img = make_image(w, h, p, static_cast<std::uint64_t>(w) * 13 + static_cast<std::uint64_t>(p));
      for (std::int32_t y = border; y < h - border; ++y) {
        for (std::int32_t x = border; x < w - border; ++x) {
          f(img, x, y, p);
          if (::testing::Test::HasFatalFailure()) return;  // the first difference says enough
        }
      }
    }
  }
}

TEST(SimdKernels, HarrisSumsMatchTheScalarReferenceAtEveryPosition) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  long positions = 0;
  for (const Kernels* k : tables) {
    for_each_position(4, [&](const Image& img, std::int32_t x, std::int32_t y, Pattern p) {
      const simd::HarrisSums e = ref.harris_sums(img.at(x, y), img.width);
      const simd::HarrisSums g = k->harris_sums(img.at(x, y), img.width);
      ASSERT_TRUE(g == e) << simd_isa_name(k->isa) << " at " << x << "," << y << " of " << img.width << " "
                          << name(p) << ": sxx " << g.sxx << " vs " << e.sxx << ", syy " << g.syy << " vs " << e.syy
                          << ", sxy " << g.sxy << " vs " << e.sxy;
      ++positions;
    });
  }
  EXPECT_GT(positions, 1000);
}

TEST(SimdKernels, RefinementSumsMatchTheScalarReferenceAtEveryPosition) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  for (const Kernels* k : tables) {
    for_each_position(5, [&](const Image& img, std::int32_t x, std::int32_t y, Pattern p) {
      const simd::RefineSums e = ref.refine_sums(img.at(x, y), img.width);
      const simd::RefineSums g = k->refine_sums(img.at(x, y), img.width);
      ASSERT_TRUE(g == e) << simd_isa_name(k->isa) << " at " << x << "," << y << " of " << img.width << " "
                          << name(p) << ": a " << g.a << "/" << e.a << " b " << g.b << "/" << e.b << " c " << g.c
                          << "/" << e.c << " bx " << g.bx << "/" << e.bx << " by " << g.by << "/" << e.by;
    });
  }
}

TEST(SimdKernels, CentroidMomentsMatchTheScalarReferenceAtEveryPosition) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  for (const Kernels* k : tables) {
    for_each_position(kPatchRadius, [&](const Image& img, std::int32_t x, std::int32_t y, Pattern p) {
      const CentroidMoments e = ref.centroid(img.at(x, y), img.width);
      const CentroidMoments g = k->centroid(img.at(x, y), img.width);
      ASSERT_TRUE(g == e) << simd_isa_name(k->isa) << " at " << x << "," << y << " of " << img.width << " "
                          << name(p) << ": m10 " << g.m10 << " vs " << e.m10 << ", m01 " << g.m01 << " vs " << e.m01;
    });
  }
}

TEST(SimdKernels, DescriptorsMatchTheScalarReferenceInEveryOrientationBin) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  for (const Kernels* k : tables) {
    // The smallest image a descriptor fits in (31 x 31, one position) and a wider one with every position.
    for (std::int32_t w : {2 * kPatchRadius + 1, 2 * kPatchRadius + 18}) {
      for (Pattern p : kPatterns) {
        const Image img = make_image(w, 2 * kPatchRadius + 1, p, static_cast<std::uint64_t>(w) + 100);
        for (std::int32_t x = kPatchRadius; x < w - kPatchRadius; ++x) {
          for (std::int32_t bin = 0; bin < kOrientationBins; ++bin) {
            std::uint64_t e[4] = {};
            std::uint64_t g[4] = {};
            ref.describe(img.at(x, kPatchRadius), w, bin, e);
            k->describe(img.at(x, kPatchRadius), w, bin, g);
            for (int i = 0; i < 4; ++i) {
              ASSERT_EQ(g[i], e[i]) << simd_isa_name(k->isa) << " word " << i << " bin " << bin << " at x " << x
                                    << " of " << w << " " << name(p);
            }
          }
        }
      }
    }
  }
}

TEST(SimdKernels, HammingDistancesMatchTheScalarReferenceFromZeroTo256) {
  REQUIRE_VECTOR_TABLES(tables);
  const Kernels& ref = simd::scalar_kernels();
  std::mt19937_64 rng(21);
  constexpr std::int32_t kTrain = 70;  // not a multiple of any block or vector width
  std::vector<std::uint64_t> train(4 * kTrain);
  for (std::size_t i = 0; i < train.size(); ++i) {
    // Zero, all ones, single bits, sparse, dense and random words: distances over the whole 0..256 range.
    const std::size_t d = i / 4;
    train[i] = d == 0 ? 0 : (d == 1 ? ~0ULL : (d < 10 ? 1ULL << (rng() % 64) : (d % 3 == 0 ? rng() & rng() : rng())));
  }
  for (const Kernels* k : tables) {
    for (int q = 0; q < 40; ++q) {
      std::uint64_t query[4];
      for (auto& w : query) w = q == 0 ? 0 : (q == 1 ? ~0ULL : (q % 2 == 0 ? rng() | rng() : rng()));
      for (std::int32_t count : {0, 1, 7, 31, kTrain}) {
        std::vector<std::int32_t> expected(static_cast<std::size_t>(count) + 1, -1);
        std::vector<std::int32_t> got(static_cast<std::size_t>(count) + 1, -1);
        ref.hamming(query, train.data(), count, expected.data());
        k->hamming(query, train.data(), count, got.data());
        ASSERT_EQ(got, expected) << simd_isa_name(k->isa) << " query " << q << " count " << count;
      }
    }
    std::int32_t extremes[2] = {-1, -1};
    const std::uint64_t zero[4] = {0, 0, 0, 0};
    k->hamming(zero, train.data(), 2, extremes);
    EXPECT_EQ(extremes[0], 0);
    EXPECT_EQ(extremes[1], 256) << simd_isa_name(k->isa) << ": the largest distance must not wrap";
  }
}

TEST(SimdKernels, BestTwoAndBruteForceMatchingGiveTheScalarResultsWithEveryTable) {
  REQUIRE_VECTOR_TABLES(tables);
  std::mt19937_64 rng(5);
  std::vector<Descriptor256> query(90);
  std::vector<Descriptor256> train(130);
  for (auto& d : train) {
    for (auto& w : d.words) w = rng();
  }
  for (std::size_t i = 0; i < query.size(); ++i) {
    query[i] = train[(i * 7) % train.size()];
    query[i].words[i % 4] ^= rng() & rng() & rng();  // a few bits off its match
  }
  const std::span<const Descriptor256> q(query);
  const std::span<const Descriptor256> t(train);
  std::vector<Match> expected(query.size());
  std::vector<Match> got(query.size());
  const std::int32_t n_ref = match_brute_force(q, t, MatchConfig{64, 0.8F, true}, expected);
  EXPECT_GT(n_ref, 40);
  for (const Kernels* k : tables) {
    for (const Descriptor256& d : query) {
      const BestTwo e = best_two(d, t);
      const BestTwo g = best_two(d, t, *k);
      ASSERT_EQ(g.best_index, e.best_index);
      ASSERT_EQ(g.best, e.best);
      ASSERT_EQ(g.second, e.second);
    }
    const std::int32_t n = match_brute_force(q, t, MatchConfig{64, 0.8F, true}, got, *k);
    ASSERT_EQ(n, n_ref) << simd_isa_name(k->isa);
    for (std::int32_t i = 0; i < n; ++i) {
      EXPECT_EQ(got[static_cast<std::size_t>(i)].query, expected[static_cast<std::size_t>(i)].query);
      EXPECT_EQ(got[static_cast<std::size_t>(i)].train, expected[static_cast<std::size_t>(i)].train);
      EXPECT_EQ(got[static_cast<std::size_t>(i)].distance, expected[static_cast<std::size_t>(i)].distance);
    }
  }
}

}  // namespace
}  // namespace cairn::vision
