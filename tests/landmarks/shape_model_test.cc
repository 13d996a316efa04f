// Shape statistics against ground truth: similarities recovered exactly, PCA of samples from a
// known covariance recovers its axes and variances, Procrustes is invariant to similarities of its
// inputs, the PDM fit recovers in-model shapes under similarities and ignores zero-weight outliers,
// files round-trip bit-exactly, and the real 811 LFPW shapes give a sensible model.
#include "expcap/landmarks/shape_model.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <filesystem>
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <gtest/gtest.h>

#include "expcap/base/data_path.h"
#include "expcap/base/error.h"
#include "expcap/landmarks/formats.h"
#include "test_support.h"

namespace expcap::landmarks {
namespace {

Affine2d RandomSimilarity(std::mt19937& rng) {
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), log_scale(-3.0, 3.0),
      shift(-500, 500);
  const double a = angle(rng), s = std::exp(log_scale(rng));
  Affine2d t;
  t << s * std::cos(a), -s * std::sin(a), shift(rng), s * std::sin(a), s * std::cos(a), shift(rng);
  return t;
}

Eigen::Matrix2Xd RandomPoints(std::mt19937& rng, int n) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix2Xd m(2, n);
  for (int i = 0; i < n; ++i) m.col(i) = Eigen::Vector2d(g(rng), g(rng));
  return m;
}

TEST(FitSimilarity, RecoversRandomSimilaritiesExactly) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Matrix2Xd from = RandomPoints(rng, 3 + trial % 60);
    const Affine2d t = RandomSimilarity(rng);
    const Affine2d fit = FitSimilarity(from, ApplyToPoints(t, from));
    EXPECT_LT((fit - t).cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, t.cwiseAbs().maxCoeff()));
  }
}

TEST(FitSimilarity, IsTheLeastSquaresOptimumUnderNoise) {
  // Perturbing the fitted parameters in any direction never lowers the squared error.
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Matrix2Xd from = RandomPoints(rng, 20);
    Eigen::Matrix2Xd to = ApplyToPoints(RandomSimilarity(rng), from);
    for (Eigen::Index i = 0; i < to.size(); ++i) to.data()[i] += noise(rng);
    const Affine2d fit = FitSimilarity(from, to);
    const double best = (ApplyToPoints(fit, from) - to).squaredNorm();
    for (int k = 0; k < 4; ++k) {
      for (double eps : {-1e-4, 1e-4}) {
        Eigen::Vector4d p(fit(0, 0), fit(1, 0), fit(0, 2), fit(1, 2));
        p[k] += eps;
        Affine2d q;
        q << p[0], -p[1], p[2], p[1], p[0], p[3];
        EXPECT_GE((ApplyToPoints(q, from) - to).squaredNorm(), best - 1e-12);
      }
    }
  }
}

TEST(FitSimilarity, WeightsZeroIgnoreOutliers) {
  std::mt19937 rng(3);
  const Eigen::Matrix2Xd from = RandomPoints(rng, 10);
  const Affine2d t = RandomSimilarity(rng);
  Eigen::Matrix2Xd to = ApplyToPoints(t, from);
  to.col(4) += Eigen::Vector2d(1e3, -2e3);
  std::vector<double> w(10, 1.0);
  w[4] = 0.0;
  EXPECT_LT((FitSimilarity(from, to, w) - t).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_GT((FitSimilarity(from, to) - t).cwiseAbs().maxCoeff(), 1.0);
}

TEST(FitSimilarity, RefusesDegenerateInput) {
  Eigen::Matrix2Xd same(2, 4);
  same.setConstant(3.0);
  EXPECT_THROW(FitSimilarity(same, same), Error);
  EXPECT_THROW(FitSimilarity(Eigen::Matrix2Xd::Zero(2, 3), Eigen::Matrix2Xd::Zero(2, 4)), Error);
  Eigen::Matrix2Xd nan = Eigen::Matrix2Xd::Random(2, 4);
  nan(1, 2) = std::nan("");
  EXPECT_THROW(FitSimilarity(nan, Eigen::Matrix2Xd::Random(2, 4)), Error);
}

TEST(Procrustes, InvariantToRandomSimilaritiesOfTheInputs) {
  std::mt19937 rng(4);
  const Eigen::Matrix2Xd base = RandomPoints(rng, 12);
  std::vector<Eigen::Matrix2Xd> sets, moved;
  for (int s = 0; s < 30; ++s) {
    sets.push_back(base + 0.15 * RandomPoints(rng, 12));
    moved.push_back(ApplyToPoints(RandomSimilarity(rng), sets.back()));
  }
  const ProcrustesResult a = GeneralizedProcrustes(sets);
  const ProcrustesResult b = GeneralizedProcrustes(moved);
  ASSERT_TRUE(a.converged);
  ASSERT_TRUE(b.converged);
  EXPECT_NEAR(a.mean.norm(), 1.0, 1e-12);
  EXPECT_LT(a.mean.rowwise().mean().norm(), 1e-12);
  // The gauge is the first set's orientation, so the results agree up to one global rotation.
  const Affine2d g = FitSimilarity(b.mean, a.mean);
  EXPECT_NEAR(std::hypot(g(0, 0), g(1, 0)), 1.0, 1e-9);
  EXPECT_LT(g.col(2).norm(), 1e-9);
  for (size_t s = 0; s < sets.size(); ++s) {
    EXPECT_LT((ApplyToPoints(g, b.aligned[s]) - a.aligned[s]).cwiseAbs().maxCoeff(), 1e-8);
    // aligned_from_input maps the input onto the aligned set.
    EXPECT_LT((ApplyToPoints(b.aligned_from_input[s], moved[s]) - b.aligned[s]).norm(), 1e-10);
  }
}

TEST(Procrustes, MeanOfSimilarCopiesIsTheNormalisedShape) {
  std::mt19937 rng(5);
  const Eigen::Matrix2Xd base = RandomPoints(rng, 8);
  std::vector<Eigen::Matrix2Xd> sets;
  for (int s = 0; s < 5; ++s) sets.push_back(ApplyToPoints(RandomSimilarity(rng), base));
  const ProcrustesResult r = GeneralizedProcrustes(sets);
  const Affine2d t = FitSimilarity(base, r.mean);
  EXPECT_LT((ApplyToPoints(t, base) - r.mean).cwiseAbs().maxCoeff(), 1e-10);
  for (const auto& a : r.aligned) EXPECT_LT((a - r.mean).cwiseAbs().maxCoeff(), 1e-10);
}

// Samples of N(mu, Q diag(sigma^2) Q^T) for a random rotation Q.
struct KnownGaussian {
  Eigen::VectorXd mean;
  Eigen::MatrixXd axes;      // orthonormal columns, decreasing variance
  Eigen::VectorXd variances;
};

KnownGaussian MakeGaussian(std::mt19937& rng, int d) {
  KnownGaussian g;
  g.mean = Eigen::VectorXd::Zero(d);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int i = 0; i < d; ++i) g.mean[i] = 10.0 * n01(rng);
  Eigen::MatrixXd a(d, d);
  for (int i = 0; i < d * d; ++i) a.data()[i] = n01(rng);
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  g.axes = qr.householderQ() * Eigen::MatrixXd::Identity(d, d);
  g.variances.resize(d);
  for (int i = 0; i < d; ++i) g.variances[i] = 16.0 * std::pow(0.5, i);  // well separated
  return g;
}

Eigen::MatrixXd Sample(const KnownGaussian& g, int n, std::mt19937& rng) {
  std::normal_distribution<double> n01(0.0, 1.0);
  const auto d = g.mean.size();
  Eigen::MatrixXd rows(n, d);
  for (int s = 0; s < n; ++s) {
    Eigen::VectorXd z(d);
    for (Eigen::Index i = 0; i < d; ++i) z[i] = n01(rng) * std::sqrt(g.variances[i]);
    rows.row(s) = (g.mean + g.axes * z).transpose();
  }
  return rows;
}

TEST(Pca, RecoversTheAxesAndVariancesOfAKnownCovariance) {
  std::mt19937 rng(6);
  const KnownGaussian g = MakeGaussian(rng, 6);
  const Pca pca = Pca::Fit(Sample(g, 20000, rng), {.max_components = 6});
  ASSERT_EQ(pca.num_components(), 6);
  // Standard error of a variance estimate: sigma^2 sqrt(2/n) ~ 1 % at n = 20000; allow 5 %.
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(pca.variances()[j] / g.variances[j], 1.0, 0.05) << "component " << j;
    // Axis recovered up to sign; the nearest neighbour has half the variance, so the angle
    // error is small.
    EXPECT_GT(std::abs(pca.components().col(j).dot(g.axes.col(j))), 0.99) << "component " << j;
  }
  EXPECT_LT((pca.mean() - g.mean).norm(), 0.1);
  EXPECT_NEAR(pca.total_variance(), g.variances.sum(), 0.05 * g.variances.sum());
  const Eigen::MatrixXd gram = pca.components().transpose() * pca.components();
  EXPECT_LT((gram - Eigen::MatrixXd::Identity(6, 6)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Pca, ProjectReconstructAndResidualDecomposeEverySample) {
  std::mt19937 rng(7);
  const KnownGaussian g = MakeGaussian(rng, 10);
  const Eigen::MatrixXd rows = Sample(g, 200, rng);
  const Pca pca = Pca::Fit(rows, {.max_components = 4});
  ASSERT_EQ(pca.num_components(), 4);
  for (int s = 0; s < 200; ++s) {
    const Eigen::VectorXd x = rows.row(s).transpose();
    const Eigen::VectorXd r = pca.Project(x);
    const Eigen::VectorXd res = pca.Residual(x);
    EXPECT_LT((pca.Reconstruct(r) + res - x).cwiseAbs().maxCoeff(), 1e-12);
    // The residual is what the kept components cannot see.
    EXPECT_LT((pca.components().transpose() * res).cwiseAbs().maxCoeff(), 1e-10);
  }
  // Eq. 1 on a sample built from known coefficients gives them back.
  Eigen::VectorXd coeffs(4);
  coeffs << 1.5, -0.25, 2.0, 0.125;
  EXPECT_LT((pca.Project(pca.Reconstruct(coeffs)) - coeffs).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Pca, MoreDimensionsThanSamplesUsesTheGramMatrix) {
  std::mt19937 rng(8);
  const KnownGaussian g = MakeGaussian(rng, 40);
  const Eigen::MatrixXd rows = Sample(g, 12, rng);
  const Pca wide = Pca::Fit(rows, {.max_components = 40});
  EXPECT_EQ(wide.num_components(), 11);  // n - 1 directions have variance
  // Same spectrum as the d x d covariance computed directly.
  const Eigen::MatrixXd x = rows.rowwise() - rows.colwise().mean();
  const Eigen::MatrixXd cov = x.transpose() * x / 11.0;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(cov);
  for (int j = 0; j < 11; ++j) {
    EXPECT_NEAR(wide.variances()[j], es.eigenvalues()[39 - j], 1e-9 * es.eigenvalues()[39]);
  }
  for (int s = 0; s < 12; ++s) {
    EXPECT_LT(wide.Residual(rows.row(s).transpose()).norm(), 1e-9);
  }
}

TEST(Pca, OptionsBoundTheComponents) {
  std::mt19937 rng(9);
  const KnownGaussian g = MakeGaussian(rng, 8);
  const Eigen::MatrixXd rows = Sample(g, 500, rng);
  EXPECT_EQ(Pca::Fit(rows, {.max_components = 3}).num_components(), 3);
  const Pca half = Pca::Fit(rows, {.max_components = 8, .max_explained_fraction = 0.5});
  EXPECT_EQ(half.num_components(), 1);  // the first axis carries about 16/31.9 of the variance
  // Rank-deficient data: points on a line have one direction.
  Eigen::MatrixXd line(50, 3);
  for (int s = 0; s < 50; ++s) line.row(s) = (s * 0.1) * Eigen::RowVector3d(1, 2, 2);
  EXPECT_EQ(Pca::Fit(line, {.max_components = 3}).num_components(), 1);
  EXPECT_THROW(Pca::Fit(Eigen::MatrixXd::Zero(1, 3)), Error);
  EXPECT_THROW(Pca::Fit(rows, {.max_components = 0}), Error);
  Eigen::MatrixXd bad = rows;
  bad(3, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(Pca::Fit(bad), Error);
}

TEST(Pca, JsonRoundTripIsBitExactAndRoundedFilesStayOrthonormal) {
  std::mt19937 rng(10);
  const KnownGaussian g = MakeGaussian(rng, 9);
  const Pca pca = Pca::Fit(Sample(g, 300, rng), {.max_components = 5});
  const Pca back = Pca::FromJson(nlohmann::json::parse(pca.ToJson().dump()));
  EXPECT_EQ(back.mean(), pca.mean());
  EXPECT_EQ(back.components(), pca.components());
  EXPECT_EQ(back.variances(), pca.variances());
  EXPECT_EQ(back.total_variance(), pca.total_variance());
  EXPECT_EQ(back.num_samples(), pca.num_samples());

  const Pca rounded = Pca::FromJson(nlohmann::json::parse(pca.ToJson(7).dump()));
  const Eigen::MatrixXd gram = rounded.components().transpose() * rounded.components();
  EXPECT_LT((gram - Eigen::MatrixXd::Identity(5, 5)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((rounded.components() - pca.components()).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Pca, MalformedJsonIsRefusedWithTheFieldNamed) {
  std::mt19937 rng(11);
  const KnownGaussian g = MakeGaussian(rng, 4);
  const nlohmann::json good = Pca::Fit(Sample(g, 100, rng)).ToJson();
  auto expect_error = [](const nlohmann::json& j, const std::string& needle) {
    try {
      Pca::FromJson(j, "f.json");
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  nlohmann::json j = good;
  j["format"] = "expcap-shapes";
  expect_error(j, "not an expcap-pca file");
  j = good;
  j["version"] = 2;
  expect_error(j, "version 2");
  j = good;
  j["mean"].erase(0);
  expect_error(j, "f.json.mean");
  j = good;
  j["components"][1][0] = 5.0;
  expect_error(j, "not orthonormal");
  j = good;
  j["variances"][0] = -1.0;
  expect_error(j, "negative");
  j = good;
  j.erase("components");
  expect_error(j, "components: missing");
  j = good;
  j["components"][0][0] = "x";
  expect_error(j, "expected a number");
}

// A PDM over random shapes near a base shape, for the fit tests.
PointDistributionModel RandomModel(std::mt19937& rng, int points, int training) {
  const Eigen::Matrix2Xd base = RandomPoints(rng, points);
  std::vector<Eigen::Matrix2Xd> sets;
  // Three modes of variation plus a little noise, each training set under its own similarity.
  const Eigen::Matrix2Xd mode1 = RandomPoints(rng, points), mode2 = RandomPoints(rng, points),
                         mode3 = RandomPoints(rng, points);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int s = 0; s < training; ++s) {
    const Eigen::Matrix2Xd x = base + 0.2 * n01(rng) * mode1 + 0.1 * n01(rng) * mode2 +
                               0.05 * n01(rng) * mode3 + 0.002 * RandomPoints(rng, points);
    sets.push_back(ApplyToPoints(RandomSimilarity(rng), x));
  }
  PdmOptions options;
  options.pca.max_components = 6;
  return PointDistributionModel::Build(sets, options);
}

TEST(PointDistributionModel, FitOfAnInModelShapeUnderRandomSimilarityReturnsIt) {
  std::mt19937 rng(12);
  const PointDistributionModel pdm = RandomModel(rng, 59, 300);
  ASSERT_GE(pdm.pca().num_components(), 3);
  const Eigen::VectorXd sd = pdm.pca().StandardDeviations();
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::VectorXd b(sd.size());
    for (Eigen::Index j = 0; j < b.size(); ++j) b[j] = u(rng) * sd[j];
    const Affine2d t = RandomSimilarity(rng);
    const Eigen::Matrix2Xd truth = ApplyToPoints(t, pdm.ShapeFromCoefficients(b));
    const PdmFit fit = pdm.Fit(truth, {}, {.max_iterations = 200, .tolerance = 1e-14});
    const double scale = std::hypot(t(0, 0), t(1, 0));
    EXPECT_LT((fit.plausible_in_image - truth).cwiseAbs().maxCoeff(), 1e-6 * scale)
        << "trial " << trial;
    EXPECT_FALSE(fit.clamped);
    EXPECT_LT(fit.residual, 1e-6 * scale);
  }
}

TEST(PointDistributionModel, ZeroWeightOutlierIsIgnoredAndImplausibleShapesAreClamped) {
  std::mt19937 rng(13);
  const PointDistributionModel pdm = RandomModel(rng, 20, 200);
  const Eigen::VectorXd sd = pdm.pca().StandardDeviations();
  Eigen::VectorXd b = 0.5 * sd;
  const Affine2d t = RandomSimilarity(rng);
  const Eigen::Matrix2Xd truth = ApplyToPoints(t, pdm.ShapeFromCoefficients(b));
  Eigen::Matrix2Xd observed = truth;
  observed.col(7) = Eigen::Vector2d(std::nan(""), std::nan(""));  // lost by a tracker
  std::vector<double> w(20, 1.0);
  w[7] = 0.0;
  const PdmFit fit = pdm.Fit(observed, w, {.max_iterations = 300, .tolerance = 1e-14});
  const double scale = std::hypot(t(0, 0), t(1, 0));
  EXPECT_LT((fit.plausible_in_image - truth).cwiseAbs().maxCoeff(), 1e-5 * scale);

  // Coefficients far beyond 3 sigma come back clamped to 3 sigma.
  const Eigen::Matrix2Xd wild = ApplyToPoints(t, pdm.ShapeFromCoefficients(10.0 * sd));
  const PdmFit clamped = pdm.Fit(wild, {}, {.max_sigma = 3.0});
  EXPECT_TRUE(clamped.clamped);
  for (Eigen::Index j = 0; j < sd.size(); ++j) {
    EXPECT_LE(std::abs(clamped.coefficients[j]), 3.0 * sd[j] * (1 + 1e-12));
  }
  EXPECT_GT(clamped.residual, 0.0);
  EXPECT_THROW(pdm.Fit(observed), Error);  // NaN point with a positive weight
}

TEST(PointDistributionModel, SaveLoadRoundTripIsBitExact) {
  std::mt19937 rng(14);
  const PointDistributionModel pdm = RandomModel(rng, 15, 50).WithProvenance("random test shapes");
  testing::TempDir dir;
  pdm.Save(dir / "pdm.json");
  const PointDistributionModel back = PointDistributionModel::Load(dir / "pdm.json");
  EXPECT_EQ(back.mean_shape(), pdm.mean_shape());
  EXPECT_EQ(back.pca().components(), pdm.pca().components());
  EXPECT_EQ(back.pca().variances(), pdm.pca().variances());
  EXPECT_EQ(back.provenance(), "random test shapes");
  std::ofstream(dir / "bad.json") << "{\"format\": \"expcap-pdm\", \"version\": 1";
  EXPECT_THROW(PointDistributionModel::Load(dir / "bad.json"), Error);
  EXPECT_THROW(PointDistributionModel::Load(dir / "missing.json"), Error);
}

TEST(PointDistributionModel, RealLfpwShapesGiveACompactModelThatFitsHeldOutFaces) {
  EXPCAP_REQUIRE_SHARED_DATA("shapes/lfpw_train_68pt");
  const auto dir = testing::SharedDataDir() / "shapes/lfpw_train_68pt";
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() == ".pts") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_EQ(files.size(), 811u);
  std::vector<Shape> train, test;
  for (size_t i = 0; i < files.size(); ++i) {
    (i % 10 == 0 ? test : train).push_back(ReadPts(files[i]));
  }
  const PointDistributionModel pdm = PointDistributionModel::Build(train);
  // 98 % of the variance of 118 coordinates in far fewer components: faces are low-dimensional.
  EXPECT_LT(pdm.pca().num_components(), 40);
  EXPECT_GE(pdm.pca().ExplainedFractions().sum(), 0.98 - 1e-9);
  // Held-out faces are reproduced to a small fraction of their inter-ocular distance.
  double worst = 0.0, sum = 0.0;
  for (const Shape& s : test) {
    const auto fit = pdm.Fit(s);
    const double nme = NormalizedMeanError(fit.plausible_in_image, s);
    worst = std::max(worst, nme);
    sum += nme;
  }
  EXPECT_LT(sum / static_cast<double>(test.size()), 0.03);
  EXPECT_LT(worst, 0.10);
}

TEST(PointDistributionModel, ShippedModelIsFoundAndFitsItsOwnModes) {
  // models/shape_model_59.json, through the data search path (the source tree's models/).
  const PointDistributionModel pdm = PointDistributionModel::Load(FindDataFile("shape_model_59.json"));
  ASSERT_EQ(pdm.num_points(), kNumPoints);
  EXPECT_GE(pdm.pca().num_samples(), 800);
  EXPECT_FALSE(pdm.provenance().empty());
  std::mt19937 rng(15);
  const Eigen::VectorXd b = 1.5 * pdm.pca().StandardDeviations();
  const Affine2d t = RandomSimilarity(rng);
  const Shape truth = ShapeFromMatrix(ApplyToPoints(t, pdm.ShapeFromCoefficients(b)));
  const auto fit = pdm.Fit(truth, {}, {.max_sigma = 3.0, .max_iterations = 200, .tolerance = 1e-14});
  EXPECT_LT(NormalizedMeanError(fit.plausible_in_image, truth), 1e-6);
}

}  // namespace
}  // namespace expcap::landmarks
