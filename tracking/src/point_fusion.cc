#include "expcap/tracking/point_fusion.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "expcap/base/error.h"

namespace expcap::tracking {
namespace {

bool OnJaw(int i) {
  static const std::array<bool, landmarks::kNumPoints> table = [] {
    std::array<bool, landmarks::kNumPoints> t{};
    for (const auto& info : landmarks::Points()) {
      t[static_cast<size_t>(info.index)] = info.part == landmarks::Part::kJaw;
    }
    return t;
  }();
  return table[static_cast<size_t>(i)];
}

}  // namespace

void PointFusionOptions::Check() const {
  const auto positive = [](double v, const char* name) {
    Require(std::isfinite(v) && v > 0 && v < 1.0,
            std::string("fusion: ") + name + " must be in (0, 1) IOD, got " + std::to_string(v));
  };
  positive(motion_noise_iod, "motion_noise_iod");
  positive(fit_noise_iod, "fit_noise_iod");
  positive(fit_noise_jaw_iod, "fit_noise_jaw_iod");
  positive(initial_sigma_iod, "initial_sigma_iod");
  Require(std::isfinite(dead_zone_iod) && dead_zone_iod >= 0 && dead_zone_iod < 1.0,
          "fusion: dead_zone_iod must be in [0, 1) IOD, got " + std::to_string(dead_zone_iod));
  Require(std::isfinite(gate) && gate >= 1.0,
          "fusion: gate must be >= 1 standard deviation, got " + std::to_string(gate));
  Require(gate_confidence >= 0 && gate_confidence <= 1.0,
          "fusion: gate_confidence must be in [0, 1], got " + std::to_string(gate_confidence));
  Require(adapt_rate >= 0 && adapt_rate <= 1.0,
          "fusion: adapt_rate must be in [0, 1], got " + std::to_string(adapt_rate));
  Require(min_confidence > 0 && min_confidence <= 1.0,
          "fusion: min_confidence must be in (0, 1], got " + std::to_string(min_confidence));
}

PointFusion::PointFusion(const PointFusionOptions& options) : options_(options) {
  options_.Check();
}

double PointFusion::Iod() const { return std::max(shape_.InterOcularDistance(), 1.0); }

void PointFusion::Reset(const landmarks::Shape& shape_in_image) {
  shape_ = shape_in_image;
  const double s = options_.initial_sigma_iod * Iod();
  variance_.fill(s * s);
  variance_after_ = variance_;
  q_.fill(options_.motion_noise_iod * options_.motion_noise_iod);
  weight_since_.fill(0.0);
  confidence_.fill(1.0);
}

void PointFusion::Predict(const landmarks::Shape& tracked_in_image,
                          const std::array<double, landmarks::kNumPoints>& confidence) {
  shape_ = tracked_in_image;
  const double iod2 = Iod() * Iod();
  for (size_t k = 0; k < variance_.size(); ++k) {
    const double c = std::max(confidence[k], options_.min_confidence);
    variance_[k] += q_[k] * iod2 / (c * c);
    weight_since_[k] += 1.0 / (c * c);
    confidence_[k] = confidence[k];
  }
}

void PointFusion::Update(const landmarks::Shape& fit_in_image,
                         const std::array<double, landmarks::kNumPoints>* dead_zone_iod) {
  const double iod = Iod();
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    const Eigen::Vector2d& z = fit_in_image[i];
    if (!z.allFinite()) continue;
    const size_t k = static_cast<size_t>(i);
    const double sr = (OnJaw(i) ? options_.fit_noise_jaw_iod : options_.fit_noise_iod) * iod;
    Eigen::Vector2d innovation = z - shape_[i];
    const double dead = (dead_zone_iod ? (*dead_zone_iod)[k] : options_.dead_zone_iod) * iod;
    if (dead > 0) {
      const double len = innovation.norm();
      innovation *= len > dead ? 1.0 - dead / len : 0.0;
    }
    const double e2 = 0.5 * innovation.squaredNorm();  // per coordinate
    const double r = sr * sr;
    if (weight_since_[k] > 0 && options_.adapt_rate > 0) {
      const double floor = options_.motion_noise_iod * options_.motion_noise_iod;
      const double q_now = std::max(0.0, e2 - r - variance_after_[k]) / weight_since_[k] / (iod * iod);
      q_[k] = std::max(floor, (1.0 - options_.adapt_rate) * q_[k] + options_.adapt_rate * q_now);
    }
    if (confidence_[k] < options_.gate_confidence &&
        e2 > options_.gate * options_.gate * (variance_[k] + r)) {
      variance_[k] = std::max(variance_[k], e2);
    }
    const double gain = variance_[k] / (variance_[k] + r);
    shape_[i] += gain * innovation;
    variance_[k] *= 1.0 - gain;
    variance_after_[k] = variance_[k];
    weight_since_[k] = 0.0;
  }
}

double PointFusion::sigma_px(int i) const { return std::sqrt(variance_[static_cast<size_t>(i)]); }

double PointFusion::mean_sigma_iod() const {
  double sum = 0.0;
  for (double v : variance_) sum += std::sqrt(v);
  return sum / landmarks::kNumPoints / Iod();
}

}  // namespace expcap::tracking
