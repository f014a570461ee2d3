// Rng: counter-based random streams (Philox4x32-10), one per env.
//
// A stream is keyed by (seed, stream id); its n-th block of four 32-bit words is a pure function
// philox(key, counter = n). Envs draw only from their own stream (stream id = env index), so
// results do not depend on the thread count, the block size or the order envs are stepped in.
// The whole state is (seed, stream, counter, index): four integers, saved in checkpoints.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace curricullm {

// One Philox4x32-10 block for a 64-bit key and a 128-bit counter (c0 lowest word).
std::array<uint32_t, 4> philox4x32(uint64_t key, uint32_t c0, uint32_t c1, uint32_t c2,
                                   uint32_t c3);

// Deterministic seed mixing (SplitMix64 over the parts): distinct parts give unrelated seeds.
// Where a run derives the seeds of its parts (candidates, evaluations, resumed envs).
uint64_t derive_seed(uint64_t seed, uint64_t a, uint64_t b, uint64_t c);
// Purposes (first part) of the seeds a run derives: its candidates' training, their evaluation,
// the final evaluation, the learning curve, and the env streams of a resumed training.
enum SeedPurpose : uint64_t {
  kSeedTrain = 1,
  kSeedEval = 2,
  kSeedFinal = 3,
  kSeedCurve = 4,
  kSeedResume = 5
};

struct RngState {
  uint64_t seed = 0;
  uint64_t stream = 0;
  uint64_t counter = 0;  // next block to generate
  uint32_t index = 4;    // next word of the current block (4 = block used up)
};

class Rng {
 public:
  Rng() = default;
  Rng(uint64_t seed, uint64_t stream) { state_.seed = seed, state_.stream = stream; }
  explicit Rng(const RngState& state) : state_(state) { refill_current(); }

  uint32_t next_u32() {
    if (state_.index >= 4) {
      block_ = philox4x32(state_.seed, static_cast<uint32_t>(state_.counter),
                          static_cast<uint32_t>(state_.counter >> 32),
                          static_cast<uint32_t>(state_.stream),
                          static_cast<uint32_t>(state_.stream >> 32));
      ++state_.counter;
      state_.index = 0;
    }
    return block_[state_.index++];
  }
  // Uniform in [0, 1) with 24 random bits (exactly representable floats).
  float uniform() { return static_cast<float>(next_u32() >> 8) * (1.0f / 16777216.0f); }
  float uniform(float lo, float hi) { return lo + (hi - lo) * uniform(); }
  // Uniform in [0, 1) as a double with 53 random bits.
  double uniform_double() {
    uint64_t hi = next_u32(), lo = next_u32();
    return static_cast<double>(((hi << 32) | lo) >> 11) * (1.0 / 9007199254740992.0);
  }
  // Standard normal (Box-Muller on two uniforms; one value per call, so the state stays simple).
  float normal() {
    double u1 = 1.0 - uniform_double();  // (0, 1]
    double u2 = uniform_double();
    return static_cast<float>(std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2));
  }
  // Uniform integer in [0, n), n > 0 (multiply-shift; bias below 2^-32 * n).
  uint32_t below(uint32_t n) {
    return static_cast<uint32_t>((static_cast<uint64_t>(next_u32()) * n) >> 32);
  }

  const RngState& state() const { return state_; }

 private:
  void refill_current() {
    if (state_.index < 4) {
      uint64_t c = state_.counter - 1;
      block_ = philox4x32(state_.seed, static_cast<uint32_t>(c), static_cast<uint32_t>(c >> 32),
                          static_cast<uint32_t>(state_.stream),
                          static_cast<uint32_t>(state_.stream >> 32));
    }
  }
  RngState state_;
  std::array<uint32_t, 4> block_{};
};

}  // namespace curricullm
