#pragma once
/// @file rng.hpp
/// Small, fast, portable random streams with a plain exportable state (xoshiro256**, seeded by
/// splitmix64). No global RNG anywhere: each stream is derived from a job seed and a stream index.

#include <array>
#include <cstdint>

namespace ehatune {

/// splitmix64 step: advances `state` and returns the next output.
[[nodiscard]] constexpr std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// xoshiro256** generator. Its whole state is `state()`, restorable bit for bit.
class Rng {
 public:
  using State = std::array<std::uint64_t, 4>;

  /// Stream `stream` of seed `seed`: independent streams for different (seed, stream) pairs.
  Rng(std::uint64_t seed, std::uint64_t stream);
  explicit Rng(const State& state) : s_(state) {}

  [[nodiscard]] std::uint64_t next();
  /// Uniform in [0, 1) with 53 random bits.
  [[nodiscard]] double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  [[nodiscard]] double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

  [[nodiscard]] const State& state() const { return s_; }

 private:
  State s_;
};

}  // namespace ehatune
