#include "estimators/gaussian_process.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <utility>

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
// Starts inside (0, 1) of a bound interval stay this far from its ends, so the logistic
// map has a usable slope.
constexpr double kEdgeFraction = 1e-3;
// L-BFGS settings.
constexpr int kLbfgsMemory = 6;
constexpr double kGradientTolerance = 1e-6;
constexpr double kRelativeDecreaseTolerance = 1e-10;
constexpr double kMaxStep = 3.0;  // in the unbounded coordinates
constexpr int kMaxBacktracks = 30;
constexpr double kArmijo = 1e-4;

double Logistic(double u) { return 1.0 / (1.0 + std::exp(-u)); }

// Minimises f (value and gradient) from x by L-BFGS with a backtracking Armijo line
// search; returns the final value (x updated), or a non-finite value if f(x0) is.
template <typename F>
double MinimiseLbfgs(const F& f, Eigen::VectorXd* x, int max_iterations) {
  Eigen::VectorXd g(x->size());
  double fx = f(*x, &g);
  if (!std::isfinite(fx)) return fx;
  std::vector<Eigen::VectorXd> s_hist, y_hist;
  std::vector<double> rho;
  Eigen::VectorXd x_new, g_new(x->size());
  for (int it = 0; it < max_iterations; ++it) {
    if (g.lpNorm<Eigen::Infinity>() < kGradientTolerance) break;
    // Two-loop recursion for d = -H g.
    const int m = static_cast<int>(s_hist.size());
    Eigen::VectorXd q = g;
    std::vector<double> a(m);
    for (int i = m - 1; i >= 0; --i) {
      a[i] = rho[i] * s_hist[i].dot(q);
      q -= a[i] * y_hist[i];
    }
    const double gamma =
        m > 0 ? s_hist.back().dot(y_hist.back()) / y_hist.back().squaredNorm()
              : 1.0 / std::max(1.0, g.norm());
    Eigen::VectorXd r = gamma * q;
    for (int i = 0; i < m; ++i) {
      const double b = rho[i] * y_hist[i].dot(r);
      r += s_hist[i] * (a[i] - b);
    }
    Eigen::VectorXd d = -r;
    if (!(g.dot(d) < 0.0)) {  // not a descent direction: restart from steepest descent
      s_hist.clear();
      y_hist.clear();
      rho.clear();
      d = -g / std::max(1.0, g.norm());
    }
    const double longest = d.lpNorm<Eigen::Infinity>();
    if (longest > kMaxStep) d *= kMaxStep / longest;
    const double slope = g.dot(d);
    double t = 1.0, f_new = kInf;
    bool accepted = false;
    for (int ls = 0; ls < kMaxBacktracks; ++ls, t *= 0.5) {
      x_new = *x + t * d;
      f_new = f(x_new, &g_new);
      if (std::isfinite(f_new) && f_new <= fx + kArmijo * t * slope) {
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
  Eigen::MatrixXd k;       // signal + nugget + known noise (no jitter); lower half set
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
                                std::to_string(d) + "; need at least one point and one "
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
      f->k(j, i) = e * (1.0 + kSqrt5 * r + (5.0 / 3.0) * r2);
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
    if (!(pivots.array().square().minCoeff() > kMinRelativePivot * max_diagonal)) continue;
    f->jitter = jitter;
    f->alpha = f->llt.solve(y_s_);
    f->log_marginal_likelihood = -0.5 * y_s_.dot(f->alpha) -
                                 pivots.array().log().sum() - 0.5 * n * kLog2Pi;
    return std::isfinite(f->log_marginal_likelihood);
  }
  return false;
}

double GaussianProcess::LogMarginalLikelihood(const Hyperparameters& h,
                                              Eigen::VectorXd* gradient) const {
  if (x_.size() == 0)
    throw std::logic_error("gaussian_process: LogMarginalLikelihood before Fit or SetData");
  if (h.log_length_scales.size() != dim())
    throw std::invalid_argument("gaussian_process: " +
                                std::to_string(h.log_length_scales.size()) +
                                " length scales for dimension " + std::to_string(dim()));
  Factorisation f;
  if (!Factorise(h, &f)) return -kInf;
  if (gradient != nullptr) {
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
  return f.log_marginal_likelihood;
}

bool GaussianProcess::SetData(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                              const Eigen::VectorXd& noise_var,
                              const Hyperparameters& hyperparameters) {
  SetInputs(x, y, noise_var);
  if (hyperparameters.log_length_scales.size() != dim())
    throw std::invalid_argument("gaussian_process: " +
                                std::to_string(hyperparameters.log_length_scales.size()) +
                                " length scales for dimension " + std::to_string(dim()));
  Factorisation f;
  if (!Factorise(hyperparameters, &f)) return false;
  hyperparameters_ = hyperparameters;
  llt_ = std::move(f.llt);
  alpha_ = std::move(f.alpha);
  jitter_ = f.jitter;
  log_marginal_likelihood_ = f.log_marginal_likelihood;
  inv_l2_ = (-2.0 * hyperparameters.log_length_scales.array()).exp();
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
  const Eigen::VectorXd width = hi - lo;

  // Starts in the unbounded coordinates u: theta = lo + width * logistic(u).
  auto to_u = [&](const Eigen::VectorXd& theta) {
    Eigen::VectorXd u(m);
    for (int k = 0; k < m; ++k) {
      const double t =
          std::clamp((theta(k) - lo(k)) / width(k), kEdgeFraction, 1.0 - kEdgeFraction);
      u(k) = std::log(t / (1.0 - t));
    }
    return u;
  };
  auto to_theta = [&](const Eigen::VectorXd& u) {
    Eigen::VectorXd theta(m);
    for (int k = 0; k < m; ++k) theta(k) = lo(k) + width(k) * Logistic(u(k));
    return theta;
  };
  std::vector<Eigen::VectorXd> starts;
  if (warm_start != nullptr && warm_start->log_length_scales.size() == d &&
      warm_start->AsVector().allFinite())
    starts.push_back(to_u(warm_start->AsVector()));
  starts.push_back(to_u(DefaultHyperparameters(d).AsVector()));
  const RandomStream rng(options_.seed, RandomStream::Purpose::kEstimator);
  auto log_uniform = [](double u, double a, double b) {
    return std::log(a) + u * (std::log(b) - std::log(a));
  };
  for (int s = 0; s < options_.starts; ++s) {
    Eigen::VectorXd theta(m);
    for (int k = 0; k < m; ++k) {
      const double u = rng.Uniforms(kStartStream, static_cast<uint32_t>(s),
                                    static_cast<uint32_t>(k / 4))[k % 4];
      if (k < d) theta(k) = log_uniform(u, kStartMinLength, kStartMaxLength);
      else if (k == d) theta(k) = log_uniform(u, kStartMinSignal, kStartMaxSignal);
      else theta(k) = log_uniform(u, kStartMinNugget, kStartMaxNugget);
    }
    starts.push_back(to_u(theta));
  }

  // Screen the starts by their marginal likelihood; search from the best few.
  std::vector<double> screen(starts.size());
  for (size_t s = 0; s < starts.size(); ++s)
    screen[s] = LogMarginalLikelihood(Hyperparameters::FromVector(to_theta(starts[s])));
  std::vector<size_t> order(starts.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return screen[a] > screen[b]; });

  auto negative_lml = [&](const Eigen::VectorXd& u, Eigen::VectorXd* grad_u) {
    const Eigen::VectorXd theta = to_theta(u);
    Eigen::VectorXd grad_theta;
    const double lml = LogMarginalLikelihood(Hyperparameters::FromVector(theta), &grad_theta);
    if (!std::isfinite(lml)) return kInf;
    for (int k = 0; k < m; ++k) {
      const double s = Logistic(u(k));
      (*grad_u)(k) = -grad_theta(k) * width(k) * s * (1.0 - s);
    }
    return -lml;
  };
  double best = -kInf;
  Eigen::VectorXd best_theta;
  const int searches = std::min<int>(options_.local_searches, static_cast<int>(order.size()));
  for (int s = 0; s < searches; ++s) {
    if (!std::isfinite(screen[order[s]])) break;
    Eigen::VectorXd u = starts[order[s]];
    const double value = -MinimiseLbfgs(negative_lml, &u, options_.max_lbfgs_iterations);
    if (std::isfinite(value) && value > best) {
      best = value;
      best_theta = to_theta(u);
    }
  }
  if (!std::isfinite(best)) return false;
  const Hyperparameters h = Hyperparameters::FromVector(best_theta);
  // SetData re-standardises the same data; condition directly instead.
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

double GaussianProcess::PredictMean(const Eigen::VectorXd& point) const {
  if (!fitted_) throw std::logic_error("gaussian_process: Predict before a successful Fit");
  if (point.size() != dim())
    throw std::invalid_argument("gaussian_process: point of dimension " +
                                std::to_string(point.size()) + "; the model has " +
                                std::to_string(dim()));
  double m = 0.0;
  for (int i = 0; i < size(); ++i) m += KernelAt(point.data(), i) * alpha_(i);
  return y_mean_ + y_std_ * m;
}

GaussianProcess::Prediction GaussianProcess::Predict(const Eigen::VectorXd& point) const {
  if (!fitted_) throw std::logic_error("gaussian_process: Predict before a successful Fit");
  if (point.size() != dim())
    throw std::invalid_argument("gaussian_process: point of dimension " +
                                std::to_string(point.size()) + "; the model has " +
                                std::to_string(dim()));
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
  if (!fitted_) throw std::logic_error("gaussian_process: Predict before a successful Fit");
  if (points.cols() != dim())
    throw std::invalid_argument("gaussian_process: points of dimension " +
                                std::to_string(points.cols()) + "; the model has " +
                                std::to_string(dim()));
  const int n = size(), count = static_cast<int>(points.rows());
  const Eigen::MatrixXd pt = points.transpose();  // one point per column
  Eigen::MatrixXd ks(n, count);
  for (int c = 0; c < count; ++c)
    for (int i = 0; i < n; ++i) ks(i, c) = KernelAt(pt.col(c).data(), i);
  *mean = (ks.transpose() * alpha_).array() * y_std_ + y_mean_;
  if (variance == nullptr) return;
  llt_.matrixL().solveInPlace(ks);
  const double s2 = std::exp(hyperparameters_.log_signal_variance);
  *variance = (s2 - ks.colwise().squaredNorm().transpose().array()).max(0.0) *
              (y_std_ * y_std_);
}

}  // namespace glimpse
