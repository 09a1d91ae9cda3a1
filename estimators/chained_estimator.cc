#include "estimators/chained_estimator.h"

namespace glimpse {

EstimateResult ChainedEstimator::DoEstimate(const EstimationProblem& problem,
                                            const EstimatorOptions& options) const {
  const EstimateResult a = first_->Estimate(problem, options);
  if (a.summary.evaluations >= options.max_evaluations) {  // no budget left for stage 2
    EstimateResult out = a;
    out.summary.message = first_->name() + ": " + a.summary.message + "; " + second_->name() +
                          " not run: the budget was spent";
    out.summary.termination = TerminationType::kMaxEvaluations;
    return out;
  }
  EstimationProblem next = problem;
  next.start = a.params;
  EstimatorOptions rest = options;
  rest.max_evaluations = options.max_evaluations - a.summary.evaluations;
  EstimateResult b = second_->Estimate(next, rest);
  // The second stage starts from the first's estimate; keep the first's if the second
  // somehow ends lower (it cannot for the exact stages, but a noisy one could).
  const bool kept_first = !(b.log_likelihood >= a.log_likelihood);
  EstimateResult out = kept_first ? a : b;
  EstimatorSummary& s = out.summary;
  s = b.summary;
  s.initial_value = a.summary.initial_value;
  s.final_value = out.log_likelihood;
  s.evaluations = a.summary.evaluations + b.summary.evaluations;
  s.non_finite_evaluations = a.summary.non_finite_evaluations + b.summary.non_finite_evaluations;
  s.iterations = a.summary.iterations + b.summary.iterations;
  s.trace = a.summary.trace;
  for (TracePoint p : b.summary.trace) {
    p.evaluations += a.summary.evaluations;
    s.trace.push_back(p);
  }
  s.message = first_->name() + ": " + a.summary.message + "; then " + second_->name() + ": " +
              b.summary.message;
  if (kept_first)
    s.message += "; " + second_->name() + " ended lower, so " + first_->name() +
                 "'s estimate is kept";
  return out;
}

}  // namespace glimpse
