#include "expcap/caricature/caricature.h"

#include <algorithm>
#include <cmath>

#include <Eigen/QR>

#include "expcap/base/error.h"
#include "expcap/caricature/face_model.h"
#include "expcap/landmarks/shape_model.h"
#include "expcap/normalize/canonical.h"

namespace expcap::caricature {
namespace {

namespace lm = expcap::landmarks;

void CheckIntensity(double k, const std::string& what) {
  // Beyond 10x even the adjustment cannot keep a face: such a value is a typo.
  Require(std::isfinite(k) && k >= 0.0 && k <= 10.0,
          what + " intensity must be in [0, 10] (1 = the face itself), got " + std::to_string(k));
}

// Least-squares affine map taking the columns of `from` onto those of `to` (>= 3 points, not
// collinear).
lm::Affine2d FitAffine(const Eigen::Matrix2Xd& from, const Eigen::Matrix2Xd& to) {
  const Eigen::Index n = from.cols();
  Eigen::MatrixXd a(n, 3);
  a.leftCols<2>() = from.transpose();
  a.col(2).setOnes();
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  Require(qr.rank() == 3, "caricature: the arrangement points are collinear");
  const Eigen::MatrixXd x = qr.solve(Eigen::MatrixXd(to.transpose()));  // 3 x 2
  lm::Affine2d t = x.transpose();
  return t;
}

}  // namespace

std::string_view ScoreRuleName(ScoreRule rule) {
  return rule == ScoreRule::kSigma ? "sigma" : "share";
}

std::optional<ScoreRule> ScoreRuleFromName(std::string_view name) {
  if (name == "sigma") return ScoreRule::kSigma;
  if (name == "share") return ScoreRule::kShare;
  return std::nullopt;
}

void CaricatureOptions::Check() const {
  CheckIntensity(shape, "shape");
  CheckIntensity(arrangement, "arrangement");
  for (const auto& [part, k] : part_shape) CheckIntensity(k, std::string(lm::PartName(part)));
  Require(std::isfinite(sigma_threshold) && sigma_threshold >= 0.0,
          "sigma threshold must be >= 0 standard deviations");
  Require(std::isfinite(sigma_full) && sigma_full > sigma_threshold,
          "sigma full must be larger than the sigma threshold");
  Require(std::isfinite(share_threshold) && share_threshold >= 0.0 && share_threshold < 1.0,
          "share threshold must be in [0, 1)");
  Require(std::isfinite(share_full) && share_full > share_threshold && share_full <= 1.0,
          "share full must be in (share threshold, 1]");
  adjust_options.Check();
}

double CaricatureOptions::ShapeIntensity(lm::Part part) const {
  auto it = part_shape.find(part);
  return it == part_shape.end() ? shape : it->second;
}

Eigen::VectorXd MagnificationFactors(const Eigen::VectorXd& r, const Eigen::VectorXd& sigma,
                                     double deviation_squared_norm, double intensity,
                                     const CaricatureOptions& options) {
  Require(r.size() == sigma.size(), "magnification: coefficients and deviations differ in size");
  const bool by_sigma = options.rule == ScoreRule::kSigma;
  const double t = by_sigma ? options.sigma_threshold : options.share_threshold;
  const double full = by_sigma ? options.sigma_full : options.share_full;
  Eigen::VectorXd k(r.size());
  for (Eigen::Index j = 0; j < r.size(); ++j) {
    double score = 0.0;
    if (by_sigma) {
      score = sigma[j] > 0.0 ? std::abs(r[j]) / sigma[j] : 0.0;
    } else {
      score = deviation_squared_norm > 0.0 ? r[j] * r[j] / deviation_squared_norm : 0.0;
    }
    if (score < t && options.zero_below_threshold) {
      k[j] = 0.0;
      continue;
    }
    // Linear ramp from the threshold to `full`: continuous in the face, so a face that changes a
    // little (a tracked frame) gives a caricature that changes a little.
    const double w = std::clamp((score - t) / (full - t), 0.0, 1.0);
    k[j] = 1.0 + (intensity - 1.0) * w;
  }
  return k;
}

Eigen::VectorXd ExaggerateVector(const lm::Pca& space, const Eigen::VectorXd& x, double intensity,
                                 const CaricatureOptions& options, Eigen::VectorXd* factors) {
  const Eigen::VectorXd d = x - space.mean();
  const Eigen::VectorXd r = space.Project(x);                 // eq. 1
  const Eigen::VectorXd e = d - space.components() * r;       // outside the m components
  const Eigen::VectorXd k =
      MagnificationFactors(r, space.StandardDeviations(), d.squaredNorm(), intensity, options);
  if (factors) *factors = k;
  return space.mean() + space.components() * k.cwiseProduct(r) + e;  // eq. 2 + residual
}

lm::Shape MergeParts(const std::map<lm::Part, Eigen::Matrix2Xd>& part_shapes,
                     const Eigen::Matrix2Xd& arrangement_x, const lm::Shape& reference) {
  Require(arrangement_x.cols() == lm::kNumArrangementPoints, "merge: expected 6 arrangement points");
  const Eigen::Matrix2Xd arrangement = ArrangementMatrix(reference);
  lm::Shape merged = reference;
  for (lm::Part part : kParts) {
    const auto idx = lm::PartPoints(part);
    auto it = part_shapes.find(part);
    const Eigen::Matrix2Xd shape_x = it != part_shapes.end() ? it->second : PartShape(reference, part);
    Require(shape_x.cols() == static_cast<Eigen::Index>(idx.size()),
            "merge: wrong number of points for " + std::string(lm::PartName(part)));
    Eigen::Vector2d offset;  // where the shape's centre goes
    if (const auto anchor = AnchorOf(part)) {
      const Eigen::Vector2d target = arrangement_x.col(static_cast<int>(*anchor));
      if (part == lm::Part::kNose) {
        // The nose's arrangement point is its bottom (point 32), not its centre.
        const auto at = std::find(idx.begin(), idx.end(), lm::kNoseBottom) - idx.begin();
        offset = target - shape_x.col(at);
      } else {
        offset = target;  // brows, eyes, mouth: arrangement point = centre
      }
    } else {
      // The jaw follows the arrangement as a whole.
      offset = lm::Apply(FitAffine(arrangement, arrangement_x), PartCentre(reference, part));
    }
    for (size_t i = 0; i < idx.size(); ++i) {
      merged[idx[i]] = shape_x.col(static_cast<Eigen::Index>(i)) + offset;
    }
  }
  return merged;
}

lm::Shape ComponentFace(const Eigenspace& space, std::optional<lm::Part> part, int component,
                        double sigmas) {
  const lm::Pca& pca = part ? space.part(*part) : space.arrangement;
  Require(component >= 0 && component < pca.num_components(),
          "component " + std::to_string(component) + " out of range (the space has " +
              std::to_string(pca.num_components()) + ")");
  Eigen::VectorXd r = Eigen::VectorXd::Zero(component + 1);
  r[component] = sigmas * std::sqrt(pca.variances()[component]);
  const Eigen::VectorXd moved = pca.Reconstruct(r);
  std::map<lm::Part, Eigen::Matrix2Xd> shapes;
  Eigen::Matrix2Xd arrangement = ArrangementMatrix(space.mean_face);
  if (part) {
    shapes[*part] = lm::Unflatten(moved);
  } else {
    arrangement = lm::Unflatten(moved);
  }
  return MergeParts(shapes, arrangement, space.mean_face);
}

namespace {

// One attempt at intensities scaled towards 1 by t (t = 1: as asked).
Caricature MakeAt(const lm::Shape& face_in_image, const Eigenspace& space,
                  const CaricatureOptions& options, double t) {
  CaricatureOptions o = options;
  auto scaled = [t](double k) { return 1.0 + t * (k - 1.0); };
  o.shape = scaled(options.shape);
  o.arrangement = scaled(options.arrangement);
  for (auto& [part, k] : o.part_shape) k = scaled(k);
  Caricature c;
  c.intensity_scale = t;
  c.canonical_from_image = normalize::TriangleCanonicalFromImage(face_in_image);
  c.input_in_canonical = lm::Apply(c.canonical_from_image, face_in_image);
  const lm::Shape& in = c.input_in_canonical;
  // Arrangement (3.2).
  const Eigen::Matrix2Xd arrangement = ArrangementMatrix(in);
  const Eigen::Matrix2Xd arrangement_x = lm::Unflatten(ExaggerateVector(
      space.arrangement, lm::Flatten(arrangement), o.arrangement, o, &c.arrangement_factors));
  // Shapes (3.1) placed at the exaggerated arrangement (3.3).
  std::map<lm::Part, Eigen::Matrix2Xd> shapes;
  for (lm::Part part : kParts) {
    shapes[part] = lm::Unflatten(ExaggerateVector(space.part(part), lm::Flatten(PartShape(in, part)),
                                                  o.ShapeIntensity(part), o, &c.part_factors[part]));
  }
  c.merged_in_canonical = MergeParts(shapes, arrangement_x, in);
  if (o.adjust) {
    c.adjustment = Adjust(c.merged_in_canonical, o.adjust_options);
  } else {
    c.adjustment.shape = c.merged_in_canonical;
    c.adjustment.before = CheckConstraints(c.merged_in_canonical, o.adjust_options.constraints);
    c.adjustment.after = c.adjustment.before;
  }
  c.in_canonical = c.adjustment.shape;
  c.in_image = lm::Apply(lm::Inverse(c.canonical_from_image), c.in_canonical);
  for (lm::Part part : kParts) {
    const Eigen::Vector2d a = PartExtent(in, part), b = PartExtent(c.in_canonical, part);
    c.size_ratio[part] =
        Eigen::Vector2d(a.x() > 0 ? b.x() / a.x() : 1.0, a.y() > 0 ? b.y() / a.y() : 1.0);
  }
  return c;
}

}  // namespace

Caricature MakeCaricature(const lm::Shape& face_in_image, const Eigenspace& space,
                          const CaricatureOptions& options) {
  options.Check();
  Require(face_in_image.AllFinite(), "caricature: the face has a non-finite point");
  Caricature c = MakeAt(face_in_image, space, options, 1.0);
  // Never drawn broken: when the adjustment cannot meet every constraint (a merge too far gone),
  // the exaggeration is backed off towards the input in steps and the first sound one is kept;
  // intensity_scale reports it. A face that is itself broken may stay so at t = 0 (reported).
  for (double t : {0.75, 0.5, 0.25, 0.0}) {
    if (!options.adjust || c.adjustment.ok()) break;
    c = MakeAt(face_in_image, space, options, t);
  }
  return c;
}

nlohmann::json CaricatureReport(const Caricature& c) {
  nlohmann::json j;
  nlohmann::json ratios = nlohmann::json::object();
  nlohmann::json factors = nlohmann::json::object();
  for (lm::Part part : kParts) {
    const std::string name(lm::PartName(part));
    ratios[name] = {{"width", c.size_ratio.at(part).x()}, {"height", c.size_ratio.at(part).y()}};
    const Eigen::VectorXd& k = c.part_factors.at(part);
    factors[name] = std::vector<double>(k.data(), k.data() + k.size());
  }
  factors["arrangement"] = std::vector<double>(c.arrangement_factors.data(),
                                               c.arrangement_factors.data() + c.arrangement_factors.size());
  j["size_ratio"] = std::move(ratios);
  j["factors"] = std::move(factors);
  j["adjustment"] = ToJson(c.adjustment);
  j["intensity_scale"] = c.intensity_scale;
  return j;
}

lm::Shape UniformExaggeration(const lm::Shape& face_in_image, const Eigenspace& space,
                              double intensity) {
  CheckIntensity(intensity, "uniform");
  Require(face_in_image.AllFinite(), "uniform exaggeration: the face has a non-finite point");
  const lm::Affine2d mean_from_image =
      lm::FitSimilarity(lm::ToMatrix(face_in_image), lm::ToMatrix(space.mean_face));
  const lm::Shape aligned = lm::Apply(mean_from_image, face_in_image);
  const lm::Shape exaggerated = space.mean_face + (aligned - space.mean_face) * intensity;
  return lm::Apply(lm::Inverse(mean_from_image), exaggerated);
}

}  // namespace expcap::caricature
