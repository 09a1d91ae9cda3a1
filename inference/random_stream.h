// Counter-based random streams: every draw is addressed, none is sequential.
//
// A uniform is a pure function of (seed, purpose, trajectory, step, index), computed
// by the Philox4x32-10 bijection (Random123, Salmon et al. 2011). Nothing depends on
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
  };

  RandomStream(uint64_t seed, Purpose purpose)
      : key_{{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32)}},
        purpose_(static_cast<uint32_t>(purpose)) {}

  // Four independent uniforms in (0, 1) for one address.
  std::array<double, 4> Uniforms(uint32_t trajectory, uint32_t step, uint32_t index) const {
    const r123::Philox4x32::ctr_type counter = {{trajectory, step, index, purpose_}};
    const auto bits = r123::Philox4x32()(counter, key_);
    std::array<double, 4> out;
    for (int i = 0; i < 4; ++i) out[i] = (static_cast<double>(bits[i]) + 0.5) * kTwoToMinus32;
    return out;
  }

  double Uniform(uint32_t trajectory, uint32_t step, uint32_t index) const {
    return Uniforms(trajectory, step, index)[0];
  }

 private:
  static constexpr double kTwoToMinus32 = 1.0 / 4294967296.0;
  r123::Philox4x32::key_type key_;
  uint32_t purpose_;
};

}  // namespace glimpse
