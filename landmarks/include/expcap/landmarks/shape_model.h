// Shape statistics shared by the tracker's shape model and the caricature eigenspaces (paper 3.1):
// least-squares similarity fits of point sets, generalised Procrustes alignment, principal
// component analysis (eq. 1 projection, eq. 2 reconstruction) and the point distribution model
// (PDM) of the 59 points. Everything works on any number of 2-D points (a whole face, one part,
// the six arrangement points), as 2xN matrices (column i = point i).
//
// Frames: a "model frame" is the frame of the Procrustes mean (centred on the origin, unit
// Frobenius norm, i.e. the root of the summed squared point distances from the centroid is 1).
// Transforms are named by what they map, e.g. image_from_model.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "expcap/base/progress.h"
#include "expcap/landmarks/shape.h"

namespace expcap::landmarks {

// Point set as a 2xN matrix and back (N = kNumPoints).
Eigen::Matrix2Xd ToMatrix(const Shape& shape);
Shape ShapeFromMatrix(const Eigen::Matrix2Xd& points);  // throws Error unless 59 columns
// Column-stacked vector (x0, y0, x1, y1, ...) of a 2xN matrix and back: the layout PCA sees.
Eigen::VectorXd Flatten(const Eigen::Matrix2Xd& points);
Eigen::Matrix2Xd Unflatten(const Eigen::VectorXd& flat);  // throws Error for an odd size
// y_i = t * [x_i; 1] for every column.
Eigen::Matrix2Xd ApplyToPoints(const Affine2d& t, const Eigen::Matrix2Xd& points);

// Least-squares similarity (rotation, uniform scale, translation; Umeyama 1991) minimising
// sum_i w_i |T from_i - to_i|^2. Unweighted when `weights` is empty. Throws expcap::Error when
// the sizes differ, a point or weight is not finite, a weight is negative, or the weighted `from`
// points all coincide (no scale or rotation defined).
Affine2d FitSimilarity(const Eigen::Matrix2Xd& from, const Eigen::Matrix2Xd& to,
                       std::span<const double> weights = {});

struct ProcrustesOptions {
  int max_iterations = 100;
  // Stops when the mean moves by less than this (Frobenius norm, model-frame units; the mean
  // itself has norm 1).
  double tolerance = 1e-12;
  void Check() const;  // throws expcap::Error naming the bad field
};

struct ProcrustesResult {
  // The Procrustes mean: centred on the origin, unit Frobenius norm. Its orientation is the one
  // of the first input set after centring and scaling (the rotation gauge has to be fixed by
  // something; the first set is as good as any and keeps the frame upright for upright inputs).
  Eigen::Matrix2Xd mean;
  std::vector<Eigen::Matrix2Xd> aligned;         // each input set in the mean's frame
  std::vector<Affine2d> aligned_from_input;      // the similarity that took it there
  int iterations = 0;
  bool converged = false;
};

// Generalised Procrustes analysis (Gower 1975): alternately aligns every set to the current mean
// by FitSimilarity and re-estimates the mean. Needs at least 2 sets of the same size (>= 2
// points, not all coincident). Throws expcap::Error otherwise.
ProcrustesResult GeneralizedProcrustes(const std::vector<Eigen::Matrix2Xd>& sets,
                                       const ProcrustesOptions& options = {});

struct PcaOptions {
  // Upper bound on the number of components kept (the paper uses m = 15); also bounded by the
  // dimension and by the number of samples - 1.
  int max_components = 15;
  // A component is kept only if its variance is at least this fraction of the total variance:
  // drops the numerically empty directions (e.g. the 4 similarity directions Procrustes removes).
  double min_variance_fraction = 1e-10;
  // Stop adding components once they explain this fraction of the total variance (1 = no limit).
  double max_explained_fraction = 1.0;
  void Check() const;
};

// Principal component analysis of row samples. Immutable once built. Variances are sample
// variances (divided by n - 1), in squared units of the samples.
class Pca {
 public:
  // An empty model (no dimensions); only Fit and FromJson make real ones.
  Pca() = default;
  // samples_rows: n x d, one sample a row. Throws expcap::Error for n < 2, d < 1, non-finite
  // samples, bad options, or an eigen-decomposition that does not succeed.
  static Pca Fit(const Eigen::MatrixXd& samples_rows, const PcaOptions& options = {});

  int dims() const { return static_cast<int>(mean_.size()); }
  int num_components() const { return static_cast<int>(variances_.size()); }
  int num_samples() const { return num_samples_; }
  const Eigen::VectorXd& mean() const { return mean_; }
  // d x m, orthonormal columns, ordered by decreasing variance; sign fixed so that each column's
  // entry of largest magnitude is positive (deterministic across runs and platforms).
  const Eigen::MatrixXd& components() const { return components_; }
  const Eigen::VectorXd& variances() const { return variances_; }  // per component
  Eigen::VectorXd StandardDeviations() const;
  // Total variance of the training samples (trace of the covariance), including the part the
  // dropped components carry.
  double total_variance() const { return total_variance_; }
  // variances() / total_variance().
  Eigen::VectorXd ExplainedFractions() const;

  // Eq. 1: r_j = (x - mean) . u_j / |u_j| (|u_j| = 1 here). Throws Error on a size mismatch.
  Eigen::VectorXd Project(const Eigen::VectorXd& x) const;
  // Eq. 2 with k_j = 1: mean + sum_j r_j u_j. r may be shorter than num_components() (the
  // remaining coefficients are 0); longer is an Error.
  Eigen::VectorXd Reconstruct(const Eigen::VectorXd& coefficients) const;
  // The part of x the components do not represent: x - Reconstruct(Project(x)).
  Eigen::VectorXd Residual(const Eigen::VectorXd& x) const;

  // {"format":"expcap-pca","version":1,"dims","samples","total_variance","mean","variances",
  //  "components":[[column 0...],...]}. significant_digits = 0 writes every double exactly (a
  // round trip is bit-exact); 1..17 rounds (for small shipped files). The reader validates the
  // sizes, finiteness, decreasing non-negative variances and orthonormality (to 1e-5 for rounded
  // files; columns are re-orthonormalised when off by more than 1e-12, so a rounded file still
  // has exactly orthonormal components).
  nlohmann::json ToJson(int significant_digits = 0) const;
  // `where` names the file/field in errors.
  static Pca FromJson(const nlohmann::json& j, const std::string& where = "pca");

 private:
  Eigen::VectorXd mean_;
  Eigen::MatrixXd components_;
  Eigen::VectorXd variances_;
  double total_variance_ = 0.0;
  int num_samples_ = 0;
};

struct PdmOptions {
  ProcrustesOptions procrustes;
  // The tracker's model keeps more components than a caricature part: 98 % of the shape variance
  // is plenty to regularise a tracked face without flattening its expression.
  PcaOptions pca{.max_components = 40, .min_variance_fraction = 1e-10,
                 .max_explained_fraction = 0.98};
  void Check() const;
};

struct PdmFitOptions {
  // Coefficients are clamped to +-max_sigma standard deviations of the training population
  // (3 sigma: 99.7 % of a Gaussian population keeps its shape).
  double max_sigma = 3.0;
  int max_iterations = 50;
  // Stops when no point moves more than this fraction of the model-frame norm between iterations.
  double tolerance = 1e-10;
  void Check() const;
};

struct PdmFit {
  Eigen::Matrix2Xd plausible_in_image;  // the model's shape closest to the observation, pixels
  Eigen::VectorXd coefficients;         // in model-frame units (not sigmas), after clamping
  Affine2d image_from_model = IdentityAffine();
  // Weighted RMS distance between plausible_in_image and the observation, image pixels.
  double residual = 0.0;
  int iterations = 0;
  bool clamped = false;  // some coefficient hit +-max_sigma
};

// Point distribution model (Cootes et al. 1995): Procrustes mean and PCA of the aligned shapes.
// Immutable once built.
class PointDistributionModel {
 public:
  // Builds from point sets in any frame (each set its own similarity). Throws expcap::Error for
  // fewer than 3 sets, mismatched sizes, non-finite points or bad options. Progress: sets aligned.
  static PointDistributionModel Build(const std::vector<Eigen::Matrix2Xd>& sets,
                                      const PdmOptions& options = {},
                                      const ProgressFn& progress = {});
  // The 59-point convenience; shapes must be finite.
  static PointDistributionModel Build(const std::vector<Shape>& shapes_in_image,
                                      const PdmOptions& options = {},
                                      const ProgressFn& progress = {});

  int num_points() const { return static_cast<int>(mean_.cols()); }
  const Eigen::Matrix2Xd& mean_shape() const { return mean_; }  // model frame
  const Pca& pca() const { return pca_; }
  // mean + sum_j b_j u_j in the model frame.
  Eigen::Matrix2Xd ShapeFromCoefficients(const Eigen::VectorXd& coefficients) const;

  // Fits the model to an observation: finds image_from_model and coefficients b minimising
  // sum_i w_i |image_from_model(mean + U b)_i - observed_i|^2 by alternating a weighted
  // similarity fit and a weighted least-squares solve for b, with b_j clamped to +-max_sigma
  // standard deviations. `weights` per point (>= 0, not all 0; empty = all 1); a point with
  // weight 0 (e.g. lost by the tracker, which may then be NaN) does not influence the fit and
  // gets the model's prediction. Throws expcap::Error on size mismatch, negative or non-finite
  // weights, non-finite observed points with positive weight, fewer than 2 weighted points.
  PdmFit Fit(const Eigen::Matrix2Xd& observed_in_image, std::span<const double> weights = {},
             const PdmFitOptions& options = {}) const;
  // The 59-point convenience (model must have 59 points).
  struct ShapeFit {
    Shape plausible_in_image;
    Eigen::VectorXd coefficients;
    Affine2d image_from_model = IdentityAffine();
    double residual = 0.0;
    bool clamped = false;
  };
  ShapeFit Fit(const Shape& observed_in_image, std::span<const double> weights = {},
               const PdmFitOptions& options = {}) const;

  // {"format":"expcap-pdm","version":1,"points":N,"training_size","provenance","mean":[[x,y]..],
  //  "pca":{...}}; significant_digits as Pca::ToJson.
  nlohmann::json ToJson(int significant_digits = 0) const;
  static PointDistributionModel FromJson(const nlohmann::json& j, const std::string& where);
  void Save(const std::filesystem::path& path, int significant_digits = 0) const;  // atomic
  static PointDistributionModel Load(const std::filesystem::path& path);

  // Free text saying where the training shapes came from (kept in the file).
  const std::string& provenance() const { return provenance_; }
  PointDistributionModel WithProvenance(std::string provenance) const;

 private:
  PointDistributionModel(Eigen::Matrix2Xd mean, Pca pca);
  Eigen::Matrix2Xd mean_;
  Pca pca_;
  std::string provenance_;
};

}  // namespace expcap::landmarks
