#include "analysis/stochastic.h"
#include "io/number_format.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace analysis {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)

std::string fmt(double v, int digits = 3) { return dem::format_number(v, digits); }

// Cholesky factor of a symmetric positive definite V; a relative jitter on the diagonal is
// added if rounding makes it indefinite.
Eigen::LLT<Eigen::MatrixXd> factor(const Eigen::MatrixXd& V) {
  Eigen::LLT<Eigen::MatrixXd> llt(V);
  double jitter = 1e-12 * std::max(V.diagonal().maxCoeff(), std::numeric_limits<double>::min());
  for (int k = 0; k < 20 && llt.info() != Eigen::Success; ++k, jitter *= 10)
    llt.compute(V + jitter * Eigen::MatrixXd::Identity(V.rows(), V.cols()));
  if (llt.info() != Eigen::Success) throw InputError("a comparison covariance is not positive definite");
  return llt;
}

// log(sum_j w_j exp(a_j)) without overflow.
double log_sum_exp(const std::vector<double>& a, const std::vector<double>& w) {
  const double m = *std::max_element(a.begin(), a.end());
  double s = 0;
  for (std::size_t j = 0; j < a.size(); ++j) s += w[j] * std::exp(a[j] - m);
  return m + std::log(s);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Eigen::MatrixXd shrunk_covariance(const Eigen::MatrixXd& X, const Eigen::VectorXd& floor, std::size_t dof_loss,
                                  double* lambda) {
  const Eigen::Index n = X.rows(), p = X.cols();
  const double dof = static_cast<double>(n) - static_cast<double>(dof_loss);
  if (dof < 2) throw InputError("a covariance needs at least " + std::to_string(dof_loss + 2) + " realisations, got " +
                                std::to_string(n));
  const Eigen::MatrixXd C = X.rowwise() - X.colwise().mean();
  // Sample standard deviations with dof degrees of freedom.
  Eigen::VectorXd sd = (C.array().square().colwise().sum() / dof).sqrt().transpose();
  Eigen::MatrixXd Z = C;  // standardised realisations (a constant feature stays 0)
  for (Eigen::Index i = 0; i < p; ++i) Z.col(i) = sd(i) > 0 ? Eigen::VectorXd(C.col(i) / sd(i)) : Eigen::VectorXd::Zero(n);
  // Schaefer & Strimmer (2005), target D: r_ij = n/(n-1) mean_k w_kij, w_kij = z_ki z_kj,
  // Var(r_ij) = n/(n-1)^3 sum_k (w_kij - mean w_ij)^2, lambda = sum Var(r_ij) / sum r_ij^2 (i != j),
  // with n - 1 replaced by the degrees of freedom left.
  const double nn = static_cast<double>(n);
  Eigen::MatrixXd R = Eigen::MatrixXd::Identity(p, p);
  double num = 0, den = 0;
  for (Eigen::Index i = 0; i < p; ++i)
    for (Eigen::Index j = i + 1; j < p; ++j) {
      const Eigen::ArrayXd w = Z.col(i).array() * Z.col(j).array();
      const double wbar = w.mean();
      const double r = nn / dof * wbar;
      const double var_r = nn / (dof * dof * dof) * (w - wbar).square().sum();
      R(i, j) = R(j, i) = r;
      num += var_r;
      den += r * r;
    }
  const double lam = den > 0 ? std::clamp(num / den, 0.0, 1.0) : 1.0;
  if (lambda) *lambda = lam;
  for (Eigen::Index i = 0; i < p; ++i) {
    if (floor.size() == p) sd(i) = std::max(sd(i), floor(i));
    for (Eigen::Index j = 0; j < p; ++j)
      if (i != j) R(i, j) *= 1.0 - lam;  // R* = (1 - lambda) R + lambda I
  }
  return sd.asDiagonal() * R * sd.asDiagonal();  // S* = D R* D
}

NoiseModel fit_noise_model(const Eigen::MatrixXd& X, const Eigen::VectorXd& floor, std::size_t min_ensemble,
                           const std::string& what) {
  if (static_cast<std::size_t>(X.rows()) < min_ensemble)
    throw InputError(what + " needs at least " + std::to_string(min_ensemble) + " baseline seeds per normal stress, got " +
                     std::to_string(X.rows()));
  NoiseModel m;
  m.mean = X.colwise().mean().transpose();
  m.covariance = shrunk_covariance(X, floor, 1, &m.shrinkage);
  m.ensemble = static_cast<std::size_t>(X.rows());
  return m;
}

HeldoutCalibration heldout_calibration(const NoiseModel& m, const Eigen::MatrixXd& heldout) {
  HeldoutCalibration c;
  c.rows = static_cast<std::size_t>(heldout.rows());
  c.observables = static_cast<std::size_t>(m.mean.size());
  if (heldout.rows() == 0 || heldout.cols() != m.mean.size() || m.ensemble == 0) return c;
  const auto llt = factor(m.covariance);
  const Eigen::MatrixXd d = (heldout.rowwise() - m.mean.transpose()).transpose();  // p x R
  const double inflation = 1.0 + 1.0 / static_cast<double>(m.ensemble);            // the mean is estimated
  const double R = static_cast<double>(heldout.rows()), p = static_cast<double>(m.mean.size());
  c.whole = llt.matrixL().solve(d).colwise().squaredNorm().sum() / (R * p * inflation);
  c.marginal = (d.array().square().colwise() / m.covariance.diagonal().array()).sum() / (R * p * inflation);
  return c;
}

Eigen::MatrixXd comparison_covariance(const Eigen::MatrixXd& lab, std::size_t n, const Eigen::MatrixXd& simulator,
                                      std::size_t S, const Eigen::MatrixXd& emulator) {
  if (n == 0 || S == 0) throw InputError("a comparison needs at least one lab replicate and one simulated seed");
  // Var(lab mean - sim mean) of independent means, plus the emulator's own uncertainty.
  return lab / static_cast<double>(n) + simulator / static_cast<double>(S) + emulator;
}

// ---------------------------------------------------------------------------------------------

namespace {
// Residual sum of squares per column of Y after least squares on the columns of A, and the
// residuals; rank: A's numerical rank.
Eigen::MatrixXd least_squares_residuals(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Y, Eigen::Index& rank) {
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  rank = qr.rank();
  return Y - A * qr.solve(Y);
}
}  // namespace

QuadraticEmulator::QuadraticEmulator(const std::vector<double>& u, const Eigen::MatrixXd& Y,
                                     const Eigen::VectorXd& floor, const std::string& what,
                                     const std::vector<std::size_t>& blocks) {
  if (u.size() != static_cast<std::size_t>(Y.rows()))
    throw InputError(what + ": " + std::to_string(u.size()) + " magnitudes for " + std::to_string(Y.rows()) + " runs");
  if (!blocks.empty() && blocks.size() != u.size())
    throw InputError(what + ": " + std::to_string(blocks.size()) + " seeds for " + std::to_string(u.size()) + " runs");
  std::vector<double> distinct = u;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end(), [](double a, double b) { return std::abs(a - b) < 1e-12; }),
                 distinct.end());
  if (distinct.size() < kMinEmulatorMagnitudes)
    throw InputError(what + " needs runs at " + std::to_string(kMinEmulatorMagnitudes) +
                     " or more distinct magnitudes, got " + std::to_string(distinct.size()));
  const Eigen::Index n = Y.rows();
  Eigen::MatrixXd X(n, 3);
  for (Eigen::Index k = 0; k < n; ++k) X.row(k) << 1.0, u[k], u[k] * u[k];
  xtx_inv_ = (X.transpose() * X).inverse();
  beta_ = xtx_inv_ * X.transpose() * Y;  // normal equations: beta = (X^T X)^{-1} X^T Y
  design_ = X;
  runs_ = static_cast<std::size_t>(n);
  // The blocks, numbered 0 .. B - 1 in order of appearance; one block is no blocking.
  std::vector<std::size_t> ids;
  for (std::size_t b : blocks) {
    const auto it = std::find(ids.begin(), ids.end(), b);
    block_of_.push_back(static_cast<std::size_t>(it - ids.begin()));
    if (it == ids.end()) ids.push_back(b);
  }
  blocks_ = ids.size();
  if (blocks_ < 2 || static_cast<Eigen::Index>(blocks_ + 3 + 2) > n) block_of_.clear(), blocks_ = 0;
  const std::size_t M = distinct.size();
  auto magnitude_of = [&](Eigen::Index k) {
    return static_cast<std::size_t>(std::find_if(distinct.begin(), distinct.end(),
                                                 [&](double d) { return std::abs(u[k] - d) < 1e-12; }) - distinct.begin());
  };
  // Lack of fit against pure error (e.g. Montgomery, eq. 4.19): the quadratic (plus seed offsets
  // with blocks) against one mean per magnitude (plus the same offsets), by least squares. With M
  // distinct magnitudes MS_LOF = (SS_quadratic - SS_PE) / (M - 3) and MS_PE = SS_PE / (N - M - B + 1);
  // E[MS_LOF] = sigma^2 + Sbar delta^2 for a discrepancy delta of the quadratic at the design
  // means, so delta^2 = max(0, MS_LOF - MS_PE) / Sbar is added to the prediction variance.
  // Without blocks SS_quadratic - SS_PE = sum_j S_j (ybar_j - yhat_j)^2.
  const Eigen::Index offsets = blocks_ > 0 ? static_cast<Eigen::Index>(blocks_ - 1) : 0;  // the first seed's is the intercept's
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, 3 + offsets), P = Eigen::MatrixXd::Zero(n, static_cast<Eigen::Index>(M) + offsets);
  for (Eigen::Index k = 0; k < n; ++k) {
    A.block(k, 0, 1, 3) = X.row(k);
    P(k, static_cast<Eigen::Index>(magnitude_of(k))) = 1.0;
    if (blocks_ > 0)
      if (const std::size_t b = block_of_[static_cast<std::size_t>(k)]; b > 0) {
        A(k, static_cast<Eigen::Index>(3 + b - 1)) = 1.0;
        P(k, static_cast<Eigen::Index>(M + b - 1)) = 1.0;
      }
  }
  Eigen::Index rank_a = 0, rank_p = 0;
  const Eigen::MatrixXd Ra = least_squares_residuals(A, Y, rank_a);
  const Eigen::MatrixXd Rp = least_squares_residuals(P, Y, rank_p);
  sigma_ = shrunk_covariance(Ra, floor, static_cast<std::size_t>(rank_a));
  lof_ = Eigen::VectorXd::Zero(Y.cols());
  const double dof_pe = static_cast<double>(n - rank_p), dof_lof = static_cast<double>(rank_p - rank_a);
  if (dof_pe > 0 && dof_lof > 0) {
    const Eigen::ArrayXd ss_pe = Rp.array().square().colwise().sum().transpose();
    const Eigen::ArrayXd ss_lof = Ra.array().square().colwise().sum().transpose() - ss_pe;
    const double s_bar = static_cast<double>(n) / static_cast<double>(M);
    lof_ = ((ss_lof / dof_lof - ss_pe / dof_pe).max(0.0) / s_bar).matrix();
  }
  if (blocks_ > 0) {
    // The seeds' mean residuals about the quadratic: Var = Sigma_a + Sigma_e / J_s (J_s runs).
    const Eigen::MatrixXd R = Y - X * beta_;
    Eigen::MatrixXd rbar = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(blocks_), Y.cols());
    std::vector<double> count(blocks_, 0.0);
    for (Eigen::Index k = 0; k < n; ++k) {
      rbar.row(static_cast<Eigen::Index>(block_of_[static_cast<std::size_t>(k)])) += R.row(k);
      count[block_of_[static_cast<std::size_t>(k)]] += 1.0;
    }
    double inv_j = 0.0;
    for (std::size_t b = 0; b < blocks_; ++b) rbar.row(static_cast<Eigen::Index>(b)) /= count[b], inv_j += 1.0 / count[b];
    inv_j /= static_cast<double>(blocks_);
    const Eigen::MatrixXd Sr = shrunk_covariance(rbar, Eigen::VectorXd(), 1);
    Eigen::VectorXd sd_a(Y.cols());
    for (Eigen::Index i = 0; i < Y.cols(); ++i) sd_a(i) = std::sqrt(std::max(0.0, Sr(i, i) - inv_j * sigma_(i, i)));
    const Eigen::VectorXd sd_r = Sr.diagonal().cwiseSqrt();
    sigma_block_ = Sr;
    for (Eigen::Index i = 0; i < Y.cols(); ++i)
      for (Eigen::Index j = 0; j < Y.cols(); ++j)
        sigma_block_(i, j) = sd_r(i) > 0 && sd_r(j) > 0 ? Sr(i, j) / (sd_r(i) * sd_r(j)) * sd_a(i) * sd_a(j) : 0.0;
  }
  // The realisation sd over u: log of the sample sd at each magnitude with 2 or more seeds,
  // floored (a feature that does not move with the seed, e.g. a tilt at the gauge floor), and
  // a quadratic in u through them by least squares.
  std::vector<double> su;
  std::vector<Eigen::VectorXd> log_sd;
  for (double d : distinct) {
    std::vector<Eigen::Index> rows;
    for (Eigen::Index k = 0; k < n; ++k)
      if (std::abs(u[k] - d) < 1e-12) rows.push_back(k);
    if (rows.size() < 2) continue;
    const Eigen::MatrixXd Yd = Y(rows, Eigen::all);
    const Eigen::RowVectorXd ybar = Yd.colwise().mean();
    Eigen::VectorXd sd = ((Yd.rowwise() - ybar).array().square().colwise().sum() / double(rows.size() - 1)).sqrt().transpose();
    for (Eigen::Index i = 0; i < sd.size(); ++i) {
      const double lo = std::max(floor.size() == sd.size() ? floor(i) : 0.0, 1e-12 * std::abs(ybar(i)) + 1e-300);
      sd(i) = std::log(std::max(sd(i), lo));
    }
    su.push_back(d);
    log_sd.push_back(sd);
  }
  if (su.size() >= kMinEmulatorMagnitudes) {
    Eigen::MatrixXd Xs(static_cast<Eigen::Index>(su.size()), 3), L(static_cast<Eigen::Index>(su.size()), Y.cols());
    for (std::size_t j = 0; j < su.size(); ++j) {
      Xs.row(static_cast<Eigen::Index>(j)) << 1.0, su[j], su[j] * su[j];
      L.row(static_cast<Eigen::Index>(j)) = log_sd[j].transpose();
    }
    log_sd_beta_ = (Xs.transpose() * Xs).ldlt().solve(Xs.transpose() * L);
  }
}

Eigen::VectorXd QuadraticEmulator::realisation_sd(double u) const {
  if (log_sd_beta_.size() == 0) return {};
  return (log_sd_beta_.transpose() * Eigen::Vector3d(1.0, u, u * u)).array().exp().matrix();
}

Eigen::MatrixXd scatter_excess(const Eigen::MatrixXd& sigma0, const Eigen::VectorXd& sd_u, std::size_t n) {
  const Eigen::Index p = sigma0.rows();
  if (n == 0 || sd_u.size() == 0) return Eigen::MatrixXd::Zero(p, p);
  if (sd_u.size() != p) throw std::invalid_argument("scatter_excess: " + std::to_string(sd_u.size()) + " sd for " + std::to_string(p) + " features");
  Eigen::VectorXd d(p);
  for (Eigen::Index i = 0; i < p; ++i) {
    const double s0 = std::sqrt(sigma0(i, i));
    d(i) = s0 > 0.0 ? std::max(1.0, sd_u(i) / s0) : 1.0;
  }
  return (d.asDiagonal() * sigma0 * d.asDiagonal() - sigma0) / static_cast<double>(n);
}

EmulatorPrediction QuadraticEmulator::predict(double u) const {
  const Eigen::Vector3d x(1.0, u, u * u);
  EmulatorPrediction p;
  p.mean = beta_.transpose() * x;
  const Eigen::Vector3d a = xtx_inv_ * x;
  p.covariance = (x.dot(a)) * sigma_;  // Var(x^T beta) = h(u) Sigma
  if (blocks_ > 0) {
    // The seeds' summed weights w_s in x^T beta = sum_k c_k y_k, c = X (X^T X)^{-1} x.
    const Eigen::VectorXd c = design_ * a;
    std::vector<double> w(blocks_, 0.0);
    for (Eigen::Index k = 0; k < c.size(); ++k) w[block_of_[static_cast<std::size_t>(k)]] += c(k);
    double ww = 0.0;
    for (double v : w) ww += v * v;
    p.covariance += ww * sigma_block_;
  }
  p.covariance.diagonal() += lof_;  // plus the lack-of-fit variance delta^2
  return p;
}

// ---------------------------------------------------------------------------------------------

namespace {
// The c >= lo with P(|Z| <= c) = erf(c / sqrt 2) = level for a standard normal Z, by bisection
// (erf(40 / sqrt 2) is 1 to double precision).
double two_sided_normal_quantile(double level, double lo = 0.0) {
  double hi = 40.0;
  for (int k = 0; k < 200 && hi - lo > 1e-12; ++k) {
    const double mid = 0.5 * (lo + hi);
    (std::erf(mid / std::sqrt(2.0)) < level ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}
}  // namespace

double implausibility_cutoff(std::size_t p) {
  if (p <= 1) return kImplausibilityCutoff;
  // erf(c / sqrt 2) must be (erf(3 / sqrt 2))^(1 / p).
  return two_sided_normal_quantile(
      std::pow(std::erf(kImplausibilityCutoff / std::sqrt(2.0)), 1.0 / static_cast<double>(p)), kImplausibilityCutoff);
}

double chi2_one_quantile(double level) {
  if (!(level > 0 && level < 1)) throw InputError("a chi-squared quantile needs a level in (0, 1), got " + fmt(level));
  const double z = two_sided_normal_quantile(level);
  return z * z;
}

double implausibility(const Eigen::VectorXd& y, const Eigen::VectorXd& mu, const Eigen::MatrixXd& V) {
  return ((y - mu).array().abs() / V.diagonal().array().sqrt()).maxCoeff();
}

double log_normal_density(const Eigen::VectorXd& y, const Eigen::VectorXd& mu, const Eigen::MatrixXd& V) {
  const auto llt = factor(V);
  const Eigen::VectorXd w = llt.matrixL().solve(y - mu);
  const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  // log N(y; mu, V) = -(d^T V^{-1} d + log det V + p log 2 pi) / 2
  return -0.5 * (w.squaredNorm() + logdet + static_cast<double>(y.size()) * kLog2Pi);
}

EffectFit fit_effect(const std::string& name, const EmulatorFn& emulator, const Observation& obs, std::size_t points) {
  EffectFit f;
  f.effect = name;
  const std::size_t m = std::max<std::size_t>(points, 3);
  std::vector<double> ll(m), w(m, 1.0 / static_cast<double>(m - 1));
  w.front() *= 0.5, w.back() *= 0.5;  // trapezoidal weights on [0, 1]
  f.min_implausibility = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < m; ++j) {
    const double u = static_cast<double>(j) / static_cast<double>(m - 1);
    const EmulatorPrediction p = emulator(u);
    const Eigen::MatrixXd V = obs.lab_cov + p.covariance;
    ll[j] = log_normal_density(obs.y, p.mean, V);
    f.min_implausibility = std::min(f.min_implausibility, implausibility(obs.y, p.mean, V));
    f.grid.push_back(u);
  }
  // Z = int p(y | u) p(u) du with p(u) = 1 on [0, 1].
  f.log_evidence = log_sum_exp(ll, w);
  f.posterior.resize(m);
  for (std::size_t j = 0; j < m; ++j) f.posterior[j] = std::exp(ll[j] - f.log_evidence);
  f.u_map = f.grid[static_cast<std::size_t>(std::max_element(ll.begin(), ll.end()) - ll.begin())];
  // Posterior quantiles from the cumulative trapezoidal integral, linear between grid points.
  std::vector<double> cdf(m, 0.0);
  for (std::size_t j = 1; j < m; ++j)
    cdf[j] = cdf[j - 1] + 0.5 * (f.posterior[j - 1] + f.posterior[j]) * (f.grid[j] - f.grid[j - 1]);
  auto quantile = [&](double q) {
    const double target = q * cdf.back();
    const std::size_t j = static_cast<std::size_t>(std::lower_bound(cdf.begin(), cdf.end(), target) - cdf.begin());
    if (j == 0) return f.grid.front();
    if (j >= m) return f.grid.back();
    const double span = cdf[j] - cdf[j - 1];
    return f.grid[j - 1] + (span > 0 ? (target - cdf[j - 1]) / span : 0.0) * (f.grid[j] - f.grid[j - 1]);
  };
  constexpr double kTail = 0.05;  // 90 % central interval
  f.u_low = quantile(kTail);
  f.u_high = quantile(1.0 - kTail);
  return f;
}

std::function<EmulatorPrediction(double, double)> additive_pair(const EmulatorFn& a, const EmulatorFn& b,
                                                                const Eigen::VectorXd& mu0, const Eigen::MatrixXd& c0) {
  return [a, b, mu0, c0](double u, double v) {
    const EmulatorPrediction pa = a(u), pb = b(v);
    return EmulatorPrediction{pa.mean + pb.mean - mu0, pa.covariance + pb.covariance + c0};
  };
}

PairFit fit_pair(const std::string& a, const std::string& b, const std::function<EmulatorPrediction(double, double)>& emulator,
                 const Observation& obs, std::size_t points) {
  PairFit f;
  f.a = a, f.b = b;
  const std::size_t m = std::max<std::size_t>(points, 3);
  auto at = [&](std::size_t j) { return static_cast<double>(j) / static_cast<double>(m - 1); };
  std::vector<double> ll(m * m), w(m * m);
  f.min_implausibility = std::numeric_limits<double>::infinity();
  std::size_t best = 0;
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < m; ++j) {
      const EmulatorPrediction p = emulator(at(i), at(j));
      const Eigen::MatrixXd V = obs.lab_cov + p.covariance;
      const std::size_t k = i * m + j;
      ll[k] = log_normal_density(obs.y, p.mean, V);
      f.min_implausibility = std::min(f.min_implausibility, implausibility(obs.y, p.mean, V));
      // Product trapezoidal weights on [0, 1]^2.
      const double wi = (i == 0 || i + 1 == m ? 0.5 : 1.0), wj = (j == 0 || j + 1 == m ? 0.5 : 1.0);
      w[k] = wi * wj / static_cast<double>((m - 1) * (m - 1));
      if (ll[k] > ll[best]) best = k;
    }
  f.log_evidence = log_sum_exp(ll, w);
  f.u_map = at(best / m), f.v_map = at(best % m);
  // Marginal posteriors on the grid (weights of the other axis), their 90 % intervals.
  std::vector<double> mu(m, 0.0), mv(m, 0.0);
  for (std::size_t i = 0; i < m; ++i)
    for (std::size_t j = 0; j < m; ++j) {
      const double p = w[i * m + j] * std::exp(ll[i * m + j] - f.log_evidence);
      mu[i] += p, mv[j] += p;
    }
  auto interval = [&](const std::vector<double>& mass, double& lo, double& hi) {
    std::vector<double> cdf(m, 0.0);
    double acc = 0.0;
    for (std::size_t i = 0; i < m; ++i) acc += mass[i], cdf[i] = acc;
    auto quantile = [&](double q) {
      const std::size_t i = static_cast<std::size_t>(std::lower_bound(cdf.begin(), cdf.end(), q * acc) - cdf.begin());
      return at(std::min(i, m - 1));
    };
    lo = quantile(0.05), hi = quantile(0.95);
  };
  interval(mu, f.u_low, f.u_high);
  interval(mv, f.v_low, f.v_high);
  return f;
}

double whitened_cosine(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::MatrixXd& V) {
  const auto llt = factor(V);
  const Eigen::VectorXd wa = llt.matrixL().solve(a), wb = llt.matrixL().solve(b);
  const double d = wa.norm() * wb.norm();
  return d > 0 ? wa.dot(wb) / d : 0.0;
}

// ---------------------------------------------------------------------------------------------

double null_threshold(std::vector<double> t, double false_rate) {
  if (!(false_rate > 0 && false_rate < 1)) throw InputError("a false-attribution rate must lie in (0, 1), got " + fmt(false_rate));
  const std::size_t m = t.size();
  const std::size_t need = static_cast<std::size_t>(std::ceil(1.0 / false_rate - 1.0 - 1e-9));
  // Conformal order statistic k = ceil((m + 1)(1 - alpha)); it exists only for k <= m.
  const std::size_t k = static_cast<std::size_t>(std::ceil((static_cast<double>(m) + 1.0) * (1.0 - false_rate) - 1e-9));
  if (m < need || k > m || k == 0)
    throw InputError("the no-effect threshold at a false-attribution rate of " + fmt(100 * false_rate) + " % needs at least " +
                     std::to_string(need) + " held-out data sets, got " + std::to_string(m));
  std::sort(t.begin(), t.end());
  return t[k - 1];
}

std::vector<Eigen::VectorXd> heldout_means(const Eigen::MatrixXd& H, std::size_t n, std::size_t max_sets) {
  const std::size_t N = static_cast<std::size_t>(H.rows());
  if (n == 0 || N < n)
    throw InputError("held-out data sets of " + std::to_string(n) + " replicates need at least " + std::to_string(n) +
                     " held-out baseline seeds, got " + std::to_string(N));
  std::vector<Eigen::VectorXd> out;
  std::vector<std::size_t> idx(n);
  std::iota(idx.begin(), idx.end(), 0);
  while (out.size() < max_sets) {
    Eigen::VectorXd m = Eigen::VectorXd::Zero(H.cols());
    for (std::size_t i : idx) m += H.row(static_cast<Eigen::Index>(i)).transpose();
    out.push_back(m / static_cast<double>(n));
    // Next combination in lexicographic order.
    std::size_t i = n;
    while (i > 0 && idx[i - 1] == N - n + (i - 1)) --i;
    if (i == 0) break;
    ++idx[i - 1];
    for (std::size_t j = i; j < n; ++j) idx[j] = idx[j - 1] + 1;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

std::string answer_name(Answer a) {
  switch (a) {
    case Answer::one_effect: return "one effect";
    case Answer::set: return "a set";
    case Answer::no_effect_needed: return "no effect needed";
    case Answer::not_detectable: return "not detectable at this specimen size";
    case Answer::no_single_effect: return "no single effect explains it";
    case Answer::pair: return "a pair";
  }
  return "";
}

namespace {

double log_evidence_none(const Eigen::VectorXd& mu0, const Eigen::MatrixXd& c0, const Observation& obs) {
  return log_normal_density(obs.y, mu0, obs.lab_cov + c0);
}

}  // namespace

double attribution_statistic(const std::vector<EffectModel>& effects, const Eigen::VectorXd& mu0,
                             const Eigen::MatrixXd& c0, const Observation& obs) {
  double best = -std::numeric_limits<double>::infinity();
  for (const auto& e : effects) best = std::max(best, fit_effect(e.name, e.emulator, obs, 101).log_evidence);
  return best - log_evidence_none(mu0, c0, obs);
}

namespace {
// An emulator that keeps what it predicted at each magnitude: the pair fits evaluate every effect
// at the same grid magnitudes once per partner.
EmulatorFn memoised(const EmulatorFn& f) {
  auto seen = std::make_shared<std::map<double, EmulatorPrediction>>();
  return [f, seen](double u) {
    auto it = seen->find(u);
    if (it == seen->end()) it = seen->emplace(u, f(u)).first;
    return it->second;
  };
}
}  // namespace

Decision decide(const std::vector<EffectModel>& effects, const Eigen::VectorXd& mu0, const Eigen::MatrixXd& c0,
                const Observation& obs, const DecisionSettings& s) {
  Decision d;
  d.cutoff = s.implausibility_cutoff;
  for (const auto& e : effects) d.fits.push_back(fit_effect(e.name, e.emulator, obs));
  std::sort(d.fits.begin(), d.fits.end(), [](const EffectFit& a, const EffectFit& b) { return a.log_evidence > b.log_evidence; });
  d.log_evidence_none = log_evidence_none(mu0, c0, obs);
  const Eigen::MatrixXd V0 = obs.lab_cov + c0;
  d.baseline_implausibility = implausibility(obs.y, mu0, V0);
  d.statistic = (d.fits.empty() ? d.log_evidence_none : d.fits.front().log_evidence) - d.log_evidence_none;
  for (const auto& f : d.fits)
    if (f.min_implausibility <= s.implausibility_cutoff) d.survivors.push_back(f.effect);
  auto model = [&](const std::string& n) -> const EffectModel& {
    return *std::find_if(effects.begin(), effects.end(), [&](const EffectModel& e) { return e.name == n; });
  };
  auto fit = [&](const std::string& n) -> const EffectFit& {
    return *std::find_if(d.fits.begin(), d.fits.end(), [&](const EffectFit& f) { return f.effect == n; });
  };
  auto magnitude = [&](const std::string& n, double u) {
    const auto& m = model(n);
    return m.from_unit ? m.from_unit(u) : u;
  };
  std::map<std::string, EmulatorFn> memo;
  auto pair_of = [&](const std::string& a, const std::string& b) {
    for (const std::string& n : {a, b})
      if (!memo.count(n)) memo.emplace(n, memoised(model(n).emulator));
    return fit_pair(a, b, additive_pair(memo.at(a), memo.at(b), mu0, c0), obs);
  };
  // d.pairs by evidence, and the best of them that the cutoff does not rule out (end: none).
  auto best_plausible_pair = [&] {
    std::sort(d.pairs.begin(), d.pairs.end(), [](const PairFit& x, const PairFit& y) { return x.log_evidence > y.log_evidence; });
    return std::find_if(d.pairs.begin(), d.pairs.end(),
                        [&](const PairFit& p) { return p.min_implausibility <= s.implausibility_cutoff; });
  };
  auto pair_words = [&](const PairFit& p) {
    std::ostringstream w;
    w << p.a << " at " << fmt(magnitude(p.a, p.u_map)) << " (90 % interval " << fmt(magnitude(p.a, p.u_low)) << " to "
      << fmt(magnitude(p.a, p.u_high)) << ") with " << p.b << " at " << fmt(magnitude(p.b, p.v_map)) << " ("
      << fmt(magnitude(p.b, p.v_low)) << " to " << fmt(magnitude(p.b, p.v_high)) << ")";
    return w.str();
  };
  std::ostringstream v;
  if (d.statistic < s.no_effect_threshold) {
    if (d.statistic <= 0) {
      d.answer = Answer::no_effect_needed;
      v << "No effect needed: no effect fits the data better than the baseline (log Bayes factor of the best, "
        << (d.fits.empty() ? std::string("-") : d.fits.front().effect) << ", " << fmt(d.statistic) << ").";
    } else {
      d.answer = Answer::not_detectable;
      v << "Not detectable at this specimen size: the best effect, " << d.fits.front().effect
        << ", fits better than the baseline by a log Bayes factor of " << fmt(d.statistic)
        << ", below the threshold " << fmt(s.no_effect_threshold)
        << " that held-out baseline seeds exceed at the stated false-attribution rate.";
    }
  } else if (d.survivors.empty()) {
    // Pairs of the best candidates by evidence, under the additive model.
    const std::size_t K = std::min(s.pair_candidates, d.fits.size());
    for (std::size_t i = 0; i < K; ++i)
      for (std::size_t j = i + 1; j < K; ++j) {
        const std::string &a = d.fits[i].effect, &b = d.fits[j].effect;
        d.pairs.push_back(pair_of(a, b));
      }
    const auto pair = best_plausible_pair();
    if (pair != d.pairs.end()) {
      d.answer = Answer::pair;
      d.set = {pair->a, pair->b};
      v << "A pair explains it: " << pair_words(*pair) << "; every single effect is ruled out (implausibility above "
        << fmt(s.implausibility_cutoff) << "), the pair's least implausibility is " << fmt(pair->min_implausibility)
        << ", log Bayes factor " << fmt(pair->log_evidence - d.log_evidence_none) << " against no effect (additive model).";
    } else {
      d.answer = Answer::no_single_effect;
      v << "No single effect explains it: the data depart from the baseline (log Bayes factor " << fmt(d.statistic)
        << " above the threshold " << fmt(s.no_effect_threshold) << "), but every effect is ruled out (implausibility above "
        << fmt(s.implausibility_cutoff) << " at every magnitude; the least implausible, "
        << std::min_element(d.fits.begin(), d.fits.end(),
                            [](const EffectFit& a, const EffectFit& b) { return a.min_implausibility < b.min_implausibility; })
               ->effect
        << ")" << (d.pairs.empty() ? std::string(".") : ", and so is every pair of the " + std::to_string(K) + " best.");
    }
  } else {
    const std::string& best = d.survivors.front();
    const EffectFit& fb = fit(best);
    const Eigen::VectorXd sig_best = model(best).emulator(fb.u_map).mean - mu0;
    d.set.push_back(best);
    for (std::size_t k = 1; k < d.survivors.size(); ++k) {
      const EffectFit& fk = fit(d.survivors[k]);
      const Eigen::VectorXd sig = model(d.survivors[k]).emulator(fk.u_map).mean - mu0;
      if (whitened_cosine(sig_best, sig, V0) >= s.collinear_cosine) d.set.push_back(d.survivors[k]);
    }
    d.answer = d.set.size() == 1 ? Answer::one_effect : Answer::set;
    // The best effect's partners: every effect outside its collinear set, paired with it.
    if (s.pair_candidates > 0)
      for (const auto& f : d.fits)
        if (std::find(d.set.begin(), d.set.end(), f.effect) == d.set.end()) d.pairs.push_back(pair_of(best, f.effect));
    const auto partner = best_plausible_pair();
    if (partner != d.pairs.end()) {
      d.partner = partner->b;
      d.partner_log_bayes = partner->log_evidence - fb.log_evidence;
    }
    if (partner != d.pairs.end() && d.partner_log_bayes > s.pair_threshold) {
      d.answer = Answer::pair;
      d.set = {best, partner->b};
      v << "A pair explains it: " << pair_words(*partner) << "; the pair beats " << best << " alone by a log Bayes factor of "
        << fmt(d.partner_log_bayes) << ", above the pair threshold " << fmt(s.pair_threshold)
        << " (additive model; log Bayes factor " << fmt(partner->log_evidence - d.log_evidence_none)
        << " against no effect, least implausibility " << fmt(partner->min_implausibility) << ").";
    } else if (d.set.size() == 1) {
      v << best << " explains the gap: magnitude " << fmt(magnitude(best, fb.u_map)) << " (90 % interval "
        << fmt(magnitude(best, fb.u_low)) << " to " << fmt(magnitude(best, fb.u_high)) << "), log Bayes factor "
        << fmt(d.statistic) << " against no effect.";
    } else {
      v << "One of: ";
      for (std::size_t k = 0; k < d.set.size(); ++k) v << (k ? ", " : "") << d.set[k];
      v << " (" << d.set.size() << " effects whose whitened signatures are collinear, cosine >= " << fmt(s.collinear_cosine)
        << "; best " << best << " at " << fmt(magnitude(best, fb.u_map)) << ", log Bayes factor " << fmt(d.statistic)
        << " against no effect).";
    }
    if (d.answer != Answer::pair && !d.partner.empty())
      // An infinite threshold answers no pair from the emulators (none, or realised: runs decide).
      v << " Best second effect: " << d.partner << " (log Bayes factor " << fmt(d.partner_log_bayes) << " of the pair over "
        << best << " alone"
        << (std::isfinite(s.pair_threshold) ? ", not above the pair threshold " + fmt(s.pair_threshold) : std::string(", emulated"))
        << ").";
  }
  d.text = v.str();
  return d;
}

// ---------------------------------------------------------------------------------------------

Detectability smallest_detectable(const EmulatorFn& emulator, const Eigen::VectorXd& mu0, const Eigen::VectorXd& sd,
                                  double k, const std::vector<std::string>& names, std::size_t points) {
  const std::size_t m = std::max<std::size_t>(points, 2);
  std::vector<double> shift(m);
  std::vector<Eigen::Index> which(m);
  auto at = [&](std::size_t j) { return static_cast<double>(j) / static_cast<double>(m - 1); };
  for (std::size_t j = 0; j < m; ++j) {
    const Eigen::VectorXd z = (emulator(at(j)).mean - mu0).cwiseAbs().cwiseQuotient(sd);
    shift[j] = z.maxCoeff(&which[j]);
  }
  auto name = [&](std::size_t j) {
    return which[j] < static_cast<Eigen::Index>(names.size()) ? names[static_cast<std::size_t>(which[j])]
                                                               : std::to_string(which[j]);
  };
  Detectability d;
  const std::size_t w = static_cast<std::size_t>(std::min_element(shift.begin(), shift.end()) - shift.begin());
  d.weakest = at(w);
  for (std::size_t j = w; j-- > 0;)
    if (shift[j] >= k) {
      d.below = at(j), d.observable_below = name(j);
      break;
    }
  for (std::size_t j = w + 1; j < m; ++j)
    if (shift[j] >= k) {
      d.above = at(j), d.observable_above = name(j);
      break;
    }
  return d;
}

// ---------------------------------------------------------------------------------------------

CurveBasis fit_curve_basis(const Eigen::MatrixXd& X, std::size_t k, const Eigen::VectorXd& floor) {
  const Eigen::Index n = X.rows(), p = X.cols();
  if (k == 0 || static_cast<Eigen::Index>(k) > std::min<Eigen::Index>(n - 1, p))
    throw InputError(std::to_string(k) + " principal component(s) of " + std::to_string(n) + " curves of " +
                     std::to_string(p) + " values: at most min(curves - 1, values) = " +
                     std::to_string(std::max<Eigen::Index>(0, std::min<Eigen::Index>(n - 1, p))));
  CurveBasis b;
  b.mean = X.colwise().mean().transpose();
  const Eigen::MatrixXd C = X.rowwise() - b.mean.transpose();
  b.scale = (C.array().square().colwise().sum() / static_cast<double>(n - 1)).sqrt().transpose();
  for (Eigen::Index j = 0; j < p; ++j) b.scale(j) = std::max(b.scale(j), floor.size() ? floor(j) : 0.0);
  for (Eigen::Index j = 0; j < p; ++j)
    if (!(b.scale(j) > 0)) b.scale(j) = 1.0;  // a column that never moves and has no floor: scores ignore it
  const Eigen::MatrixXd Z = C * b.scale.cwiseInverse().asDiagonal();
  // Sample covariance of the standardised curves, S = Z^T Z / (n - 1); its eigenvectors are the
  // principal components (Jolliffe, Principal Component Analysis, 2002, sec. 1.1).
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(Z.transpose() * Z / static_cast<double>(n - 1));
  const Eigen::Index K = static_cast<Eigen::Index>(k);
  b.components.resize(p, K);
  b.variances.resize(K);
  for (Eigen::Index j = 0; j < K; ++j) {  // eigenvalues come in increasing order
    b.components.col(j) = eig.eigenvectors().col(p - 1 - j);
    b.variances(j) = eig.eigenvalues()(p - 1 - j);
    if (!(b.variances(j) > 1e-12 * std::max(1.0, eig.eigenvalues()(p - 1))))
      throw InputError("principal component " + std::to_string(j + 1) + " of the seed ensemble has no variance; ask for fewer");
    // A sign convention: the largest-magnitude entry of each component is positive.
    Eigen::Index at;
    b.components.col(j).cwiseAbs().maxCoeff(&at);
    if (b.components(at, j) < 0) b.components.col(j) *= -1.0;
  }
  const double total = eig.eigenvalues().sum();
  b.explained = total > 0 ? b.variances.sum() / total : 0.0;
  return b;
}

Eigen::VectorXd curve_scores(const CurveBasis& b, const Eigen::VectorXd& x) {
  if (x.size() != b.mean.size())
    throw InputError("a curve of " + std::to_string(x.size()) + " values against a basis of " + std::to_string(b.mean.size()));
  const Eigen::VectorXd z = (x - b.mean).cwiseQuotient(b.scale);
  // Whitened score: e_k^T z / sqrt(lambda_k), unit variance over the ensemble.
  return (b.components.transpose() * z).cwiseQuotient(b.variances.cwiseSqrt());
}

// ---------------------------------------------------------------------------------------------

double overall_gap(const Eigen::VectorXd& y, const Eigen::VectorXd& m, const Eigen::VectorXd& sd) {
  // Root mean square of the gaps in replicate sd.
  return std::sqrt((y - m).cwiseQuotient(sd).squaredNorm() / static_cast<double>(y.size()));
}

namespace {

// Gradient of overall_gap with respect to m: -(y_i - m_i) / (sd_i^2 p G).
Eigen::VectorXd gap_gradient(const Eigen::VectorXd& y, const Eigen::VectorXd& m, const Eigen::VectorXd& sd) {
  const double G = overall_gap(y, m, sd);
  if (!(G > 0)) return Eigen::VectorXd::Zero(y.size());
  return -(y - m).cwiseQuotient(sd.cwiseAbs2()) / (static_cast<double>(y.size()) * G);
}

}  // namespace

ShrinkEstimate shrink_estimate(const Eigen::VectorXd& y, const Eigen::VectorXd& sd, const Eigen::VectorXd& mu0,
                               const Eigen::MatrixXd& c0, const EmulatorPrediction& pred, const Eigen::MatrixXd& base,
                               const Eigen::MatrixXd& eff) {
  const Eigen::Index S = base.rows();
  if (S < 2 || eff.rows() != S || base.cols() != y.size() || eff.cols() != y.size())
    throw InputError("a realised shrink needs at least 2 seeds run with and without the effect, got " +
                     std::to_string(std::min(base.rows(), eff.rows())));
  ShrinkEstimate r;
  r.seeds = static_cast<std::size_t>(S);
  r.before = overall_gap(y, mu0, sd);
  r.predicted_after = overall_gap(y, pred.mean, sd);
  r.predicted = r.before - r.predicted_after;
  // Delta method: Var(G(mu0) - G(mu)) ~ g0^T C0 g0 + g1^T C1 g1 (independent estimates).
  const Eigen::VectorXd g0 = gap_gradient(y, mu0, sd), g1 = gap_gradient(y, pred.mean, sd);
  r.predicted_se = std::sqrt(std::max(0.0, g0.dot(c0 * g0) + g1.dot(pred.covariance * g1)));
  const Eigen::MatrixXd D = eff - base;  // paired shifts of the S seeds
  auto shrink_of = [&](const Eigen::VectorXd& shift) { return r.before - overall_gap(y, mu0 + shift, sd); };
  const Eigen::VectorXd dbar = D.colwise().mean().transpose();
  r.realised_after = overall_gap(y, mu0 + dbar, sd);
  r.realised = r.before - r.realised_after;
  // Jackknife: theta_(j) from the S - 1 seeds without seed j.
  std::vector<double> theta(static_cast<std::size_t>(S));
  double tbar = 0;
  for (Eigen::Index j = 0; j < S; ++j) {
    const Eigen::VectorXd dj = (dbar * static_cast<double>(S) - D.row(j).transpose()) / static_cast<double>(S - 1);
    theta[static_cast<std::size_t>(j)] = shrink_of(dj);
    tbar += theta[static_cast<std::size_t>(j)] / static_cast<double>(S);
  }
  double ss = 0;
  for (double t : theta) ss += (t - tbar) * (t - tbar);
  r.realised_se = std::sqrt(static_cast<double>(S - 1) / static_cast<double>(S) * ss);
  // Jackknife bias correction, S theta - (S - 1) theta_(.) (Efron & Tibshirani 1993, eq. 10.8):
  // the gap is convex in the mean, so the plain estimate of the shrink is biased low by O(1/S).
  r.realised = static_cast<double>(S) * r.realised - static_cast<double>(S - 1) * tbar;
  r.realised_after = r.before - r.realised;
  return r;
}

}  // namespace analysis
