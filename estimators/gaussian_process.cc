#include "estimators/gaussian_process.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <utility>
#include <vector>

#include "inference/random_stream.h"

namespace glimpse {
namespace {

constexpr double kSqrt5 = 2.23606797749978969641;
constexpr double kLog2Pi = 1.83787706640934548356;
constexpr double kInf = std::numeric_limits<double>::infinity();

// The random starts' address in the kEstimator stream: (kStartStream, start, group).
constexpr uint32_t kStartStream = 0x47500000u;  // "GP"
// Random starts are drawn log-uniformly from these ranges (narrower than the bounds:
// a start at a tiny length scale or a huge nugget wastes a local search).
constexpr double kStartMinLength = 0.05, kStartMaxLength = 2.0;
constexpr double kStartMinSignal = 0.2, kStartMaxSignal = 5.0;
constexpr double kStartMinNugget = 1e-8, kStartMaxNugget = 1e-1;
// A factorisation is accepted when every pivot L_ii^2 exceeds this fraction of the
// largest diagonal entry of K: a pivot near rounding level (an exact duplicate with
// no nugget) is as bad as a negative one.
constexpr double kMinRelativePivot = 1e-12;
// L-BFGS settings.
constexpr int kLbfgsMemory = 6;
constexpr double kGradientTolerance = 1e-5;
constexpr double kRelativeDecreaseTolerance = 1e-8;
constexpr double kMaxStep = 2.0;  // per coordinate and iteration, in log units
constexpr int kMaxBacktracks = 30;
constexpr double kArmijo = 1e-4;
// Points per block in the batch Predict (a 100-point model's block fits in L2).
constexpr int kPredictBlock = 256;

// Minimises f (value and gradient) over the box [lo, hi] from x by projected L-BFGS:
// coordinates at a bound whose gradient pushes outwards are held there, the rest take
// the L-BFGS direction, and each trial point of the backtracking Armijo line search is
// clamped into the box. Returns the final value (x updated), or a non-finite value if
// f(x0) is. Not the full L-BFGS-B of Byrd et al., but converges on a bound in a step.
// value(x) returns f(x) (+inf where undefined); gradient(g) fills the gradient at the
// point of the last value call.
template <typename Value, typename Gradient>
double MinimiseInBox(const Value& value, const Gradient& gradient,
                     const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                     Eigen::VectorXd* x, int max_iterations, int* evaluations) {
  const Eigen::Index n = x->size();
  *x = x->cwiseMax(lo).cwiseMin(hi);
  Eigen::VectorXd g(n), g_new(n), x_new(n), pg(n);
  double fx = value(*x);
  ++*evaluations;
  if (!std::isfinite(fx)) return fx;
  gradient(&g);
  std::vector<Eigen::VectorXd> s_hist, y_hist;
  std::vector<double> rho;
  auto clear = [&] {
    s_hist.clear();
    y_hist.clear();
    rho.clear();
  };
  for (int it = 0; it < max_iterations; ++it) {
    std::vector<bool> held(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      held[k] = ((*x)(k) <= lo(k) && g(k) > 0.0) || ((*x)(k) >= hi(k) && g(k) < 0.0);
      pg(k) = held[k] ? 0.0 : g(k);
    }
    if (pg.lpNorm<Eigen::Infinity>() < kGradientTolerance) break;
    // Two-loop recursion for d = -H pg.
    const int m = static_cast<int>(s_hist.size());
    Eigen::VectorXd q = pg;
    std::vector<double> a(m);
    for (int i = m - 1; i >= 0; --i) {
      a[i] = rho[i] * s_hist[i].dot(q);
      q -= a[i] * y_hist[i];
    }
    const double gamma =
        m > 0 ? s_hist.back().dot(y_hist.back()) / y_hist.back().squaredNorm()
              : 1.0 / std::max(1.0, pg.norm());
    Eigen::VectorXd r = gamma * q;
    for (int i = 0; i < m; ++i) r += s_hist[i] * (a[i] - rho[i] * y_hist[i].dot(r));
    Eigen::VectorXd d = -r;
    for (Eigen::Index k = 0; k < n; ++k)
      if (held[k]) d(k) = 0.0;
    if (!(pg.dot(d) < 0.0)) {  // not a descent direction: steepest descent, afresh
      clear();
      d = -pg / std::max(1.0, pg.norm());
    }
    const double longest = d.lpNorm<Eigen::Infinity>();
    if (longest > kMaxStep) d *= kMaxStep / longest;
    double t = 1.0, f_new = kInf;
    bool accepted = false;
    for (int ls = 0; ls < kMaxBacktracks; ++ls, t *= 0.5) {
      x_new = (*x + t * d).cwiseMax(lo).cwiseMin(hi);
      const double slope = g.dot(x_new - *x);
      if (!(slope < 0.0)) continue;
      f_new = value(x_new);
      ++*evaluations;
      if (std::isfinite(f_new) && f_new <= fx + kArmijo * slope) {
        gradient(&g_new);
        accepted = true;
        break;
      }
    }
    if (!accepted) break;
    const Eigen::VectorXd s = x_new - *x, y = g_new - g;
    const double sy = s.dot(y);
    if (sy > 1e-12 * s.norm() * y.norm()) {
      if (static_cast<int>(s_hist.size()) == kLbfgsMemory) {
        s_hist.erase(s_hist.begin());
        y_hist.erase(y_hist.begin());
        rho.erase(rho.begin());
      }
      s_hist.push_back(s);
      y_hist.push_back(y);
      rho.push_back(1.0 / sy);
    }
    const double decrease = fx - f_new;
    *x = x_new;
    g = g_new;
    fx = f_new;
    if (decrease <= kRelativeDecreaseTolerance * std::max(1.0, std::abs(fx))) break;
  }
  return fx;
}

}  // namespace

struct GaussianProcess::Factorisation {
  Eigen::LLT<Eigen::MatrixXd> llt;
  Eigen::MatrixXd k;       // signal + nugget + known noise (no jitter)
  Eigen::VectorXd alpha;   // K^-1 y_s
  Eigen::VectorXd pair_c;  // s2 (5/3)(1 + sqrt5 r) exp(-sqrt5 r), per pair (gradient)
  double jitter = 0.0;
  double log_marginal_likelihood = -kInf;
};

bool GaussianProcess::Options::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) { return *why = m, false; };
  if (starts < 0) return fail("starts = " + std::to_string(starts) + "; must be >= 0");
  if (local_searches < 1)
    return fail("local_searches = " + std::to_string(local_searches) + "; must be >= 1");
  if (max_lbfgs_iterations < 0)
    return fail("max_lbfgs_iterations = " + std::to_string(max_lbfgs_iterations) +
                "; must be >= 0");
  return true;
}

Eigen::VectorXd GaussianProcess::Hyperparameters::AsVector() const {
  Eigen::VectorXd v(size());
  v.head(log_length_scales.size()) = log_length_scales;
  v(size() - 2) = log_signal_variance;
  v(size() - 1) = log_nugget;
  return v;
}

GaussianProcess::Hyperparameters GaussianProcess::Hyperparameters::FromVector(
    const Eigen::VectorXd& v) {
  Hyperparameters h;
  const int d = static_cast<int>(v.size()) - 2;
  h.log_length_scales = v.head(d);
  h.log_signal_variance = v(d);
  h.log_nugget = v(d + 1);
  return h;
}

GaussianProcess::GaussianProcess(const Options& options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("gaussian_process: " + why);
}

GaussianProcess::Hyperparameters GaussianProcess::DefaultHyperparameters(int dim) {
  Hyperparameters h;
  h.log_length_scales = Eigen::VectorXd::Constant(dim, std::log(0.3));
  h.log_signal_variance = 0.0;
  h.log_nugget = std::log(1e-4);
  return h;
}

void GaussianProcess::SetInputs(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                                const Eigen::VectorXd& noise_var) {
  const Eigen::Index n = x.rows(), d = x.cols();
  if (n < 1 || d < 1)
    throw std::invalid_argument("gaussian_process: x is " + std::to_string(n) + " x " +
                                std::to_string(d) +
                                "; need at least one point and one "
                                "dimension");
  if (y.size() != n)
    throw std::invalid_argument("gaussian_process: y has " + std::to_string(y.size()) +
                                " entries for " + std::to_string(n) + " points");
  if (noise_var.size() != 0 && noise_var.size() != n)
    throw std::invalid_argument("gaussian_process: noise_var has " +
                                std::to_string(noise_var.size()) + " entries for " +
                                std::to_string(n) + " points (give n or none)");
  if (!x.allFinite()) throw std::invalid_argument("gaussian_process: x is not finite");
  if (!y.allFinite()) throw std::invalid_argument("gaussian_process: y is not finite");
  for (Eigen::Index i = 0; i < noise_var.size(); ++i)
    if (!(std::isfinite(noise_var(i)) && noise_var(i) >= 0.0))
      throw std::invalid_argument("gaussian_process: noise_var[" + std::to_string(i) +
                                  "] = " + std::to_string(noise_var(i)) +
                                  "; must be finite and >= 0");
  fitted_ = false;
  x_ = x.transpose();
  y_mean_ = y.mean();
  const double var = (y.array() - y_mean_).square().mean();
  y_std_ = std::sqrt(var);
  if (!(y_std_ > 1e-12 * std::max(1.0, std::abs(y_mean_)))) y_std_ = 1.0;
  y_s_ = (y.array() - y_mean_) / y_std_;
  noise_s_ = noise_var.size() == 0 ? Eigen::VectorXd::Zero(n)
                                   : Eigen::VectorXd(noise_var / (y_std_ * y_std_));
  sq_diff_.resize(d, n * (n - 1) / 2);
  Eigen::Index p = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j, ++p)
      sq_diff_.col(p) = (x_.col(i) - x_.col(j)).array().square();
}

bool GaussianProcess::Factorise(const Hyperparameters& h, Factorisation* f) const {
  const int n = size(), d = dim();
  const Eigen::VectorXd inv_l2 = (-2.0 * h.log_length_scales.array()).exp();
  const double s2 = std::exp(h.log_signal_variance);
  const double nugget = std::exp(h.log_nugget);
  f->k.resize(n, n);
  f->pair_c.resize(n * (n - 1) / 2);
  int p = 0;
  for (int i = 0; i < n; ++i) {
    f->k(i, i) = s2 + nugget + noise_s_(i);
    for (int j = i + 1; j < n; ++j, ++p) {
      const double* diff = sq_diff_.col(p).data();
      double r2 = 0.0;
      for (int k = 0; k < d; ++k) r2 += diff[k] * inv_l2(k);
      const double r = std::sqrt(r2);
      const double e = s2 * std::exp(-kSqrt5 * r);
      f->k(j, i) = f->k(i, j) = e * (1.0 + kSqrt5 * r + (5.0 / 3.0) * r2);
      f->pair_c(p) = e * (5.0 / 3.0) * (1.0 + kSqrt5 * r);
    }
  }
  if (!f->k.allFinite()) return false;
  const double max_diagonal = f->k.diagonal().maxCoeff();
  Eigen::MatrixXd kj;
  for (double jitter = 0.0; jitter <= kLastJitter * 1.0001;
       jitter = jitter == 0.0 ? kFirstJitter : jitter * 10.0) {
    kj = f->k;
    kj.diagonal().array() += jitter;
    f->llt.compute(kj);  // reads the lower half only
    if (f->llt.info() != Eigen::Success) continue;
    const Eigen::VectorXd pivots = f->llt.matrixLLT().diagonal();
    if (!(pivots.array().square().minCoeff() > kMinRelativePivot * max_diagonal))
      continue;
    f->jitter = jitter;
    f->alpha = f->llt.solve(y_s_);
    f->log_marginal_likelihood =
        -0.5 * y_s_.dot(f->alpha) - pivots.array().log().sum() - 0.5 * n * kLog2Pi;
    return std::isfinite(f->log_marginal_likelihood);
  }
  return false;
}

void GaussianProcess::Gradient(const Hyperparameters& h, const Factorisation& f,
                               Eigen::VectorXd* gradient) const {
  // d log p / d theta = tr((alpha alpha' - K^-1) dK/dtheta) / 2.
  const int n = size(), d = dim();
  Eigen::MatrixXd w = -f.llt.solve(Eigen::MatrixXd::Identity(n, n));
  w.noalias() += f.alpha * f.alpha.transpose();
  const Eigen::VectorXd inv_l2 = (-2.0 * h.log_length_scales.array()).exp();
  const double s2 = std::exp(h.log_signal_variance);
  const double nugget = std::exp(h.log_nugget);
  Eigen::VectorXd g_len = Eigen::VectorXd::Zero(d);
  double g_signal_pairs = 0.0;
  int p = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j, ++p) {
      const double wij = w(j, i);  // symmetric; each pair counts twice, halved
      g_signal_pairs += wij * f.k(j, i);
      const double c = wij * f.pair_c(p);
      const double* diff = sq_diff_.col(p).data();
      for (int k = 0; k < d; ++k) g_len(k) += c * diff[k];
    }
  gradient->resize(d + 2);
  gradient->head(d) = g_len.cwiseProduct(inv_l2);
  const double trace_w = w.diagonal().sum();
  (*gradient)(d) = 0.5 * s2 * trace_w + g_signal_pairs;
  (*gradient)(d + 1) = 0.5 * nugget * trace_w;
}

double GaussianProcess::LogMarginalLikelihood(const Hyperparameters& h,
                                              Eigen::VectorXd* gradient) const {
  if (x_.size() == 0)
    throw std::logic_error(
        "gaussian_process: LogMarginalLikelihood before Fit or SetData");
  if (h.log_length_scales.size() != dim())
    throw std::invalid_argument(
        "gaussian_process: " + std::to_string(h.log_length_scales.size()) +
        " length scales for dimension " + std::to_string(dim()));
  Factorisation f;
  if (!Factorise(h, &f)) return -kInf;
  if (gradient != nullptr) Gradient(h, f, gradient);
  return f.log_marginal_likelihood;
}

bool GaussianProcess::SetData(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                              const Eigen::VectorXd& noise_var,
                              const Hyperparameters& hyperparameters) {
  SetInputs(x, y, noise_var);
  if (hyperparameters.log_length_scales.size() != dim())
    throw std::invalid_argument(
        "gaussian_process: " + std::to_string(hyperparameters.log_length_scales.size()) +
        " length scales for dimension " + std::to_string(dim()));
  return Condition(hyperparameters);
}

bool GaussianProcess::Condition(const Hyperparameters& h) {
  Factorisation f;
  if (!Factorise(h, &f)) return false;
  hyperparameters_ = h;
  llt_ = std::move(f.llt);
  alpha_ = std::move(f.alpha);
  jitter_ = f.jitter;
  log_marginal_likelihood_ = f.log_marginal_likelihood;
  inv_l2_ = (-2.0 * h.log_length_scales.array()).exp();
  fitted_ = true;
  return true;
}

bool GaussianProcess::Fit(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                          const Eigen::VectorXd& noise_var,
                          const Hyperparameters* warm_start) {
  SetInputs(x, y, noise_var);
  const int d = dim(), m = d + 2;
  Eigen::VectorXd lo(m), hi(m);
  lo.head(d).setConstant(std::log(kMinLengthScale));
  hi.head(d).setConstant(std::log(kMaxLengthScale));
  lo(d) = std::log(kMinSignalVariance);
  hi(d) = std::log(kMaxSignalVariance);
  lo(d + 1) = std::log(kMinNugget);
  hi(d + 1) = std::log(kMaxNugget);

  std::vector<Eigen::VectorXd> starts;
  if (warm_start != nullptr && warm_start->log_length_scales.size() == d &&
      warm_start->AsVector().allFinite())
    starts.push_back(warm_start->AsVector());
  starts.push_back(DefaultHyperparameters(d).AsVector());
  const RandomStream rng(options_.seed, RandomStream::Purpose::kEstimator);
  auto log_uniform = [](double u, double a, double b) {
    return std::log(a) + u * (std::log(b) - std::log(a));
  };
  for (int s = 0; s < options_.starts; ++s) {
    Eigen::VectorXd theta(m);
    for (int k = 0; k < m; ++k) {
      const double u = rng.Uniforms(kStartStream, static_cast<uint32_t>(s),
                                    static_cast<uint32_t>(k / 4))[k % 4];
      if (k < d)
        theta(k) = log_uniform(u, kStartMinLength, kStartMaxLength);
      else if (k == d)
        theta(k) = log_uniform(u, kStartMinSignal, kStartMaxSignal);
      else
        theta(k) = log_uniform(u, kStartMinNugget, kStartMaxNugget);
    }
    starts.push_back(theta);
  }

  // Screen the starts by their marginal likelihood; search from the best few.
  std::vector<double> screen(starts.size());
  for (size_t s = 0; s < starts.size(); ++s) {
    starts[s] = starts[s].cwiseMax(lo).cwiseMin(hi);
    screen[s] = LogMarginalLikelihood(Hyperparameters::FromVector(starts[s]));
  }
  std::vector<size_t> order(starts.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return screen[a] > screen[b]; });

  // The negative log marginal likelihood; the gradient reuses the last factorisation.
  Factorisation last;
  Hyperparameters last_h;
  auto value = [&](const Eigen::VectorXd& theta) {
    last_h = Hyperparameters::FromVector(theta);
    return Factorise(last_h, &last) ? -last.log_marginal_likelihood : kInf;
  };
  auto gradient = [&](Eigen::VectorXd* g) {
    Gradient(last_h, last, g);
    *g = -*g;
  };
  double best = -kInf;
  Eigen::VectorXd best_theta;
  evaluations_ = static_cast<int>(starts.size());
  const int searches =
      std::min<int>(options_.local_searches, static_cast<int>(order.size()));
  for (int s = 0; s < searches; ++s) {
    if (!std::isfinite(screen[order[s]])) break;
    Eigen::VectorXd theta = starts[order[s]];
    const double lml = -MinimiseInBox(value, gradient, lo, hi, &theta,
                                      options_.max_lbfgs_iterations, &evaluations_);
    if (std::isfinite(lml) && lml > best) {
      best = lml;
      best_theta = theta;
    }
  }
  if (!std::isfinite(best)) return false;
  const Hyperparameters h = Hyperparameters::FromVector(best_theta);
  // The data are already set and standardised: condition on them directly.
  return Condition(h);
}

double GaussianProcess::KernelAt(const double* point, int column) const {
  const int d = dim();
  const double* xc = x_.col(column).data();
  double r2 = 0.0;
  for (int k = 0; k < d; ++k) {
    const double diff = point[k] - xc[k];
    r2 += diff * diff * inv_l2_(k);
  }
  const double r = std::sqrt(r2);
  return std::exp(hyperparameters_.log_signal_variance - kSqrt5 * r) *
         (1.0 + kSqrt5 * r + (5.0 / 3.0) * r2);
}

void GaussianProcess::KernelColumns(const Eigen::Ref<const Eigen::MatrixXd>& points,
                                    Eigen::MatrixXd* ks) const {
  // Column c holds k(points.row(c), x_i) for every i. Plain loops over local copies:
  // the compiler keeps the scales in registers.
  const int n = size(), d = dim(), count = static_cast<int>(points.rows());
  const double log_s2 = hyperparameters_.log_signal_variance;
  std::vector<double> point(d);
  const double* x = x_.data();
  const double* inv_l2 = inv_l2_.data();
  for (int c = 0; c < count; ++c) {
    for (int k = 0; k < d; ++k) point[k] = points(c, k);
    double* out = ks->col(c).data();
    for (int i = 0; i < n; ++i) {
      const double* xi = x + static_cast<Eigen::Index>(i) * d;
      double r2 = 0.0;
      for (int k = 0; k < d; ++k) {
        const double diff = point[k] - xi[k];
        r2 += diff * diff * inv_l2[k];
      }
      const double r = std::sqrt(r2);
      out[i] = std::exp(log_s2 - kSqrt5 * r) * (1.0 + kSqrt5 * r + (5.0 / 3.0) * r2);
    }
  }
}

void GaussianProcess::RequirePredictable(Eigen::Index point_dim) const {
  if (!fitted_)
    throw std::logic_error("gaussian_process: Predict before a successful Fit");
  if (point_dim != dim())
    throw std::invalid_argument("gaussian_process: point of dimension " +
                                std::to_string(point_dim) + "; the model has " +
                                std::to_string(dim()));
}

double GaussianProcess::PredictMean(const Eigen::VectorXd& point) const {
  RequirePredictable(point.size());
  double m = 0.0;
  for (int i = 0; i < size(); ++i) m += KernelAt(point.data(), i) * alpha_(i);
  return y_mean_ + y_std_ * m;
}

GaussianProcess::Prediction GaussianProcess::Predict(const Eigen::VectorXd& point) const {
  RequirePredictable(point.size());
  const int n = size();
  Eigen::VectorXd ks(n);
  for (int i = 0; i < n; ++i) ks(i) = KernelAt(point.data(), i);
  Prediction p;
  p.mean = y_mean_ + y_std_ * ks.dot(alpha_);
  llt_.matrixL().solveInPlace(ks);
  const double s2 = std::exp(hyperparameters_.log_signal_variance);
  p.variance = y_std_ * y_std_ * std::max(0.0, s2 - ks.squaredNorm());
  return p;
}

void GaussianProcess::Predict(const Eigen::MatrixXd& points, Eigen::VectorXd* mean,
                              Eigen::VectorXd* variance) const {
  RequirePredictable(points.cols());
  const int n = size(), count = static_cast<int>(points.rows());
  const double s2 = std::exp(hyperparameters_.log_signal_variance);
  mean->resize(count);
  if (variance != nullptr) variance->resize(count);
  // Blocks of kPredictBlock points keep the cross-covariance in cache.
  Eigen::MatrixXd ks(n, std::min(count, kPredictBlock));
  for (int first = 0; first < count; first += kPredictBlock) {
    const int m = std::min(kPredictBlock, count - first);
    if (ks.cols() != m) ks.resize(n, m);
    KernelColumns(points.middleRows(first, m), &ks);
    mean->segment(first, m) = (ks.transpose() * alpha_).array() * y_std_ + y_mean_;
    if (variance == nullptr) continue;
    llt_.matrixL().solveInPlace(ks);
    variance->segment(first, m) =
        (s2 - ks.colwise().squaredNorm().transpose().array()).max(0.0) *
        (y_std_ * y_std_);
  }
}

}  // namespace glimpse
