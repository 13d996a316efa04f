#include "expcap/landmarks/shape_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include "expcap/base/atomic_file.h"
#include "expcap/base/error.h"
#include "expcap/base/text_file.h"

namespace expcap::landmarks {
namespace {

bool AllFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }

Eigen::Matrix2Xd Centred(const Eigen::Matrix2Xd& m) {
  return m.colwise() - m.rowwise().mean();
}

// Rounds to `digits` significant decimal digits (0 = unchanged).
double Round(double v, int digits) {
  if (digits <= 0 || !std::isfinite(v) || v == 0.0) return v;
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return std::strtod(buf, nullptr);
}

nlohmann::json VectorToJson(const Eigen::VectorXd& v, int digits) {
  nlohmann::json out = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(Round(v[i], digits));
  return out;
}

const nlohmann::json& Member(const nlohmann::json& j, const char* key, const std::string& where) {
  if (!j.is_object()) throw Error(where + ": expected an object");
  auto it = j.find(key);
  if (it == j.end()) throw Error(where + "." + key + ": missing");
  return *it;
}

double NumberAt(const nlohmann::json& j, const std::string& where) {
  if (!j.is_number()) throw Error(where + ": expected a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw Error(where + ": not finite");
  return v;
}

int64_t IntAt(const nlohmann::json& j, const std::string& where) {
  if (!j.is_number_integer()) throw Error(where + ": expected an integer");
  return j.get<int64_t>();
}

Eigen::VectorXd VectorFromJson(const nlohmann::json& j, Eigen::Index expected_size,
                               const std::string& where) {
  if (!j.is_array()) throw Error(where + ": expected an array");
  if (expected_size >= 0 && static_cast<Eigen::Index>(j.size()) != expected_size) {
    throw Error(where + ": expected " + std::to_string(expected_size) + " numbers, got " +
                std::to_string(j.size()));
  }
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (size_t i = 0; i < j.size(); ++i) {
    v[static_cast<Eigen::Index>(i)] = NumberAt(j[i], where + "[" + std::to_string(i) + "]");
  }
  return v;
}

void CheckFormat(const nlohmann::json& j, const char* format, int version,
                 const std::string& where) {
  const auto& f = Member(j, "format", where);
  if (!f.is_string() || f.get<std::string>() != format) {
    throw Error(where + ": not an " + std::string(format) + " file (format field is " +
                f.dump() + ")");
  }
  const int64_t v = IntAt(Member(j, "version", where), where + ".version");
  if (v < 1 || v > version) {
    throw Error(where + ": " + format + " version " + std::to_string(v) +
                " is not supported (this expcap reads up to " + std::to_string(version) + ")");
  }
}

}  // namespace

Eigen::Matrix2Xd ToMatrix(const Shape& shape) {
  Eigen::Matrix2Xd m(2, kNumPoints);
  for (int i = 0; i < kNumPoints; ++i) m.col(i) = shape[i];
  return m;
}

Shape ShapeFromMatrix(const Eigen::Matrix2Xd& points) {
  Require(points.cols() == kNumPoints, "expected " + std::to_string(kNumPoints) +
                                           " points, got " + std::to_string(points.cols()));
  Shape s;
  for (int i = 0; i < kNumPoints; ++i) s[i] = points.col(i);
  return s;
}

Eigen::VectorXd Flatten(const Eigen::Matrix2Xd& points) {
  return Eigen::Map<const Eigen::VectorXd>(points.data(), points.size());
}

Eigen::Matrix2Xd Unflatten(const Eigen::VectorXd& flat) {
  Require(flat.size() % 2 == 0, "a flattened point set needs an even length, got " +
                                    std::to_string(flat.size()));
  return Eigen::Map<const Eigen::Matrix2Xd>(flat.data(), 2, flat.size() / 2);
}

Eigen::Matrix2Xd ApplyToPoints(const Affine2d& t, const Eigen::Matrix2Xd& points) {
  return (t.leftCols<2>() * points).colwise() + t.col(2);
}

Affine2d FitSimilarity(const Eigen::Matrix2Xd& from, const Eigen::Matrix2Xd& to,
                       std::span<const double> weights) {
  Require(from.cols() == to.cols(), "FitSimilarity: " + std::to_string(from.cols()) +
                                        " points against " + std::to_string(to.cols()));
  Require(weights.empty() || static_cast<Eigen::Index>(weights.size()) == from.cols(),
          "FitSimilarity: " + std::to_string(weights.size()) + " weights for " +
              std::to_string(from.cols()) + " points");
  const Eigen::Index n = from.cols();
  Eigen::VectorXd w = Eigen::VectorXd::Ones(n);
  for (size_t i = 0; i < weights.size(); ++i) {
    Require(std::isfinite(weights[i]) && weights[i] >= 0.0,
            "FitSimilarity: weight " + std::to_string(i) + " is negative or not finite");
    w[static_cast<Eigen::Index>(i)] = weights[i];
  }
  const double wsum = w.sum();
  Require(wsum > 0.0, "FitSimilarity: all weights are zero");
  Eigen::Vector2d mf = Eigen::Vector2d::Zero(), mt = Eigen::Vector2d::Zero();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (w[i] == 0.0) continue;
    Require(from.col(i).allFinite() && to.col(i).allFinite(),
            "FitSimilarity: point " + std::to_string(i) + " is not finite");
    mf += w[i] * from.col(i);
    mt += w[i] * to.col(i);
  }
  mf /= wsum;
  mt /= wsum;
  // For a similarity x -> s R x + t the least-squares optimum has, with centred points a_i, b_i,
  // s R = [[p, -q], [q, p]] where p = sum w a.b / sum w |a|^2, q = sum w (a x b) / sum w |a|^2
  // (the closed form of Umeyama's solution in 2-D; it never yields a reflection).
  double saa = 0.0, sp = 0.0, sq = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (w[i] == 0.0) continue;
    const Eigen::Vector2d a = from.col(i) - mf, b = to.col(i) - mt;
    saa += w[i] * a.squaredNorm();
    sp += w[i] * a.dot(b);
    sq += w[i] * (a.x() * b.y() - a.y() * b.x());
  }
  const double scale_ref = std::max(1.0, mf.cwiseAbs().maxCoeff());
  Require(saa > 1e-24 * wsum * scale_ref * scale_ref,
          "FitSimilarity: the points all coincide (no rotation or scale defined)");
  const double p = sp / saa, q = sq / saa;
  Affine2d t;
  t << p, -q, 0.0, q, p, 0.0;
  t.col(2) = mt - t.leftCols<2>() * mf;
  return t;
}

void ProcrustesOptions::Check() const {
  Require(max_iterations >= 1, "procrustes max_iterations must be >= 1");
  Require(std::isfinite(tolerance) && tolerance > 0.0, "procrustes tolerance must be > 0");
}

ProcrustesResult GeneralizedProcrustes(const std::vector<Eigen::Matrix2Xd>& sets,
                                       const ProcrustesOptions& options) {
  options.Check();
  Require(sets.size() >= 2, "Procrustes alignment needs at least 2 point sets, got " +
                                std::to_string(sets.size()));
  const Eigen::Index n = sets.front().cols();
  Require(n >= 2, "Procrustes alignment needs at least 2 points a set");
  for (size_t s = 0; s < sets.size(); ++s) {
    Require(sets[s].cols() == n, "Procrustes: set " + std::to_string(s) + " has " +
                                     std::to_string(sets[s].cols()) + " points, set 0 has " +
                                     std::to_string(n));
    Require(AllFinite(sets[s]), "Procrustes: set " + std::to_string(s) + " has a non-finite point");
  }
  auto normalise = [&](const Eigen::Matrix2Xd& m, const std::string& what) {
    Eigen::Matrix2Xd c = Centred(m);
    const double norm = c.norm();
    Require(norm > 0.0, "Procrustes: " + what + " has all points coincident");
    return Eigen::Matrix2Xd(c / norm);
  };
  ProcrustesResult result;
  // The gauge (orientation of the mean) is the first set's; see the header.
  const Eigen::Matrix2Xd reference = normalise(sets.front(), "set 0");
  Eigen::Matrix2Xd mean = reference;
  result.aligned.resize(sets.size());
  result.aligned_from_input.resize(sets.size());
  for (int it = 1; it <= options.max_iterations; ++it) {
    Eigen::Matrix2Xd sum = Eigen::Matrix2Xd::Zero(2, n);
    for (size_t s = 0; s < sets.size(); ++s) {
      result.aligned_from_input[s] = FitSimilarity(sets[s], mean);
      result.aligned[s] = ApplyToPoints(result.aligned_from_input[s], sets[s]);
      sum += result.aligned[s];
    }
    Eigen::Matrix2Xd next = normalise(sum / static_cast<double>(sets.size()), "the mean");
    // Re-fix the gauge: rotate the new mean onto the reference (rotation only; it is unit norm).
    const Affine2d g = FitSimilarity(next, reference);
    const double gs = std::hypot(g(0, 0), g(1, 0));
    Eigen::Matrix2d rot = g.leftCols<2>() / gs;
    next = rot * next;
    const double change = (next - mean).norm();
    mean = next;
    result.iterations = it;
    if (change < options.tolerance) {
      result.converged = true;
      break;
    }
  }
  // Final alignment onto the final mean so aligned[] and aligned_from_input[] match it exactly.
  for (size_t s = 0; s < sets.size(); ++s) {
    result.aligned_from_input[s] = FitSimilarity(sets[s], mean);
    result.aligned[s] = ApplyToPoints(result.aligned_from_input[s], sets[s]);
  }
  result.mean = mean;
  return result;
}

void PcaOptions::Check() const {
  Require(max_components >= 1, "pca max_components must be >= 1");
  Require(std::isfinite(min_variance_fraction) && min_variance_fraction >= 0.0 &&
              min_variance_fraction < 1.0,
          "pca min_variance_fraction must be in [0, 1)");
  Require(std::isfinite(max_explained_fraction) && max_explained_fraction > 0.0 &&
              max_explained_fraction <= 1.0,
          "pca max_explained_fraction must be in (0, 1]");
}

Pca Pca::Fit(const Eigen::MatrixXd& samples, const PcaOptions& options) {
  options.Check();
  const Eigen::Index n = samples.rows(), d = samples.cols();
  Require(n >= 2, "PCA needs at least 2 samples, got " + std::to_string(n));
  Require(d >= 1, "PCA needs samples of at least 1 dimension");
  Require(AllFinite(samples), "PCA: a sample is not finite");
  Pca pca;
  pca.num_samples_ = static_cast<int>(n);
  pca.mean_ = samples.colwise().mean().transpose();
  const Eigen::MatrixXd x = samples.rowwise() - pca.mean_.transpose();
  const double denom = static_cast<double>(n - 1);
  Eigen::VectorXd eigenvalues;  // ascending
  Eigen::MatrixXd eigenvectors;  // d x k
  if (d <= n) {
    const Eigen::MatrixXd cov = (x.transpose() * x) / denom;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(cov);
    Require(solver.info() == Eigen::Success, "PCA: the eigen-decomposition of the " +
                                                 std::to_string(d) + "x" + std::to_string(d) +
                                                 " covariance did not converge");
    eigenvalues = solver.eigenvalues();
    eigenvectors = solver.eigenvectors();
    pca.total_variance_ = cov.trace();
  } else {
    // More dimensions than samples: decompose the n x n Gram matrix instead (same non-zero
    // spectrum); u = X^T v / sqrt((n - 1) lambda).
    const Eigen::MatrixXd gram = (x * x.transpose()) / denom;
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(gram);
    Require(solver.info() == Eigen::Success, "PCA: the eigen-decomposition of the " +
                                                 std::to_string(n) + "x" + std::to_string(n) +
                                                 " Gram matrix did not converge");
    eigenvalues = solver.eigenvalues();
    eigenvectors = Eigen::MatrixXd::Zero(d, n);
    for (Eigen::Index k = 0; k < n; ++k) {
      if (eigenvalues[k] > 0.0) {
        eigenvectors.col(k) = x.transpose() * solver.eigenvectors().col(k);
        eigenvectors.col(k).normalize();
      }
    }
    pca.total_variance_ = gram.trace();
  }
  const Eigen::Index k_all = eigenvalues.size();
  const Eigen::Index limit =
      std::min<Eigen::Index>({options.max_components, d, n - 1});
  std::vector<Eigen::Index> keep;
  double explained = 0.0;
  for (Eigen::Index r = 0; r < k_all && static_cast<Eigen::Index>(keep.size()) < limit; ++r) {
    const Eigen::Index k = k_all - 1 - r;  // descending
    const double v = eigenvalues[k];
    if (!(v > 0.0) || v < options.min_variance_fraction * pca.total_variance_) break;
    if (pca.total_variance_ > 0.0 && explained >= options.max_explained_fraction) break;
    keep.push_back(k);
    explained += v / pca.total_variance_;
  }
  const auto m = static_cast<Eigen::Index>(keep.size());
  pca.components_.resize(d, m);
  pca.variances_.resize(m);
  for (Eigen::Index j = 0; j < m; ++j) {
    Eigen::VectorXd u = eigenvectors.col(keep[static_cast<size_t>(j)]);
    Eigen::Index at = 0;
    u.cwiseAbs().maxCoeff(&at);
    if (u[at] < 0.0) u = -u;
    pca.components_.col(j) = u;
    pca.variances_[j] = eigenvalues[keep[static_cast<size_t>(j)]];
  }
  return pca;
}

Eigen::VectorXd Pca::StandardDeviations() const { return variances_.cwiseSqrt(); }

Eigen::VectorXd Pca::ExplainedFractions() const {
  if (total_variance_ <= 0.0) return Eigen::VectorXd::Zero(variances_.size());
  return variances_ / total_variance_;
}

Eigen::VectorXd Pca::Project(const Eigen::VectorXd& x) const {
  Require(x.size() == mean_.size(), "PCA projection: vector of size " + std::to_string(x.size()) +
                                        " for a model of dimension " +
                                        std::to_string(mean_.size()));
  return components_.transpose() * (x - mean_);
}

Eigen::VectorXd Pca::Reconstruct(const Eigen::VectorXd& coefficients) const {
  Require(coefficients.size() <= components_.cols(),
          "PCA reconstruction: " + std::to_string(coefficients.size()) +
              " coefficients for a model of " + std::to_string(components_.cols()) +
              " components");
  return mean_ + components_.leftCols(coefficients.size()) * coefficients;
}

Eigen::VectorXd Pca::Residual(const Eigen::VectorXd& x) const {
  return x - Reconstruct(Project(x));
}

nlohmann::json Pca::ToJson(int digits) const {
  Require(digits >= 0 && digits <= 17, "PCA: significant digits must be in 0..17");
  nlohmann::json j;
  j["format"] = "expcap-pca";
  j["version"] = 1;
  j["dims"] = dims();
  j["samples"] = num_samples_;
  j["total_variance"] = Round(total_variance_, digits);
  j["mean"] = VectorToJson(mean_, digits);
  j["variances"] = VectorToJson(variances_, digits);
  nlohmann::json comps = nlohmann::json::array();
  for (Eigen::Index c = 0; c < components_.cols(); ++c) {
    comps.push_back(VectorToJson(components_.col(c), digits));
  }
  j["components"] = std::move(comps);
  return j;
}

Pca Pca::FromJson(const nlohmann::json& j, const std::string& where) {
  CheckFormat(j, "expcap-pca", 1, where);
  Pca pca;
  const int64_t dims = IntAt(Member(j, "dims", where), where + ".dims");
  Require(dims >= 1 && dims <= 1000000, where + ".dims: out of range");
  const int64_t samples = IntAt(Member(j, "samples", where), where + ".samples");
  Require(samples >= 2, where + ".samples: must be >= 2");
  pca.num_samples_ = static_cast<int>(samples);
  pca.total_variance_ = NumberAt(Member(j, "total_variance", where), where + ".total_variance");
  Require(pca.total_variance_ >= 0.0, where + ".total_variance: negative");
  pca.mean_ = VectorFromJson(Member(j, "mean", where), dims, where + ".mean");
  pca.variances_ = VectorFromJson(Member(j, "variances", where), -1, where + ".variances");
  const auto m = pca.variances_.size();
  Require(m <= dims, where + ".variances: more components than dimensions");
  for (Eigen::Index c = 0; c < m; ++c) {
    Require(pca.variances_[c] >= 0.0, where + ".variances[" + std::to_string(c) + "]: negative");
    Require(c == 0 || pca.variances_[c] <= pca.variances_[c - 1] * (1.0 + 1e-9),
            where + ".variances: not in decreasing order");
  }
  // Rounded files (ToJson with d significant digits) round each variance and the total by up to
  // 5 10^-d relative, so with every component kept the sum may exceed the total by that much:
  // 1e-3 admits d >= 4 (the writers refuse fewer digits).
  Require(pca.variances_.sum() <= pca.total_variance_ * (1.0 + 1e-3) + 1e-300,
          where + ".variances: sum exceeds total_variance");
  const auto& comps = Member(j, "components", where);
  Require(comps.is_array() && static_cast<Eigen::Index>(comps.size()) == m,
          where + ".components: expected " + std::to_string(m) + " columns (one per variance)");
  pca.components_.resize(dims, m);
  for (Eigen::Index c = 0; c < m; ++c) {
    pca.components_.col(c) = VectorFromJson(comps[static_cast<size_t>(c)], dims,
                                            where + ".components[" + std::to_string(c) + "]");
  }
  const Eigen::MatrixXd gram = pca.components_.transpose() * pca.components_;
  const double off = (gram - Eigen::MatrixXd::Identity(m, m)).cwiseAbs().maxCoeff();
  Require(m == 0 || off <= 1e-5, where + ".components: not orthonormal (off by " +
                                     std::to_string(off) + ")");
  if (m > 0 && off > 1e-12) {
    // A rounded file: restore exact orthonormality, keeping each column's direction (QR with
    // positive diagonal = Gram-Schmidt in column order).
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(pca.components_);
    Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(dims, m);
    const Eigen::MatrixXd r = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
    for (Eigen::Index c = 0; c < m; ++c) {
      if (r(c, c) < 0.0) q.col(c) = -q.col(c);
    }
    pca.components_ = q;
  }
  return pca;
}

void PdmOptions::Check() const {
  procrustes.Check();
  pca.Check();
}

void PdmFitOptions::Check() const {
  Require(std::isfinite(max_sigma) && max_sigma > 0.0, "pdm fit max_sigma must be > 0");
  Require(max_iterations >= 1, "pdm fit max_iterations must be >= 1");
  Require(std::isfinite(tolerance) && tolerance > 0.0, "pdm fit tolerance must be > 0");
}

PointDistributionModel::PointDistributionModel(Eigen::Matrix2Xd mean, Pca pca)
    : mean_(std::move(mean)), pca_(std::move(pca)) {}

PointDistributionModel PointDistributionModel::Build(const std::vector<Eigen::Matrix2Xd>& sets,
                                                     const PdmOptions& options,
                                                     const ProgressFn& progress) {
  options.Check();
  Require(sets.size() >= 3, "a shape model needs at least 3 training shapes, got " +
                                std::to_string(sets.size()));
  const auto total = static_cast<int64_t>(sets.size());
  ReportProgress(progress, 0, total);
  const ProcrustesResult gpa = GeneralizedProcrustes(sets, options.procrustes);
  // The aligned shapes still vary slightly along the four similarity motions of the mean
  // (translation, scale, rotation), because each was aligned by least squares, not projected.
  // Those directions belong to the pose, not the shape: remove them (a linearised tangent-space
  // projection, Cootes et al.), so the components are orthogonal to them and the alternating
  // pose/shape fit below converges fast instead of trading pose against shape.
  const Eigen::Index n = gpa.mean.cols();
  Eigen::MatrixXd pose(2 * n, 4);
  for (Eigen::Index i = 0; i < n; ++i) {
    pose.block<2, 4>(2 * i, 0) << 1.0, 0.0, gpa.mean(0, i), -gpa.mean(1, i),  //
        0.0, 1.0, gpa.mean(1, i), gpa.mean(0, i);
  }
  for (Eigen::Index c = 0; c < 4; ++c) pose.col(c).normalize();  // mutually orthogonal already
  const Eigen::VectorXd mean_flat = Flatten(gpa.mean);
  Eigen::MatrixXd rows(static_cast<Eigen::Index>(sets.size()), 2 * n);
  for (size_t s = 0; s < sets.size(); ++s) {
    Eigen::VectorXd d = Flatten(gpa.aligned[s]) - mean_flat;
    d -= pose * (pose.transpose() * d);
    rows.row(static_cast<Eigen::Index>(s)) = (mean_flat + d).transpose();
  }
  ReportProgress(progress, total, total);
  Pca pca = Pca::Fit(rows, options.pca);
  Eigen::Matrix2Xd mean = Unflatten(pca.mean());
  return PointDistributionModel(std::move(mean), std::move(pca));
}

PointDistributionModel PointDistributionModel::Build(const std::vector<Shape>& shapes,
                                                     const PdmOptions& options,
                                                     const ProgressFn& progress) {
  std::vector<Eigen::Matrix2Xd> sets;
  sets.reserve(shapes.size());
  for (size_t s = 0; s < shapes.size(); ++s) {
    Require(shapes[s].AllFinite(), "shape model: training shape " + std::to_string(s) +
                                       " has a non-finite point");
    sets.push_back(ToMatrix(shapes[s]));
  }
  return Build(sets, options, progress);
}

Eigen::Matrix2Xd PointDistributionModel::ShapeFromCoefficients(const Eigen::VectorXd& b) const {
  return Unflatten(pca_.Reconstruct(b));
}

PdmFit PointDistributionModel::Fit(const Eigen::Matrix2Xd& observed, std::span<const double> weights,
                                   const PdmFitOptions& options) const {
  options.Check();
  const Eigen::Index n = mean_.cols();
  Require(observed.cols() == n, "shape model fit: " + std::to_string(observed.cols()) +
                                    " observed points for a model of " + std::to_string(n));
  Require(weights.empty() || static_cast<Eigen::Index>(weights.size()) == n,
          "shape model fit: " + std::to_string(weights.size()) + " weights for " +
              std::to_string(n) + " points");
  std::vector<double> w(static_cast<size_t>(n), 1.0);
  int weighted = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto si = static_cast<size_t>(i);
    if (!weights.empty()) w[si] = weights[si];
    Require(std::isfinite(w[si]) && w[si] >= 0.0,
            "shape model fit: weight " + std::to_string(i) + " is negative or not finite");
    if (w[si] > 0.0) {
      Require(observed.col(i).allFinite(),
              "shape model fit: observed point " + std::to_string(i) + " is not finite");
      ++weighted;
    }
  }
  Require(weighted >= 2, "shape model fit: fewer than 2 points with a positive weight");
  // Points with weight 0 may be NaN: replace them by 0 so the products below stay finite.
  Eigen::Matrix2Xd y = observed;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (w[static_cast<size_t>(i)] == 0.0) y.col(i).setZero();
  }
  const Eigen::MatrixXd& u = pca_.components();
  const Eigen::Index m = u.cols();
  Eigen::VectorXd wflat(2 * n);
  for (Eigen::Index i = 0; i < n; ++i) wflat.segment<2>(2 * i).setConstant(w[static_cast<size_t>(i)]);
  // Normal matrix of the weighted coefficient solve, U^T W U, with a tiny ridge so that weights
  // that leave some component unobserved still give a unique (smallest) answer.
  Eigen::MatrixXd normal = u.transpose() * wflat.asDiagonal() * u;
  const double ridge = 1e-9 * std::max(1.0, normal.trace() / std::max<Eigen::Index>(1, m));
  normal += ridge * Eigen::MatrixXd::Identity(m, m);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
  Require(m == 0 || ldlt.info() == Eigen::Success, "shape model fit: singular normal equations");
  const Eigen::VectorXd limit = options.max_sigma * pca_.StandardDeviations();

  PdmFit fit;
  fit.coefficients = Eigen::VectorXd::Zero(m);
  Eigen::Matrix2Xd model = mean_;
  for (int it = 1; it <= options.max_iterations; ++it) {
    fit.iterations = it;
    fit.image_from_model = FitSimilarity(model, y, w);
    const Affine2d model_from_image = Inverse(fit.image_from_model);
    const Eigen::Matrix2Xd y_model = ApplyToPoints(model_from_image, y);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(m);
    if (m > 0) {
      b = ldlt.solve(u.transpose() * wflat.asDiagonal() * (Flatten(y_model) - pca_.mean()));
    }
    fit.clamped = false;
    for (Eigen::Index j = 0; j < m; ++j) {
      if (std::abs(b[j]) > limit[j]) {
        b[j] = std::copysign(limit[j], b[j]);
        fit.clamped = true;
      }
    }
    fit.coefficients = b;
    const Eigen::Matrix2Xd next = ShapeFromCoefficients(b);
    const double change = (next - model).cwiseAbs().maxCoeff();
    model = next;
    if (change < options.tolerance) break;
  }
  fit.image_from_model = FitSimilarity(model, y, w);
  fit.plausible_in_image = ApplyToPoints(fit.image_from_model, model);
  double sum = 0.0, wsum = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double wi = w[static_cast<size_t>(i)];
    if (wi == 0.0) continue;
    sum += wi * (fit.plausible_in_image.col(i) - y.col(i)).squaredNorm();
    wsum += wi;
  }
  fit.residual = std::sqrt(sum / wsum);
  return fit;
}

PointDistributionModel::ShapeFit PointDistributionModel::Fit(const Shape& observed,
                                                             std::span<const double> weights,
                                                             const PdmFitOptions& options) const {
  Require(num_points() == kNumPoints, "shape model has " + std::to_string(num_points()) +
                                          " points, not the " + std::to_string(kNumPoints) +
                                          " of a face");
  const PdmFit f = Fit(ToMatrix(observed), weights, options);
  return ShapeFit{ShapeFromMatrix(f.plausible_in_image), f.coefficients, f.image_from_model,
                  f.residual, f.clamped};
}

nlohmann::json PointDistributionModel::ToJson(int digits) const {
  nlohmann::json j;
  j["format"] = "expcap-pdm";
  j["version"] = 1;
  j["points"] = num_points();
  j["training_size"] = pca_.num_samples();
  j["provenance"] = provenance_;
  j["pca"] = pca_.ToJson(digits);
  return j;
}

PointDistributionModel PointDistributionModel::FromJson(const nlohmann::json& j,
                                                        const std::string& where) {
  CheckFormat(j, "expcap-pdm", 1, where);
  const int64_t points = IntAt(Member(j, "points", where), where + ".points");
  Require(points >= 2, where + ".points: must be >= 2");
  Pca pca = Pca::FromJson(Member(j, "pca", where), where + ".pca");
  Require(pca.dims() == 2 * points, where + ".pca: dimension " + std::to_string(pca.dims()) +
                                        " does not match " + std::to_string(points) + " points");
  std::string provenance;
  if (auto it = j.find("provenance"); it != j.end()) {
    Require(it->is_string(), where + ".provenance: expected a string");
    provenance = it->get<std::string>();
  }
  Eigen::Matrix2Xd mean = Unflatten(pca.mean());
  PointDistributionModel model(std::move(mean), std::move(pca));
  model.provenance_ = std::move(provenance);
  return model;
}

void PointDistributionModel::Save(const std::filesystem::path& path, int digits) const {
  WriteFileAtomically(path, ToJson(digits).dump() + "\n");
}

PointDistributionModel PointDistributionModel::Load(const std::filesystem::path& path) {
  return FromJson(ParseJsonText(ReadFileText(path, "a shape model"), path.string()), path.string());
}

PointDistributionModel PointDistributionModel::WithProvenance(std::string provenance) const {
  PointDistributionModel copy = *this;
  copy.provenance_ = std::move(provenance);
  return copy;
}

}  // namespace expcap::landmarks
