// Tests for estimators/gaussian_process.h: noise-free data are interpolated, the jitter
// rescues duplicated points, the hyperparameter fit raises the marginal likelihood and
// its gradient matches finite differences, and the variance grows away from the data.
#include "estimators/gaussian_process.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace glimpse {
namespace {

using ::testing::HasSubstr;

// y in these tests is O(1); the nugget's lower bound is 1e-8 of the output variance.
constexpr double kInterpolationTolerance = 1e-3;
constexpr double kZeroVarianceTolerance = 1e-5;
// Central differences with step 1e-5 on an O(10-100) log-likelihood.
constexpr double kFiniteDifferenceStep = 1e-5;
constexpr double kGradientTolerance = 1e-5;

double Smooth1d(double x) { return std::sin(6.0 * x) + 0.5 * x; }
double Smooth2d(double a, double b) {
  return std::sin(3.0 * a) * std::cos(2.0 * b) + a * b;
}

// The header's model written out with plain loops, at fixed hyperparameters: the
// standardisation (population std), the Matern 5/2 kernel with one length scale per
// dimension, the known noise in standardised units plus the nugget, the posterior mean
// and latent variance, and the log marginal likelihood. Any interpolant passes the
// interpolation tests; only this pins the formulas.
TEST(GaussianProcessTest, MatchesItsFormulasWrittenOutByHand) {
  Eigen::MatrixXd x(4, 2);
  x << 0.1, 0.2, 0.4, 0.9, 0.8, 0.3, 0.55, 0.6;
  Eigen::VectorXd y(4), noise(4);
  y << 1.0, -0.5, 2.0, 0.25;
  noise << 0.01, 0.0, 0.04, 0.0;
  GaussianProcess::Hyperparameters h;
  h.log_length_scales = Eigen::Vector2d(std::log(0.3), std::log(0.7));
  h.log_signal_variance = std::log(1.7);
  h.log_nugget = std::log(1e-3);
  GaussianProcess gp;
  ASSERT_TRUE(gp.SetData(x, y, noise, h));
  ASSERT_EQ(gp.jitter(), 0.0);

  const int n = 4;
  const double mean = y.mean();
  double var = 0.0;
  for (int i = 0; i < n; ++i) var += (y(i) - mean) * (y(i) - mean) / n;
  const double sd = std::sqrt(var);
  auto kernel = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const double r = std::sqrt(std::pow((a(0) - b(0)) / 0.3, 2) + std::pow((a(1) - b(1)) / 0.7, 2));
    return 1.7 * (1.0 + std::sqrt(5.0) * r + 5.0 * r * r / 3.0) * std::exp(-std::sqrt(5.0) * r);
  };
  Eigen::MatrixXd k(n, n);
  Eigen::VectorXd ys(n);
  for (int i = 0; i < n; ++i) {
    ys(i) = (y(i) - mean) / sd;
    for (int j = 0; j < n; ++j)
      k(i, j) = kernel(x.row(i).transpose(), x.row(j).transpose()) +
                (i == j ? noise(i) / var + 1e-3 : 0.0);
  }
  const Eigen::MatrixXd k_inv = k.inverse();
  const double log_ml = -0.5 * ys.dot(k_inv * ys) - 0.5 * std::log(k.determinant()) -
                        0.5 * n * std::log(2.0 * M_PI);
  EXPECT_NEAR(gp.log_marginal_likelihood(), log_ml, 1e-10);
  EXPECT_NEAR(gp.LogMarginalLikelihood(h), log_ml, 1e-10);
  for (const Eigen::Vector2d& point : {Eigen::Vector2d(0.3, 0.5), Eigen::Vector2d(0.8, 0.3),
                                      Eigen::Vector2d(1.5, -0.2)}) {
    Eigen::VectorXd ks(n);
    for (int i = 0; i < n; ++i) ks(i) = kernel(point, x.row(i).transpose());
    const double m = mean + sd * ks.dot(k_inv * ys);
    const double v = var * (1.7 - ks.dot(k_inv * ks));
    const GaussianProcess::Prediction p = gp.Predict(Eigen::VectorXd(point));
    EXPECT_NEAR(p.mean, m, 1e-10) << point.transpose();
    EXPECT_NEAR(p.variance, v, 1e-10) << point.transpose();
    EXPECT_NEAR(gp.PredictMean(Eigen::VectorXd(point)), m, 1e-10);
  }
}

TEST(GaussianProcessTest, InterpolatesNoiseFreeDataIn1d) {
  const int n = 9;
  Eigen::MatrixXd x(n, 1);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    x(i, 0) = (i + 0.5) / n;
    y(i) = Smooth1d(x(i, 0));
  }
  GaussianProcess gp;
  ASSERT_TRUE(gp.Fit(x, y, Eigen::VectorXd()));
  for (int i = 0; i < n; ++i) {
    const GaussianProcess::Prediction p =
        gp.Predict(Eigen::VectorXd(x.row(i).transpose()));
    EXPECT_NEAR(p.mean, y(i), kInterpolationTolerance) << "at x = " << x(i, 0);
    EXPECT_GE(p.variance, 0.0);
    EXPECT_LT(p.variance, kZeroVarianceTolerance) << "at x = " << x(i, 0);
  }
  // Between the points the smooth function is still followed closely.
  const GaussianProcess::Prediction mid = gp.Predict(Eigen::VectorXd::Constant(1, 0.5));
  EXPECT_NEAR(mid.mean, Smooth1d(0.5), 0.05);
}

TEST(GaussianProcessTest, InterpolatesNoiseFreeDataIn2dAndBatchAgreesWithSingle) {
  const int n = 20;
  Eigen::MatrixXd x(n, 2);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    x(i, 0) = std::fmod(0.618034 * i + 0.1, 1.0);
    x(i, 1) = (i + 0.5) / n;
    y(i) = Smooth2d(x(i, 0), x(i, 1));
  }
  GaussianProcess gp;
  ASSERT_TRUE(gp.Fit(x, y, Eigen::VectorXd::Zero(n)));
  Eigen::VectorXd mean, variance;
  gp.Predict(x, &mean, &variance);
  for (int i = 0; i < n; ++i) {
    EXPECT_NEAR(mean(i), y(i), kInterpolationTolerance);
    EXPECT_LT(variance(i), kZeroVarianceTolerance);
    const GaussianProcess::Prediction p =
        gp.Predict(Eigen::VectorXd(x.row(i).transpose()));
    EXPECT_NEAR(p.mean, mean(i), 1e-12);
    EXPECT_NEAR(p.variance, variance(i), 1e-12);
    EXPECT_NEAR(gp.PredictMean(Eigen::VectorXd(x.row(i).transpose())), mean(i), 1e-12);
  }
}

TEST(GaussianProcessTest, JitterRescuesDuplicatedPointsWithoutNugget) {
  Eigen::MatrixXd x(5, 1);
  x << 0.2, 0.5, 0.5, 0.8, 0.2;
  Eigen::VectorXd y(5);
  y << 1.0, 2.0, 2.0, 0.5, 1.0;
  GaussianProcess::Hyperparameters h = GaussianProcess::DefaultHyperparameters(1);
  h.log_nugget = std::log(1e-300);  // K is singular: rows 2, 3 and 1, 5 are equal
  GaussianProcess gp;
  ASSERT_TRUE(gp.SetData(x, y, Eigen::VectorXd(), h));
  EXPECT_GT(gp.jitter(), 0.0);
  EXPECT_LE(gp.jitter(), GaussianProcess::kLastJitter);
  EXPECT_TRUE(std::isfinite(gp.log_marginal_likelihood()));
  const GaussianProcess::Prediction p = gp.Predict(Eigen::VectorXd::Constant(1, 0.5));
  EXPECT_NEAR(p.mean, 2.0, kInterpolationTolerance);
  EXPECT_TRUE(std::isfinite(p.variance));
  EXPECT_LT(p.variance, kZeroVarianceTolerance);
}

TEST(GaussianProcessTest, FitHandlesRepeatedPointsWithDifferentValues) {
  // Two noisy looks at the same point: the mean goes between them.
  Eigen::MatrixXd x(6, 1);
  x << 0.1, 0.4, 0.4, 0.4, 0.7, 0.9;
  Eigen::VectorXd y(6);
  y << 0.0, 1.0, 1.2, 1.1, 0.3, -0.2;
  GaussianProcess gp;
  ASSERT_TRUE(gp.Fit(x, y, Eigen::VectorXd::Constant(6, 0.01)));
  const GaussianProcess::Prediction p = gp.Predict(Eigen::VectorXd::Constant(1, 0.4));
  EXPECT_GT(p.mean, 0.95);
  EXPECT_LT(p.mean, 1.25);
  EXPECT_GT(p.variance, 0.0);
}

TEST(GaussianProcessTest, HyperparameterFitImprovesTheMarginalLikelihood) {
  const int n = 30;
  Eigen::MatrixXd x(n, 2);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    x(i, 0) = std::fmod(0.754877 * i + 0.3, 1.0);
    x(i, 1) = std::fmod(0.569840 * i + 0.6, 1.0);
    // Short scale in the first input, long in the second.
    y(i) = std::sin(12.0 * x(i, 0)) + 0.2 * x(i, 1);
  }
  GaussianProcess gp;
  ASSERT_TRUE(gp.Fit(x, y, Eigen::VectorXd()));
  const double start =
      gp.LogMarginalLikelihood(GaussianProcess::DefaultHyperparameters(2));
  EXPECT_GT(gp.log_marginal_likelihood(), start + 1.0);
  EXPECT_NEAR(gp.LogMarginalLikelihood(gp.hyperparameters()),
              gp.log_marginal_likelihood(), 1e-9);
  // ARD: the first input's length scale is the shorter.
  EXPECT_LT(gp.hyperparameters().log_length_scales(0),
            gp.hyperparameters().log_length_scales(1));
  // No random start beats the fit by much.
  GaussianProcess::Options more;
  more.starts = 32;
  more.local_searches = 8;
  GaussianProcess thorough(more);
  ASSERT_TRUE(thorough.Fit(x, y, Eigen::VectorXd()));
  EXPECT_GT(gp.log_marginal_likelihood(), thorough.log_marginal_likelihood() - 1.0);
}

TEST(GaussianProcessTest, GradientMatchesFiniteDifferences) {
  const int n = 15;
  Eigen::MatrixXd x(n, 3);
  Eigen::VectorXd y(n), noise(n);
  for (int i = 0; i < n; ++i) {
    x(i, 0) = std::fmod(0.7548 * i + 0.1, 1.0);
    x(i, 1) = std::fmod(0.5698 * i + 0.2, 1.0);
    x(i, 2) = (i + 0.5) / n;
    y(i) = std::cos(4.0 * x(i, 0)) + x(i, 1) * x(i, 2);
    noise(i) = 1e-3 * (1 + i % 3);
  }
  GaussianProcess gp;
  ASSERT_TRUE(gp.Fit(x, y, noise));
  GaussianProcess::Hyperparameters h;
  h.log_length_scales = Eigen::Vector3d(std::log(0.2), std::log(0.7), std::log(1.5));
  h.log_signal_variance = std::log(1.3);
  h.log_nugget = std::log(1e-3);
  Eigen::VectorXd gradient;
  const double f = gp.LogMarginalLikelihood(h, &gradient);
  ASSERT_TRUE(std::isfinite(f));
  ASSERT_EQ(gradient.size(), 5);
  const Eigen::VectorXd theta = h.AsVector();
  for (int k = 0; k < theta.size(); ++k) {
    Eigen::VectorXd plus = theta, minus = theta;
    plus(k) += kFiniteDifferenceStep;
    minus(k) -= kFiniteDifferenceStep;
    const double numeric =
        (gp.LogMarginalLikelihood(GaussianProcess::Hyperparameters::FromVector(plus)) -
         gp.LogMarginalLikelihood(GaussianProcess::Hyperparameters::FromVector(minus))) /
        (2.0 * kFiniteDifferenceStep);
    EXPECT_NEAR(gradient(k), numeric,
                kGradientTolerance * std::max(1.0, std::abs(numeric)))
        << "hyperparameter " << k;
  }
}

TEST(GaussianProcessTest, VarianceGrowsAwayFromTheData) {
  Eigen::MatrixXd x(4, 1);
  x << 0.40, 0.45, 0.55, 0.60;
  Eigen::VectorXd y(4);
  y << 0.1, 0.3, 0.2, -0.1;
  // At fixed hyperparameters (length scale 0.3) strictly, out to the prior variance.
  GaussianProcess fixed;
  ASSERT_TRUE(
      fixed.SetData(x, y, Eigen::VectorXd(), GaussianProcess::DefaultHyperparameters(1)));
  double previous = fixed.Predict(Eigen::VectorXd::Constant(1, 0.6)).variance;
  for (double at : {0.65, 0.7, 0.8, 0.9, 1.0}) {
    const double v = fixed.Predict(Eigen::VectorXd::Constant(1, at)).variance;
    EXPECT_GT(v, previous) << "at x = " << at;
    previous = v;
  }
  // Fitted to eight points of a smooth function in [0.3, 0.6]: never decreasing, and
  // far above the variance at the data.
  Eigen::MatrixXd x8(8, 1);
  Eigen::VectorXd y8(8);
  for (int i = 0; i < 8; ++i) {
    x8(i, 0) = 0.3 + 0.3 * i / 7.0;
    y8(i) = Smooth1d(x8(i, 0));
  }
  GaussianProcess gp;
  ASSERT_TRUE(gp.Fit(x8, y8, Eigen::VectorXd()));
  const double at_data = gp.Predict(Eigen::VectorXd::Constant(1, 0.6)).variance;
  previous = at_data;
  for (double at : {0.62, 0.65, 0.7, 0.8, 0.9, 1.0}) {
    const double v = gp.Predict(Eigen::VectorXd::Constant(1, at)).variance;
    EXPECT_GE(v, previous) << "at x = " << at;
    previous = v;
  }
  EXPECT_GT(previous, 1e3 * std::max(at_data, 1e-12));
}

TEST(GaussianProcessTest, KnownNoiseWidensThePosteriorAtTheData) {
  Eigen::MatrixXd x(5, 1);
  x << 0.1, 0.3, 0.5, 0.7, 0.9;
  Eigen::VectorXd y(5);
  y << 0.0, 0.8, 1.0, 0.6, 0.1;
  GaussianProcess::Hyperparameters h = GaussianProcess::DefaultHyperparameters(1);
  h.log_nugget = std::log(1e-8);
  GaussianProcess exact, noisy;
  ASSERT_TRUE(exact.SetData(x, y, Eigen::VectorXd::Zero(5), h));
  ASSERT_TRUE(noisy.SetData(x, y, Eigen::VectorXd::Constant(5, 0.05), h));
  const Eigen::VectorXd at = Eigen::VectorXd::Constant(1, 0.5);
  EXPECT_LT(exact.Predict(at).variance, kZeroVarianceTolerance);
  EXPECT_GT(noisy.Predict(at).variance, 100.0 * kZeroVarianceTolerance);
}

TEST(GaussianProcessTest, SameSeedGivesTheSameFit) {
  Eigen::MatrixXd x(12, 2);
  Eigen::VectorXd y(12);
  for (int i = 0; i < 12; ++i) {
    x(i, 0) = std::fmod(0.31 * i + 0.05, 1.0);
    x(i, 1) = std::fmod(0.77 * i + 0.5, 1.0);
    y(i) = Smooth2d(x(i, 0), x(i, 1));
  }
  GaussianProcess::Options options;
  options.seed = 11;
  GaussianProcess a(options), b(options);
  ASSERT_TRUE(a.Fit(x, y, Eigen::VectorXd()));
  ASSERT_TRUE(b.Fit(x, y, Eigen::VectorXd()));
  EXPECT_EQ(a.hyperparameters().AsVector(), b.hyperparameters().AsVector());
  EXPECT_EQ(a.log_marginal_likelihood(), b.log_marginal_likelihood());
}

TEST(GaussianProcessTest, BadInputNamesTheFault) {
  GaussianProcess gp;
  Eigen::MatrixXd x(3, 1);
  x << 0.1, 0.2, 0.3;
  try {
    gp.Fit(x, Eigen::VectorXd::Zero(3), Eigen::VectorXd::Zero(2));
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("noise_var"));
  }
  try {
    gp.Fit(x, Eigen::VectorXd::Zero(2), Eigen::VectorXd());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("y has 2 entries"));
  }
  GaussianProcess::Options options;
  options.local_searches = 0;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_THAT(why, HasSubstr("local_searches"));
}

}  // namespace
}  // namespace glimpse
