#include "expcap/tracking/block_matcher.h"

#include <algorithm>
#include <array>
#include <stdexcept>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "expcap/base/error.h"

namespace expcap::tracking {
namespace {

constexpr std::pair<MatchCost, std::string_view> kCostNames[] = {
    {MatchCost::kSad, "sad"}, {MatchCost::kSsd, "ssd"}, {MatchCost::kZncc, "zncc"}};
constexpr std::pair<SearchStrategy, std::string_view> kStrategyNames[] = {
    {SearchStrategy::kFull, "full"},
    {SearchStrategy::kDiamond, "diamond"},
    {SearchStrategy::kPyramid, "pyramid"}};
constexpr std::pair<Subpixel, std::string_view> kSubpixelNames[] = {
    {Subpixel::kNone, "none"}, {Subpixel::kParabola, "parabola"}, {Subpixel::kLeastSquares, "lsq"}};

template <typename E, size_t N>
std::string_view NameOf(const std::pair<E, std::string_view> (&table)[N], E value) {
  for (const auto& [v, name] : table) {
    if (v == value) return name;
  }
  return "?";
}

template <typename E, size_t N>
std::optional<E> FromName(const std::pair<E, std::string_view> (&table)[N],
                          std::string_view name) {
  for (const auto& [v, n] : table) {
    if (n == name) return v;
  }
  return std::nullopt;
}

// Bilinear samples along one row of a patch wholly inside the image (every sample's 2x2
// neighbourhood inside): n samples from image position (x, y), stepping (a, d) per sample;
// (x, y) is left at the position after the last. SamplePatch and LazyWindow both sample with
// this, so their samples are the same bit for bit.
inline void SampleRunInside(const uint8_t* base, size_t step, double& x, double& y, double a,
                            double d, int n, float* dst) {
  for (int u = 0; u < n; ++u, x += a, y += d) {
    const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
    const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
    const uint8_t* p = base + static_cast<size_t>(y0) * step + x0;
    const float top = p[0] + fx * (p[1] - p[0]);
    const float bot = p[step] + fx * (p[step + 1] - p[step]);
    *dst++ = top + fy * (bot - top);
  }
}

// Whether the size x size patch through image_from_patch has its four corners (so, being a
// parallelogram, every sample) at least a pixel inside the image's last row and column: then no
// sample needs clamping. SamplePatch and LazyWindow decide their path by this one test.
bool CornersInside(const cv::Mat& gray, const landmarks::Affine2d& m, int size) {
  const double max_x = gray.cols - 1, max_y = gray.rows - 1, s1 = size - 1;
  for (const auto& [u, v] : {std::pair{0.0, 0.0}, {s1, 0.0}, {0.0, s1}, {s1, s1}}) {
    const double x = m(0, 0) * u + m(0, 1) * v + m(0, 2), y = m(1, 0) * u + m(1, 1) * v + m(1, 2);
    if (!(x >= 0 && y >= 0 && x < max_x && y < max_y)) return false;
  }
  return true;
}

// Template statistics that every offset reuses: zero-mean copy and its norm (for ZNCC).
struct TemplateStats {
  std::vector<float> zero_mean;  // (t - mean) * weight
  double norm = 0.0;
  double count = 0.0;  // sum of weights
};

// Fills `s` (its buffer reused: no allocation once warm); S is TemplateStats or RefineTerms.
template <typename S>
void StatsOf(const Patch& t, S& s) {
  const bool weighted = !t.weight.empty();
  double mean = 0.0, n = 0.0;
  for (size_t i = 0; i < t.px.size(); ++i) {
    const double w = weighted ? t.weight[i] : 1.0;
    mean += w * t.px[i];
    n += w;
  }
  mean /= std::max(n, 1.0);
  s.zero_mean.resize(t.px.size());
  double sq = 0.0;
  for (size_t i = 0; i < t.px.size(); ++i) {
    const double w = weighted ? t.weight[i] : 1.0;
    s.zero_mean[i] = static_cast<float>(w * (t.px[i] - mean));
    sq += static_cast<double>(s.zero_mean[i]) * s.zero_mean[i];
  }
  s.norm = std::sqrt(sq);
  s.count = n;
}

// Evaluates the cost of placing the template at integer offsets of one window, caching results
// so that descent strategies and the parabola fit never compute an offset twice.
class CostSurface {
 public:
  // Up to three surfaces are alive at once (a pyramid's coarse and fine level, and one in
  // MatchBlockNear/RefineOffset after them): each takes one of per-thread buffer sets, so matching
  // a block allocates nothing once the buffers have grown (perf: the allocations were 2-4 % of a
  // tracking run). The template statistics are computed on the first cost evaluation only
  // (RefineOffset's least-squares path evaluates none).
  // `lazy`: the window's sampler when `window` is a LazyWindow's patch (each evaluation then
  // samples what it reads first), else nullptr.
  // `given`: the template's statistics computed before (RefineTerms), else computed here.
  CostSurface(const Patch& templ, const Patch& window, MatchCost cost, LazyWindow* lazy = nullptr,
              const RefineTerms* given = nullptr)
      : t_(templ), w_(window), lazy_(lazy), given_(given), cost_(cost),
        radius_((window.size - templ.size) / 2),
        side_(2 * radius_ + 1), buffers_(Acquire()), cache_(buffers_->cache), ncc_(buffers_->ncc),
        stamp_(buffers_->stamp), stats_(buffers_->stats) {
    // An offset's cost is cached when its stamp is this surface's generation: the buffers are
    // not refilled for every surface (3 a point, 289 offsets each; perf: 0.7 % of a track).
    const size_t n = static_cast<size_t>(side_ * side_);
    cache_.resize(n);
    ncc_.resize(n);
    if (stamp_.size() < n || ++buffers_->generation == 0) {
      stamp_.assign(std::max(n, stamp_.size()), 0);
      buffers_->generation = 1;
    }
    generation_ = buffers_->generation;
  }
  ~CostSurface() { buffers_->in_use = false; }
  CostSurface(const CostSurface&) = delete;
  CostSurface& operator=(const CostSurface&) = delete;

  int radius() const { return radius_; }
  int evaluations() const { return evaluations_; }
  LazyWindow* lazy() const { return lazy_; }
  bool Inside(int dx, int dy) const {
    return std::abs(dx) <= radius_ && std::abs(dy) <= radius_;
  }

  double Cost(int dx, int dy) {
    const size_t k = Index(dx, dy);
    if (stamp_[k] != generation_) {
      Evaluate(dx, dy, k);
      stamp_[k] = generation_;
    }
    return cache_[k];
  }
  double NccAt(int dx, int dy) {
    Cost(dx, dy);
    const size_t k = Index(dx, dy);
    if (cost_ != MatchCost::kZncc) ncc_[k] = ComputeNcc(dx, dy);
    return ncc_[k];
  }

 private:
  size_t Index(int dx, int dy) const {
    return static_cast<size_t>((dy + radius_) * side_ + (dx + radius_));
  }

  void Evaluate(int dx, int dy, size_t k) {
    ++evaluations_;
    if (!have_stats_) {
      if (given_ != nullptr && given_->size == t_.size) {
        stats_.zero_mean.assign(given_->zero_mean.begin(), given_->zero_mean.end());
        stats_.norm = given_->norm;
        stats_.count = given_->count;
      } else {
        StatsOf(t_, stats_);
      }
      have_stats_ = true;
    }
    const int b = t_.size;
    const int x0 = radius_ + dx, y0 = radius_ + dy;
    if (lazy_ != nullptr) lazy_->Need(x0, y0, b, b);
    const float* tp = t_.px.data();
    const bool weighted = !t_.weight.empty();
    const float* mp = weighted ? t_.weight.data() : nullptr;
    if (cost_ == MatchCost::kZncc) {
      const float* tz = stats_.zero_mean.data();
      float sw = 0.f, sww = 0.f, swt = 0.f;
      for (int y = 0; y < b; ++y) {
        const float* wr = w_.px.data() + static_cast<size_t>((y0 + y) * w_.size + x0);
        const float* tr = tz + static_cast<size_t>(y * b);
        if (weighted) {
          const float* mr = mp + static_cast<size_t>(y * b);
#pragma omp simd reduction(+ : sw, sww, swt)
          for (int x = 0; x < b; ++x) {
            const float wm = wr[x] * mr[x];
            sw += wm;
            sww += wm * wr[x];
            swt += wr[x] * tr[x];
          }
        } else {
#pragma omp simd reduction(+ : sw, sww, swt)
          for (int x = 0; x < b; ++x) {
            sw += wr[x];
            sww += wr[x] * wr[x];
            swt += wr[x] * tr[x];
          }
        }
      }
      const double n = std::max(stats_.count, 1.0);
      const double var = static_cast<double>(sww) - static_cast<double>(sw) * sw / n;
      const double denom = std::sqrt(std::max(var, 0.0)) * stats_.norm;
      const double ncc = denom > 1e-6 ? swt / denom : 0.0;
      ncc_[k] = ncc;
      cache_[k] = 1.0 - ncc;
      return;
    }
    float acc = 0.f;
    for (int y = 0; y < b; ++y) {
      const float* wr = w_.px.data() + static_cast<size_t>((y0 + y) * w_.size + x0);
      const float* tr = tp + static_cast<size_t>(y * b);
      if (weighted) {
        const float* mr = mp + static_cast<size_t>(y * b);
        if (cost_ == MatchCost::kSad) {
#pragma omp simd reduction(+ : acc)
          for (int x = 0; x < b; ++x) acc += mr[x] * std::fabs(wr[x] - tr[x]);
        } else {
#pragma omp simd reduction(+ : acc)
          for (int x = 0; x < b; ++x) acc += mr[x] * (wr[x] - tr[x]) * (wr[x] - tr[x]);
        }
      } else if (cost_ == MatchCost::kSad) {
#pragma omp simd reduction(+ : acc)
        for (int x = 0; x < b; ++x) acc += std::fabs(wr[x] - tr[x]);
      } else {
#pragma omp simd reduction(+ : acc)
        for (int x = 0; x < b; ++x) acc += (wr[x] - tr[x]) * (wr[x] - tr[x]);
      }
    }
    cache_[k] = acc / std::max(stats_.count, 1.0);
  }

  double ComputeNcc(int dx, int dy) const {
    Patch sub;
    sub.size = t_.size;
    sub.weight = t_.weight;
    sub.px.resize(t_.px.size());
    for (int y = 0; y < t_.size; ++y) {
      for (int x = 0; x < t_.size; ++x) {
        sub.px[static_cast<size_t>(y * t_.size + x)] = w_.at(radius_ + dx + x, radius_ + dy + y);
      }
    }
    return Ncc(t_, sub);
  }

  struct Buffers {
    std::vector<double> cache, ncc;
    std::vector<uint32_t> stamp;
    uint32_t generation = 0;
    TemplateStats stats;
    bool in_use = false;
  };
  static Buffers* Acquire() {
    thread_local std::array<Buffers, 4> pool;
    for (Buffers& b : pool) {
      if (!b.in_use) {
        b.in_use = true;
        return &b;
      }
    }
    throw std::logic_error("CostSurface: more than 4 alive on one thread");
  }

  const Patch& t_;
  const Patch& w_;
  LazyWindow* lazy_;
  const RefineTerms* given_;
  MatchCost cost_;
  int radius_;
  int side_;
  Buffers* buffers_;
  std::vector<double>& cache_;
  std::vector<double>& ncc_;
  std::vector<uint32_t>& stamp_;
  uint32_t generation_ = 0;
  TemplateStats& stats_;
  bool have_stats_ = false;
  int evaluations_ = 0;
};

Eigen::Vector2i FullSearch(CostSurface& s, Eigen::Vector2i lo, Eigen::Vector2i hi) {
  Eigen::Vector2i best = lo;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int dy = lo.y(); dy <= hi.y(); ++dy) {
    for (int dx = lo.x(); dx <= hi.x(); ++dx) {
      const double c = s.Cost(dx, dy);
      // Ties go to the smaller displacement: a flat block should not wander.
      if (c < best_cost ||
          (c == best_cost && dx * dx + dy * dy < best.squaredNorm())) {
        best_cost = c;
        best = {dx, dy};
      }
    }
  }
  return best;
}

// Large diamond steps until the centre is best, then one small diamond step (Zhu & Ma, "A new
// diamond search algorithm for fast block-matching motion estimation", 2000).
Eigen::Vector2i DiamondSearch(CostSurface& s, Eigen::Vector2i start) {
  static const int kLarge[8][2] = {{2, 0}, {-2, 0}, {0, 2}, {0, -2}, {1, 1}, {1, -1}, {-1, 1}, {-1, -1}};
  static const int kSmall[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
  Eigen::Vector2i c = start;
  if (!s.Inside(c.x(), c.y())) c.setZero();
  // Also consider zero motion: the better of prediction and no motion seeds the descent.
  if (s.Cost(0, 0) < s.Cost(c.x(), c.y())) c.setZero();
  const int max_steps = 4 * s.radius() + 4;
  for (int step = 0; step < max_steps; ++step) {
    Eigen::Vector2i best = c;
    double best_cost = s.Cost(c.x(), c.y());
    for (const auto& d : kLarge) {
      const int x = c.x() + d[0], y = c.y() + d[1];
      if (!s.Inside(x, y)) continue;
      const double cost = s.Cost(x, y);
      if (cost < best_cost) {
        best_cost = cost;
        best = {x, y};
      }
    }
    if (best == c) break;
    c = best;
  }
  Eigen::Vector2i best = c;
  double best_cost = s.Cost(c.x(), c.y());
  for (const auto& d : kSmall) {
    const int x = c.x() + d[0], y = c.y() + d[1];
    if (!s.Inside(x, y)) continue;
    const double cost = s.Cost(x, y);
    if (cost < best_cost) {
      best_cost = cost;
      best = {x, y};
    }
  }
  return best;
}

// Vertex of the parabola through (-1, cm), (0, c0), (1, cp); 0 if not a minimum.
double ParabolaVertex(double cm, double c0, double cp) {
  const double denom = cm - 2.0 * c0 + cp;
  if (!(denom > 1e-12)) return 0.0;
  return std::clamp(0.5 * (cm - cp) / denom, -0.5, 0.5);
}

Eigen::Vector2d ParabolaRefine(CostSurface& s, Eigen::Vector2i best) {
  Eigen::Vector2d sub = Eigen::Vector2d::Zero();
  const int x = best.x(), y = best.y();
  const double c0 = s.Cost(x, y);
  if (s.Inside(x - 1, y) && s.Inside(x + 1, y)) {
    sub.x() = ParabolaVertex(s.Cost(x - 1, y), c0, s.Cost(x + 1, y));
  }
  if (s.Inside(x, y - 1) && s.Inside(x, y + 1)) {
    sub.y() = ParabolaVertex(s.Cost(x, y - 1), c0, s.Cost(x, y + 1));
  }
  return sub;
}

// Least-squares alignment with gain and bias: minimises
// sum_uv (W(u + R + d) - g T(u) - b)^2 over the translation d, the gain g and the bias b,
// starting from the integer optimum (Lucas & Kanade 1981; with the template's gradient standing in
// for the window's, as in Hager & Belhumeur 1998, so the 4x4 normal matrix is computed once).
// W is interpolated bilinearly. Returns the sub-pixel correction to add to `best`, or the
// parabola estimate if the iteration leaves +-1 px (an ambiguous or flat block).
}  // namespace

void RefineTerms::Compute(const Patch& templ) {
  const int b = templ.size;
  jac.resize(static_cast<size_t>(b * b));
  normal = Eigen::Matrix4f::Zero();  // float: 121 products of 8-bit magnitudes
  for (int v = 0; v < b; ++v) {
    for (int u = 0; u < b; ++u) {
      const int ul = std::max(u - 1, 0), ur = std::min(u + 1, b - 1);
      const int vu = std::max(v - 1, 0), vd = std::min(v + 1, b - 1);
      const float gx = (templ.at(ur, v) - templ.at(ul, v)) / static_cast<float>(ur - ul);
      const float gy = (templ.at(u, vd) - templ.at(u, vu)) / static_cast<float>(vd - vu);
      const float m = templ.weight.empty() ? 1.f : templ.weight[static_cast<size_t>(v * b + u)];
      const Eigen::Vector4f j = m * Eigen::Vector4f(gx, gy, -templ.at(u, v), -1.f);
      jac[static_cast<size_t>(v * b + u)] = j;
      normal.noalias() += j * j.transpose();
    }
  }
  StatsOf(templ, *this);
  size = b;
}

namespace {

Eigen::Vector2d LeastSquaresRefine(const Patch& templ, const Patch& window, CostSurface& s,
                                   Eigen::Vector2i best, const RefineTerms* given = nullptr) {
  const int b = templ.size;
  const double r = s.radius();
  thread_local RefineTerms computed;
  if (given == nullptr || given->size != b) {
    computed.Compute(templ);
    given = &computed;
  }
  const std::vector<Eigen::Vector4f>& jac = given->jac;
  const Eigen::Matrix4d h = given->normal.cast<double>();
  const Eigen::LDLT<Eigen::Matrix4d> solver(h);
  if (solver.info() != Eigen::Success) return ParabolaRefine(s, best);
  Eigen::Vector2d d(best.x(), best.y());
  double gain = 1.0, bias = 0.0;
  const int ws = window.size;
  for (int iter = 0; iter < 10; ++iter) {
    const double x0 = r + d.x(), y0 = r + d.y();
    const int ix = static_cast<int>(std::floor(x0)), iy = static_cast<int>(std::floor(y0));
    if (ix < 0 || iy < 0 || ix + b >= ws || iy + b >= ws) break;  // would leave the window
    const float fx = static_cast<float>(x0 - ix), fy = static_cast<float>(y0 - iy);
    if (s.lazy() != nullptr) s.lazy()->Need(ix, iy, b + 1, b + 1);  // the bilinear reads
    Eigen::Vector4d jtr = Eigen::Vector4d::Zero();
    const float g = static_cast<float>(gain), o = static_cast<float>(bias);
    thread_local std::vector<float> res;  // one row's residuals
    res.resize(static_cast<size_t>(b));
    for (int v = 0; v < b; ++v) {
      const float* row0 = window.px.data() + static_cast<size_t>((iy + v) * ws + ix);
      const float* row1 = row0 + ws;
      const float* t = templ.px.data() + static_cast<size_t>(v * b);
      // The residuals first (sample by sample: a loop the compiler vectorises), then their sum
      // in the same order as before: the same floats.
      float* r = res.data();
      for (int u = 0; u < b; ++u) {
        const float top = row0[u] + fx * (row0[u + 1] - row0[u]);
        const float bot = row1[u] + fx * (row1[u + 1] - row1[u]);
        const float w = top + fy * (bot - top);
        r[u] = w - g * t[u] - o;
      }
      Eigen::Vector4f acc = Eigen::Vector4f::Zero();
      for (int u = 0; u < b; ++u) acc += jac[static_cast<size_t>(v * b + u)] * r[u];
      jtr += acc.cast<double>();
    }
    const Eigen::Vector4d step = solver.solve(-jtr);
    if (!step.allFinite()) break;
    // The translation columns used the template gradient; the window's is gain times it.
    const Eigen::Vector2d dd = step.head<2>() / std::max(gain, 0.1);
    d += dd;
    gain += step(2);
    bias += step(3);
    if (dd.norm() < 1e-3) break;
  }
  const Eigen::Vector2d correction = d - Eigen::Vector2d(best.x(), best.y());
  if (!correction.allFinite() || correction.cwiseAbs().maxCoeff() > 1.0) {
    return ParabolaRefine(s, best);
  }
  return correction;
}

MatchResult Finish(const Patch& templ, const Patch& window, const BlockMatchOptions& options,
                   CostSurface& surface, Eigen::Vector2i best) {
  MatchResult result;
  result.cost = surface.Cost(best.x(), best.y());
  result.ncc = surface.NccAt(best.x(), best.y());
  Eigen::Vector2d sub = Eigen::Vector2d::Zero();
  if (options.subpixel == Subpixel::kParabola) {
    sub = ParabolaRefine(surface, best);
  } else if (options.subpixel == Subpixel::kLeastSquares) {
    sub = LeastSquaresRefine(templ, window, surface, best);
  }
  result.offset = Eigen::Vector2d(best.x(), best.y()) + sub;
  result.evaluations = surface.evaluations();
  return result;
}

}  // namespace

std::string_view MatchCostName(MatchCost c) { return NameOf(kCostNames, c); }
std::string_view SearchStrategyName(SearchStrategy s) { return NameOf(kStrategyNames, s); }
std::string_view SubpixelName(Subpixel s) { return NameOf(kSubpixelNames, s); }
std::optional<MatchCost> MatchCostFromName(std::string_view n) { return FromName(kCostNames, n); }
std::optional<SearchStrategy> SearchStrategyFromName(std::string_view n) {
  return FromName(kStrategyNames, n);
}
std::optional<Subpixel> SubpixelFromName(std::string_view n) {
  return FromName(kSubpixelNames, n);
}

void BlockMatchOptions::Check() const {
  Require(block >= 5 && block <= 101 && block % 2 == 1,
          "block size must be odd and in [5, 101], got " + std::to_string(block));
  Require(search >= 1 && search <= 64,
          "search range must be in [1, 64] pixels, got " + std::to_string(search));
}

int HalfBlock(const BlockMatchOptions& o) { return (o.block / 2) | 1; }
int HalfWindow(const BlockMatchOptions& o) { return HalfBlock(o) + 2 * ((o.search + 1) / 2); }

double SamplePatch(const cv::Mat& gray, const landmarks::Affine2d& image_from_patch, int size,
                   Patch* out) {
  CV_Assert(gray.type() == CV_8UC1);
  out->size = size;
  out->px.resize(static_cast<size_t>(size * size));
  const double a = image_from_patch(0, 0), bb = image_from_patch(0, 1), c = image_from_patch(0, 2);
  const double d = image_from_patch(1, 0), e = image_from_patch(1, 1), f = image_from_patch(1, 2);
  const double max_x = gray.cols - 1, max_y = gray.rows - 1;
  const size_t step = gray.step[0];
  const uint8_t* base = gray.ptr<uint8_t>(0);
  const bool inside = CornersInside(gray, image_from_patch, size);
  int outside = 0;
  float* dst = out->px.data();
  if (inside && gray.cols > 1 && gray.rows > 1) {
    // Every sample and its 2x2 neighbourhood inside: no clamping (the common case; perf: the
    // sampling of windows and templates was the largest part of a tracked frame).
    for (int v = 0; v < size; ++v) {
      double x = bb * v + c, y = e * v + f;
      SampleRunInside(base, step, x, y, a, d, size, dst);
      dst += size;
    }
    return 0.0;
  }
  for (int v = 0; v < size; ++v) {
    double x = bb * v + c, y = e * v + f;
    for (int u = 0; u < size; ++u, x += a, y += d) {
      double xs = x, ys = y;
      if (!inside) {
        if (!(xs >= 0 && xs <= max_x && ys >= 0 && ys <= max_y)) ++outside;
        xs = std::isfinite(xs) ? std::clamp(xs, 0.0, max_x) : 0.0;
        ys = std::isfinite(ys) ? std::clamp(ys, 0.0, max_y) : 0.0;
      }
      const int x0 = std::min(static_cast<int>(xs), gray.cols - 2 < 0 ? 0 : gray.cols - 2);
      const int y0 = std::min(static_cast<int>(ys), gray.rows - 2 < 0 ? 0 : gray.rows - 2);
      const float fx = static_cast<float>(xs - x0), fy = static_cast<float>(ys - y0);
      const uint8_t* p = base + static_cast<size_t>(y0) * step + x0;
      const int dx1 = gray.cols > 1 ? 1 : 0;
      const size_t dy1 = gray.rows > 1 ? step : 0;
      const float top = p[0] + fx * (p[dx1] - p[0]);
      const float bot = p[dy1] + fx * (p[dy1 + dx1] - p[dy1]);
      *dst++ = top + fy * (bot - top);
    }
  }
  return static_cast<double>(outside) / (size * size);
}

landmarks::Affine2d PatchToImage(const landmarks::Affine2d& image_from_frame,
                                 const Eigen::Vector2d& center, int size, double step) {
  // frame point = center + step * (u - (size-1)/2, v - (size-1)/2)
  landmarks::Affine2d frame_from_patch = landmarks::Affine2d::Zero();
  frame_from_patch(0, 0) = step;
  frame_from_patch(1, 1) = step;
  frame_from_patch.col(2) = center - Eigen::Vector2d::Constant(step * (size - 1) / 2.0);
  return landmarks::Compose(image_from_frame, frame_from_patch);
}

double Ncc(const Patch& a, const Patch& b) {
  CV_Assert(a.size == b.size);
  const size_t n = a.px.size();
  const std::vector<float>& weight = !a.weight.empty() ? a.weight : b.weight;
  const auto w = [&](size_t i) { return weight.empty() ? 1.0 : static_cast<double>(weight[i]); };
  double ma = 0, mb = 0, count = 0;
  for (size_t i = 0; i < n; ++i) {
    ma += w(i) * a.px[i];
    mb += w(i) * b.px[i];
    count += w(i);
  }
  if (count <= 0) return 0.0;
  ma /= count;
  mb /= count;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) {
    const double da = a.px[i] - ma, db = b.px[i] - mb;
    sab += w(i) * da * db;
    saa += w(i) * da * da;
    sbb += w(i) * db * db;
  }
  const double denom = std::sqrt(saa * sbb);
  return denom > 1e-6 ? sab / denom : 0.0;
}

namespace {

MatchResult MatchBlockIn(const Patch& templ, const Patch& window, LazyWindow* lazy,
                         const BlockMatchOptions& options, Eigen::Vector2i start,
                         const Patch* templ_half, const Patch* window_half) {
  CV_Assert(templ.size == options.block && window.size == options.window());
  CostSurface surface(templ, window, options.cost, lazy);
  const int r = surface.radius();
  Eigen::Vector2i best;
  int extra_evaluations = 0;
  switch (options.strategy) {
    case SearchStrategy::kFull:
      best = FullSearch(surface, {-r, -r}, {r, r});
      break;
    case SearchStrategy::kDiamond:
      best = DiamondSearch(surface, start);
      break;
    case SearchStrategy::kPyramid: {
      CV_Assert(templ_half && window_half && templ_half->size == HalfBlock(options) &&
                window_half->size == HalfWindow(options));
      CostSurface coarse(*templ_half, *window_half, options.cost);
      const int hr = coarse.radius();
      const Eigen::Vector2i c = FullSearch(coarse, {-hr, -hr}, {hr, hr});
      extra_evaluations = coarse.evaluations();
      const Eigen::Vector2i centre = (2 * c).cwiseMax(-r).cwiseMin(r);
      best = FullSearch(surface, (centre.array() - 2).max(-r).matrix(),
                        (centre.array() + 2).min(r).matrix());
      break;
    }
  }
  MatchResult result = Finish(templ, window, options, surface, best);
  result.evaluations += extra_evaluations;
  return result;
}

Eigen::Vector2d RefineOffsetIn(const Patch& templ, const Patch& window, LazyWindow* lazy,
                               const BlockMatchOptions& options, Eigen::Vector2i best,
                               const RefineTerms* terms) {
  CV_Assert(window.size >= templ.size && (window.size - templ.size) % 2 == 0);
  CostSurface surface(templ, window, options.cost, lazy);
  Eigen::Vector2d sub = Eigen::Vector2d::Zero();
  if (options.subpixel == Subpixel::kParabola) {
    sub = ParabolaRefine(surface, best);
  } else if (options.subpixel == Subpixel::kLeastSquares) {
    sub = LeastSquaresRefine(templ, window, surface, best, terms);
  }
  return Eigen::Vector2d(best.x(), best.y()) + sub;
}

MatchResult MatchBlockNearIn(const Patch& templ, const Patch& window, LazyWindow* lazy,
                             const BlockMatchOptions& options, Eigen::Vector2i centre, int radius,
                             const RefineTerms* terms = nullptr) {
  CV_Assert(window.size >= templ.size && (window.size - templ.size) % 2 == 0 && radius >= 0);
  CostSurface surface(templ, window, options.cost, lazy, terms);
  const int r = surface.radius();
  const Eigen::Vector2i c = centre.cwiseMax(-r).cwiseMin(r);
  const Eigen::Vector2i best = FullSearch(surface, (c.array() - radius).max(-r).matrix(),
                                          (c.array() + radius).min(r).matrix());
  return Finish(templ, window, options, surface, best);
}

}  // namespace

MatchResult MatchBlock(const Patch& templ, const Patch& window, const BlockMatchOptions& options,
                       Eigen::Vector2i start, const Patch* templ_half, const Patch* window_half) {
  return MatchBlockIn(templ, window, nullptr, options, start, templ_half, window_half);
}

MatchResult MatchBlock(const Patch& templ, LazyWindow& window, const BlockMatchOptions& options,
                       Eigen::Vector2i start, const Patch* templ_half, const Patch* window_half) {
  // The pyramid's fine search reads a band of the window only, but its coarse level is a
  // separate window: kept simple, the whole window.
  if (options.strategy == SearchStrategy::kPyramid) window.NeedAll();
  return MatchBlockIn(templ, window.patch(), &window, options, start, templ_half, window_half);
}

Eigen::Vector2d RefineOffset(const Patch& templ, const Patch& window, const BlockMatchOptions& options,
                             Eigen::Vector2i best, const RefineTerms* terms) {
  return RefineOffsetIn(templ, window, nullptr, options, best, terms);
}

Eigen::Vector2d RefineOffset(const Patch& templ, LazyWindow& window, const BlockMatchOptions& options,
                             Eigen::Vector2i best, const RefineTerms* terms) {
  return RefineOffsetIn(templ, window.patch(), &window, options, best, terms);
}

MatchResult MatchBlockNear(const Patch& templ, const Patch& window, const BlockMatchOptions& options,
                           Eigen::Vector2i centre, int radius) {
  return MatchBlockNearIn(templ, window, nullptr, options, centre, radius);
}

MatchResult MatchBlockNear(const Patch& templ, LazyWindow& window, const BlockMatchOptions& options,
                           Eigen::Vector2i centre, int radius, const RefineTerms* terms) {
  return MatchBlockNearIn(templ, window.patch(), &window, options, centre, radius, terms);
}

double LazyWindow::Reset(const cv::Mat& gray, const landmarks::Affine2d& image_from_patch,
                         int size) {
  CV_Assert(gray.type() == CV_8UC1);
  a_ = image_from_patch(0, 0);
  b_ = image_from_patch(0, 1);
  c_ = image_from_patch(0, 2);
  d_ = image_from_patch(1, 0);
  e_ = image_from_patch(1, 1);
  f_ = image_from_patch(1, 2);
  // SamplePatch's test for its no-clamping path.
  const bool inside = gray.cols > 1 && gray.rows > 1 && CornersInside(gray, image_from_patch, size);
  rows_.assign(static_cast<size_t>(std::max(size, 0)), Row{});
  if (!inside) {
    all_ = true;
    for (Row& r : rows_) r.hi = size;
    return SamplePatch(gray, image_from_patch, size, &patch_);
  }
  all_ = false;
  patch_.size = size;
  patch_.px.resize(static_cast<size_t>(size * size));
  patch_.weight.clear();
  base_ = gray.ptr<uint8_t>(0);
  step_ = gray.step[0];
  return 0.0;
}

void LazyWindow::Need(int x0, int y0, int w, int h) {
  if (all_) return;
  const int n = patch_.size;
  const int xa = std::max(x0, 0), xb = std::min(x0 + w, n);
  const int ya = std::max(y0, 0), yb = std::min(y0 + h, n);
  if (xa >= xb) return;
  for (int v = ya; v < yb; ++v) {
    Row& r = rows_[static_cast<size_t>(v)];
    if (r.lo <= xa && xb <= r.hi) continue;
    float* row = patch_.px.data() + static_cast<size_t>(v) * n;
    // A column's position is SamplePatch's: the row start, then `a` (and `d`) added once per
    // column, so a position is reached by the same additions whatever was sampled before.
    const auto start = [&](int u, double& x, double& y) {
      x = b_ * v + c_;
      y = e_ * v + f_;
      for (int k = 0; k < u; ++k, x += a_, y += d_) {
      }
    };
    if (r.lo >= r.hi) {  // nothing sampled in this row yet
      double x, y;
      start(xa, x, y);
      SampleRunInside(base_, step_, x, y, a_, d_, xb - xa, row + xa);
      r = Row{xa, xb, x, y};
      continue;
    }
    if (xb > r.hi) {
      SampleRunInside(base_, step_, r.x, r.y, a_, d_, xb - r.hi, row + r.hi);
      r.hi = xb;
    }
    if (xa < r.lo) {
      double x, y;
      start(xa, x, y);
      SampleRunInside(base_, step_, x, y, a_, d_, r.lo - xa, row + xa);
      r.lo = xa;
    }
  }
}

int LazyWindow::sampled() const {
  int n = 0;
  for (const Row& r : rows_) n += r.hi - r.lo;
  return n;
}

}  // namespace expcap::tracking
