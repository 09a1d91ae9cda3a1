#include "models/observation_model.h"

#include <cmath>
#include <stdexcept>

#include "models/detection.h"
#include "models/error_text.h"

namespace glimpse {

ObservationModel::ObservationModel(std::shared_ptr<const ObservationSpace> space)
    : space_(std::move(space)) {
  if (!space_) throw std::invalid_argument("ObservationModel: null observation space");
  parameters_ = space_->parameters();
  parameters_.push_back(DetectionParameter());
}

bool ObservationModel::MayDetect(const SensedObstacle& o, std::span<const double> lower,
                                 std::span<const double> upper) const {
  const size_t n = parameters_.size() - 1;
  if (upper[n] <= 0.0) return false;
  return space_->MayIntersect(o, lower.first(n), upper.first(n));
}

std::unique_ptr<DetectionFunction> ObservationModel::Bind(
    std::span<const double> params) const {
  if (params.size() != parameters_.size())
    throw std::invalid_argument("observation model expects " +
                                std::to_string(parameters_.size()) + " parameters, got " +
                                std::to_string(params.size()));
  for (size_t i = 0; i < params.size(); ++i)
    if (!std::isfinite(params[i]))
      throw std::invalid_argument(parameters_[i].name + " is not finite");
  const double p_obs = params.back();
  if (!(p_obs >= 0.0 && p_obs <= 1.0))
    throw std::invalid_argument("p_obs = " + ShownNumber(p_obs) + "; must be in [0, 1]");
  return std::make_unique<DetectionFunction>(
      space_->Bind(params.first(params.size() - 1)), p_obs);
}

}  // namespace glimpse
