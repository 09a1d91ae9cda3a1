#include "estimators/bayesian_optimization_proposal.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>
#include <vector>

#include "estimators/expected_improvement.h"

namespace glimpse {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The candidates' address (the "trajectory" field) in the kEstimator stream, block =
// iteration; the estimator's own draws use 0x424F0001u and 0x424F0003u.
constexpr uint32_t kCandidateStream = 0x424F0002u;

// Compass searches stop when the step falls below this (unit box).
constexpr double kMinPatternStep = 1e-6;

// Maximises f over the unit box from x (value fx) by compass search: try +-step along
// each axis, move on the first improvement, halve the step when none improves.
template <typename F>
double CompassSearch(const F& f, Eigen::VectorXd* x, double fx, double step,
                     int max_evaluations) {
  const int d = static_cast<int>(x->size());
  Eigen::VectorXd y(d);
  int evaluations = 0;
  while (step >= kMinPatternStep && evaluations < max_evaluations) {
    bool improved = false;
    for (int k = 0; k < d && !improved && evaluations < max_evaluations; ++k)
      for (const double sign : {1.0, -1.0}) {
        const double v = std::clamp((*x)(k) + sign * step, 0.0, 1.0);
        if (v == (*x)(k)) continue;
        y = *x;
        y(k) = v;
        const double fy = f(y);
        ++evaluations;
        if (fy > fx) {
          *x = y;
          fx = fy;
          improved = true;
          break;
        }
        if (evaluations >= max_evaluations) break;
      }
    if (!improved) step *= 0.5;
  }
  return fx;
}

}  // namespace

namespace internal {

Eigen::MatrixXd LatinHypercube(const RandomStream& rng, uint32_t stream, uint32_t block,
                               int m, int d) {
  Eigen::MatrixXd u(m, d);
  std::vector<std::pair<double, int>> keys(m);
  std::vector<double> offset(m);
  for (int k = 0; k < d; ++k) {
    for (int i = 0; i < m; ++i) {
      const auto draw = rng.Uniforms(stream, block, static_cast<uint32_t>(k * m + i));
      keys[i] = {draw[0], i};
      offset[i] = draw[1];
    }
    std::sort(keys.begin(), keys.end());  // a random permutation of the strata
    for (int r = 0; r < m; ++r) {
      const int i = keys[r].second;
      u(i, k) = (r + offset[i]) / m;
    }
  }
  return u;
}

std::optional<Proposal> ProposeNext(const BayesianOptimization::Options& o,
                                    const RandomStream& rng, uint32_t iteration,
                                    const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                    const Eigen::VectorXd& noise_var,
                                    const Eigen::VectorXd* previous_recommendation,
                                    GaussianProcess* gp) {
  const int d = static_cast<int>(x.cols());
  std::optional<GaussianProcess::Hyperparameters> warm;
  if (gp->fitted() && gp->dim() == d) warm = gp->hyperparameters();
  if (!gp->Fit(x, y, noise_var, warm ? &*warm : nullptr)) return std::nullopt;
  const double out_std = gp->output_std();
  const double step = std::min(0.1, 0.5 * std::pow(o.candidates, -1.0 / d));

  const Eigen::MatrixXd candidates =
      LatinHypercube(rng, kCandidateStream, iteration, o.candidates, d);
  Eigen::VectorXd c_mean, c_var, x_mean;
  gp->Predict(candidates, &c_mean, &c_var);
  gp->Predict(x, &x_mean, nullptr);

  // The recommendation: the best posterior mean over the evaluated points, the
  // candidates and the previous recommendation, refined.
  Proposal p;
  Eigen::Index i_best = 0, c_best = 0;
  const double incumbent = x_mean.maxCoeff(&i_best);
  p.recommendation = x.row(i_best).transpose();
  p.recommendation_mean = incumbent;
  if (c_mean.maxCoeff(&c_best) > p.recommendation_mean) {
    p.recommendation = candidates.row(c_best).transpose();
    p.recommendation_mean = c_mean(c_best);
  }
  if (previous_recommendation != nullptr && previous_recommendation->size() == d) {
    const double m = gp->PredictMean(*previous_recommendation);
    if (m > p.recommendation_mean) {
      p.recommendation = *previous_recommendation;
      p.recommendation_mean = m;
    }
  }
  p.recommendation_mean =
      CompassSearch([&](const Eigen::VectorXd& u) { return gp->PredictMean(u); },
                    &p.recommendation, p.recommendation_mean, step, o.refine_evaluations);

  // The acquisition, in standardised units.
  const bool ei =
      o.acquisition == BayesianOptimization::Acquisition::kExpectedImprovement;
  const double log_out_std = std::log(out_std);
  auto log_ei = [&](double mean, double var) {
    return LogExpectedImprovement(mean, std::sqrt(var), incumbent) - log_out_std;
  };
  auto acquisition = [&](double mean, double var) {
    return ei ? log_ei(mean, var) : (mean + o.kappa * std::sqrt(var)) / out_std;
  };
  const int count = static_cast<int>(candidates.rows());
  std::vector<double> score(count);
  p.log_max_ei = -kInf;
  for (int c = 0; c < count; ++c) {
    score[c] = acquisition(c_mean(c), c_var(c));
    p.log_max_ei = std::max(p.log_max_ei, ei ? score[c] : log_ei(c_mean(c), c_var(c)));
  }
  std::vector<int> order(count);
  std::iota(order.begin(), order.end(), 0);
  const int refined = std::min(o.refine_candidates, count);
  std::partial_sort(order.begin(), order.begin() + std::max(refined, 1), order.end(),
                    [&](int a, int b) {
                      return score[a] > score[b] || (score[a] == score[b] && a < b);
                    });
  p.next = candidates.row(order[0]).transpose();
  double next_score = score[order[0]];
  for (int r = 0; r < refined; ++r) {
    Eigen::VectorXd u = candidates.row(order[r]).transpose();
    const double s = CompassSearch(
        [&](const Eigen::VectorXd& v) {
          const GaussianProcess::Prediction q = gp->Predict(v);
          return acquisition(q.mean, q.variance);
        },
        &u, score[order[r]], step, o.refine_evaluations);
    if (s > next_score) {
      next_score = s;
      p.next = u;
    }
  }
  if (ei) {
    p.log_max_ei = std::max(p.log_max_ei, next_score);
  } else {
    const GaussianProcess::Prediction q = gp->Predict(p.next);
    p.log_max_ei = std::max(p.log_max_ei, log_ei(q.mean, q.variance));
  }
  return p;
}

}  // namespace internal

}  // namespace glimpse
