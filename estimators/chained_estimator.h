// Two estimators in sequence: the first's estimate is the second's start, as in
// `--estimator cem+profile` (a global search, then an exact local finish). The
// Summary adds up evaluations and time and concatenates the traces; its termination
// is the second stage's.
#pragma once

#include <memory>

#include "estimators/estimator.h"

namespace glimpse {

class ChainedEstimator final : public Estimator {
 public:
  ChainedEstimator(std::unique_ptr<Estimator> first, std::unique_ptr<Estimator> second)
      : first_(std::move(first)), second_(std::move(second)) {}

  std::string name() const override { return first_->name() + "+" + second_->name(); }
  bool uses_gradient() const override {
    return first_->uses_gradient() || second_->uses_gradient();
  }
  bool tolerates_noise() const override {
    return first_->tolerates_noise() && second_->tolerates_noise();
  }
  bool needs_likelihood() const override {
    return first_->needs_likelihood() || second_->needs_likelihood();
  }

 private:
  EstimateResult DoEstimate(const EstimationProblem& problem,
                            const EstimatorOptions& options) const override;
  std::unique_ptr<Estimator> first_, second_;
};

}  // namespace glimpse
