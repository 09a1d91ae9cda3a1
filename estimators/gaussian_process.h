// A Gaussian-process regression model for Bayesian optimisation, written on Eigen.
//
// Model, on standardised outputs y_s = (y - mean(y)) / std(y):
//   y_s,i = f(x_i) + e_i,   f ~ GP(0, k),   e_i ~ N(0, noise_i / std(y)^2 + nugget),
//   k(x, x') = s2 (1 + sqrt(5) r + 5 r^2 / 3) exp(-sqrt(5) r),
//   r^2 = sum_k (x_k - x'_k)^2 / l_k^2          (Matern 5/2, one l_k per dimension)
// noise_i are known variances in the units of y (a Monte Carlo standard error squared);
// s2 (signal variance) and the nugget are in standardised units. The hyperparameters
// (log l_1..log l_d, log s2, log nugget) maximise the log marginal likelihood
//   log p(y_s) = -y_s' K^-1 y_s / 2 - log det K / 2 - n log(2 pi) / 2      (natural log)
// by L-BFGS with analytic gradients (projected onto fixed bounds) from the best few of
// several starts drawn from a RandomStream.
// When K is not numerically positive definite (duplicated points, a tiny nugget), the
// Cholesky factorisation is retried with jitter 1e-10, 1e-9, ..., 1e-2 (standardised
// units) added to the diagonal; repeated points are allowed.
//
// Inputs are used as given: scale them to the unit box first (the length-scale bounds,
// [kMinLengthScale, kMaxLengthScale], assume it). Predictions are of the latent f, in
// the units of y: the variance excludes the nugget and the known noise.
//
//   GaussianProcess gp(GaussianProcess::Options{.seed = 3});
//   Eigen::MatrixXd x(3, 1);  x << 0.1, 0.5, 0.9;  // one point per row
//   Eigen::VectorXd y(3);     y << 1.0, 2.0, 0.5;
//   if (gp.Fit(x, y, Eigen::VectorXd::Zero(3))) {
//     GaussianProcess::Prediction p = gp.Predict(Eigen::VectorXd::Constant(1, 0.3));
//   }
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <limits>
#include <string>

namespace glimpse {

class GaussianProcess {
 public:
  // Bounds of the hyperparameters, in their natural units.
  static constexpr double kMinLengthScale = 5e-3;
  static constexpr double kMaxLengthScale = 20.0;
  static constexpr double kMinSignalVariance = 1e-2;
  static constexpr double kMaxSignalVariance = 1e2;
  static constexpr double kMinNugget = 1e-8;
  static constexpr double kMaxNugget = 1.0;
  // Jitter schedule: none, then kFirstJitter x 10^k up to kLastJitter.
  static constexpr double kFirstJitter = 1e-10;
  static constexpr double kLastJitter = 1e-2;

  struct Options {
    uint64_t seed = 1;       // the random starts of the hyperparameter search
    int starts = 8;          // random starts, screened by their marginal likelihood
    int local_searches = 2;  // L-BFGS runs from the best starts (the default start,
                             // and a warm start when given, always compete)
    int max_lbfgs_iterations = 40;  // per local search

    bool IsValid(std::string* why) const;
  };

  struct Hyperparameters {
    Eigen::VectorXd log_length_scales;        // one per input dimension
    double log_signal_variance = 0.0;         // standardised units
    double log_nugget = -13.815510557964274;  // log(1e-6)

    int size() const { return static_cast<int>(log_length_scales.size()) + 2; }
    // (log l_1, ..., log l_d, log s2, log nugget).
    Eigen::VectorXd AsVector() const;
    static Hyperparameters FromVector(const Eigen::VectorXd& v);
  };

  struct Prediction {
    double mean = 0.0;      // units of y
    double variance = 0.0;  // of the latent f, units of y squared; >= 0
  };

  GaussianProcess() = default;
  // Throws std::invalid_argument when options.IsValid fails.
  explicit GaussianProcess(const Options& options);

  // The fixed start that joins the random ones in every Fit: every length scale 0.3,
  // s2 = 1, nugget 1e-4.
  static Hyperparameters DefaultHyperparameters(int dim);

  // Fits the hyperparameters to x (n x d, one point per row), y (n) and the known noise
  // variances noise_var (n, or empty for none), then conditions on the data. A warm
  // start (the previous fit's hyperparameters, say) joins the starts. Bad input (sizes,
  // non-finite values, n = 0) throws std::invalid_argument; false means no
  // hyperparameters gave a factorisable covariance (then fitted() is false).
  bool Fit(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
           const Eigen::VectorXd& noise_var, const Hyperparameters* warm_start = nullptr);
  // Conditions on the data with the given hyperparameters, as they are (no bounds, no
  // search). False when even the largest jitter leaves the covariance not positive
  // definite.
  bool SetData(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
               const Eigen::VectorXd& noise_var, const Hyperparameters& hyperparameters);

  // The posterior at one point (d) or at many (m x d, one per row). Requires fitted().
  Prediction Predict(const Eigen::VectorXd& point) const;
  void Predict(const Eigen::MatrixXd& points, Eigen::VectorXd* mean,
               Eigen::VectorXd* variance) const;
  double PredictMean(const Eigen::VectorXd& point) const;  // cheaper: no variance

  // Log marginal likelihood of the standardised outputs at the fitted hyperparameters.
  double log_marginal_likelihood() const { return log_marginal_likelihood_; }
  // The same on the current data at other hyperparameters (-inf when no jitter makes
  // the covariance factorisable), with its gradient in AsVector() order if asked.
  // Requires data from Fit or SetData.
  double LogMarginalLikelihood(const Hyperparameters& hyperparameters,
                               Eigen::VectorXd* gradient = nullptr) const;

  bool fitted() const { return fitted_; }
  int size() const { return static_cast<int>(x_.cols()); }
  int dim() const { return static_cast<int>(x_.rows()); }
  const Hyperparameters& hyperparameters() const { return hyperparameters_; }
  double jitter() const { return jitter_; }             // added in the last conditioning
  int fit_evaluations() const { return evaluations_; }  // likelihoods in the last Fit
  double output_mean() const { return y_mean_; }
  double output_std() const { return y_std_; }
  const Options& options() const { return options_; }

 private:
  // Stores and standardises the data; precomputes squared differences.
  void SetInputs(const Eigen::MatrixXd& x, const Eigen::VectorXd& y,
                 const Eigen::VectorXd& noise_var);
  // Builds and factorises K, escalating the jitter; false when no jitter works.
  struct Factorisation;
  bool Factorise(const Hyperparameters& h, Factorisation* f) const;
  // Factorises with h and, on success, makes it the fitted model.
  bool Condition(const Hyperparameters& h);
  // The gradient of the log marginal likelihood from a successful Factorise(h, &f).
  void Gradient(const Hyperparameters& h, const Factorisation& f,
                Eigen::VectorXd* gradient) const;
  // Throws unless fitted and points have dim() coordinates.
  void RequirePredictable(Eigen::Index point_dim) const;
  // k(point, x_column) at the fitted hyperparameters.
  double KernelAt(const double* point, int column) const;
  // ks (n x m, sized by the caller): k(points.row(c), x_i) in column c.
  void KernelColumns(const Eigen::Ref<const Eigen::MatrixXd>& points,
                     Eigen::MatrixXd* ks) const;

  Options options_;
  Eigen::MatrixXd x_;        // d x n: one point per column
  Eigen::VectorXd y_s_;      // standardised outputs
  Eigen::VectorXd noise_s_;  // standardised known noise variances
  Eigen::MatrixXd sq_diff_;  // d x pairs: (x_ik - x_jk)^2 for pairs i < j, i major
  double y_mean_ = 0.0;
  double y_std_ = 1.0;

  bool fitted_ = false;
  Hyperparameters hyperparameters_;
  Eigen::LLT<Eigen::MatrixXd> llt_;  // of K + jitter I
  Eigen::VectorXd alpha_;            // K^-1 y_s
  Eigen::VectorXd inv_l2_;           // 1 / l_k^2 at the fit
  double jitter_ = 0.0;
  int evaluations_ = 0;
  double log_marginal_likelihood_ = -std::numeric_limits<double>::infinity();
};

}  // namespace glimpse
