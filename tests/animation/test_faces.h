// Generated faces and expressions for the animation tests (known truth, no files).
#pragma once

#include <cmath>

#include "expcap/averaging/expression.h"
#include "expcap/landmarks/scheme.h"
#include "expcap/landmarks/shape.h"
#include "expcap/normalize/canonical.h"
#include "expcap/samples/synthetic.h"

namespace expcap::animation::testing {

// A generated person's neutral face in its own canonical frame.
inline landmarks::Shape CanonicalFace(int id, uint64_t seed) {
  const landmarks::Shape face = samples::MakePerson(id, seed).neutral_in_face;
  return landmarks::Apply(normalize::TriangleCanonicalFromImage(face), face);
}

// `face` with one part stretched about the part's centre by (sx, sy) along the shape's axes.
inline landmarks::Shape StretchPart(const landmarks::Shape& face, landmarks::Part part, double sx,
                                    double sy) {
  landmarks::Shape out = face;
  const Eigen::Vector2d c = face.MeanOf(landmarks::PartPoints(part));
  for (int i : landmarks::PartPoints(part)) {
    const Eigen::Vector2d d = face[i] - c;
    out[i] = c + Eigen::Vector2d(sx * d.x(), sy * d.y());
  }
  return out;
}

// The generator's population-mean expression `e` (displacements in IOD units, about canonical
// units) on a smooth rise to its apex at frame `apex` and back, `frames` frames at 25 fps.
inline averaging::Expression RampExpression(samples::Expression e, int frames, int apex,
                                            const landmarks::Shape& neutral_in_canonical) {
  averaging::Expression x;
  x.name = std::string(samples::ExpressionName(e));
  x.kind = averaging::ExpressionKind::kAverage;
  x.fps = 25;
  x.apex_index = apex;
  x.neutral_in_canonical = neutral_in_canonical;
  const landmarks::Shape d = samples::MeanExpressionDisplacement(e);
  for (int k = 0; k < frames; ++k) {
    const double a = k <= apex ? static_cast<double>(k) / apex
                               : 1.0 - 0.5 * static_cast<double>(k - apex) / (frames - apex);
    x.mean_displacement.push_back(d * a);
    x.stddev_displacement.push_back(landmarks::Shape::Zero());
  }
  return x;
}

inline double MaxDistance(const landmarks::Shape& a, const landmarks::Shape& b) {
  double d = 0;
  for (int i = 0; i < landmarks::kNumPoints; ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

}  // namespace expcap::animation::testing
