// Counter-based random streams: every draw is addressed, none is sequential.
//
// A uniform is a pure function of (seed, purpose, trajectory, step, index, lane),
// computed by the Philox4x32-10 bijection (Random123, Salmon et al. 2011): the four
// address words are the counter, and (seed, purpose) mixed by SplitMix64 is the key. Nothing depends on
// the order in which draws are made, so results are bit-identical for any thread
// count, and the same draw can be reused across candidate parameters (common random
// numbers): the Monte Carlo marginal keys its detection draws by obstacle identity, so
// two nearby cones see the same "was obstacle 7 noticed at step 120" outcomes.
//
//   RandomStream detection(seed, RandomStream::Purpose::kDetection);
//   double u = detection.Uniform(trajectory, step, obstacle);  // in (0, 1)
#pragma once

#include <Random123/philox.h>

#include <array>
#include <cmath>
#include <numbers>
#include <cstdint>

namespace glimpse {

class RandomStream {
 public:
  enum class Purpose : uint32_t {
    kLayout = 1,       // obstacle layouts
    kDetection = 2,    // detection outcomes while simulating
    kActionNoise = 3,  // action noise while simulating
    kMarginal = 4,     // Monte Carlo draws of the likelihood engine
    kEstimator = 5,    // estimators' own sampling
    kPolicy = 6,       // a learned policy's own sampling (diffusion noise)
  };

  RandomStream(uint64_t seed, Purpose purpose) {
    const uint64_t k = Mix(seed ^ Mix(static_cast<uint64_t>(purpose)));
    key_ = {{static_cast<uint32_t>(k), static_cast<uint32_t>(k >> 32)}};
  }

  // Four independent uniforms in (0, 1) for one address.
  std::array<double, 4> Uniforms(uint32_t trajectory, uint32_t step, uint32_t index,
                                 uint32_t lane = 0) const {
    const r123::Philox4x32::ctr_type counter = {{trajectory, step, index, lane}};
    const auto bits = r123::Philox4x32()(counter, key_);
    std::array<double, 4> out;
    for (int i = 0; i < 4; ++i) out[i] = (static_cast<double>(bits[i]) + 0.5) * kTwoToMinus32;
    return out;
  }

  double Uniform(uint32_t trajectory, uint32_t step, uint32_t index, uint32_t lane = 0) const {
    return Uniforms(trajectory, step, index, lane)[0];
  }

  // Four independent standard normals for one address: Box-Muller on the uniform pairs
  // (u0, u1) and (u2, u3).
  std::array<double, 4> Normals(uint32_t trajectory, uint32_t step, uint32_t index,
                                uint32_t lane = 0) const {
    const auto u = Uniforms(trajectory, step, index, lane);
    const double r0 = std::sqrt(-2.0 * std::log(u[0])), r1 = std::sqrt(-2.0 * std::log(u[2]));
    const double a0 = 2.0 * std::numbers::pi * u[1], a1 = 2.0 * std::numbers::pi * u[3];
    return {r0 * std::cos(a0), r0 * std::sin(a0), r1 * std::cos(a1), r1 * std::sin(a1)};
  }

  // SplitMix64's finaliser: distinct inputs give unrelated 64-bit outputs. Also what
  // seeds generators that are not counter-based (LibTorch's) from (seed, address).
  static uint64_t Mix(uint64_t z) {
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }

 private:
  static constexpr double kTwoToMinus32 = 1.0 / 4294967296.0;
  r123::Philox4x32::key_type key_;
};

}  // namespace glimpse
