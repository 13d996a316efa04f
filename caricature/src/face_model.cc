#include "expcap/caricature/face_model.h"

namespace expcap::caricature {

namespace lm = expcap::landmarks;

std::optional<lm::ArrangementPoint> AnchorOf(lm::Part part) {
  switch (part) {
    case lm::Part::kBrowLeft: return lm::ArrangementPoint::kBrowLeft;
    case lm::Part::kBrowRight: return lm::ArrangementPoint::kBrowRight;
    case lm::Part::kEyeLeft: return lm::ArrangementPoint::kEyeLeft;
    case lm::Part::kEyeRight: return lm::ArrangementPoint::kEyeRight;
    case lm::Part::kNose: return lm::ArrangementPoint::kNoseBottom;
    case lm::Part::kMouth: return lm::ArrangementPoint::kMouth;
    case lm::Part::kJaw: return std::nullopt;
  }
  return std::nullopt;
}

Eigen::Vector2d PartCentre(const lm::Shape& shape, lm::Part part) {
  return shape.MeanOf(lm::PartPoints(part));
}

Eigen::Matrix2Xd PartShape(const lm::Shape& shape, lm::Part part) {
  const auto idx = lm::PartPoints(part);
  const Eigen::Vector2d c = PartCentre(shape, part);
  Eigen::Matrix2Xd m(2, static_cast<Eigen::Index>(idx.size()));
  for (size_t i = 0; i < idx.size(); ++i) m.col(static_cast<Eigen::Index>(i)) = shape[idx[i]] - c;
  return m;
}

Eigen::Matrix2Xd ArrangementMatrix(const lm::Shape& shape) {
  const auto pts = shape.ArrangementPoints();
  Eigen::Matrix2Xd m(2, lm::kNumArrangementPoints);
  for (int k = 0; k < lm::kNumArrangementPoints; ++k) m.col(k) = pts[static_cast<size_t>(k)];
  return m;
}

Eigen::Vector2d PartExtent(const lm::Shape& shape, lm::Part part) {
  const Eigen::Matrix2Xd m = PartShape(shape, part);
  return m.rowwise().maxCoeff() - m.rowwise().minCoeff();
}

}  // namespace expcap::caricature
