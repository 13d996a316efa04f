#include "expcap/tracking/shape_cascade.h"

#include <sys/mman.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <new>
#include <utility>

#include <dlib/geometry.h>
#include <dlib/image_processing/shape_predictor.h>
#include <dlib/matrix.h>

#include "expcap/base/error.h"

namespace expcap::tracking {

// dlib's serialisation (dlib/serialize.h): an integer is a control byte (low 4 bits: the number
// of bytes that follow, little-endian; bit 7: negative, for signed types) and its bytes; a float
// is a signed int64 mantissa and a signed int16 exponent (value = ldexp(float(mantissa), exp);
// exponents 32000-32002 mean inf, -inf, NaN); a matrix is its rows and columns (negative in the
// current format) and the elements row by row; a std::vector its size and the elements.
// Reads from bytes in memory, or from a file through a 1 MB buffer (the model is 100 MB: holding
// it whole while the parsed copy grows would double the process's peak memory).
class ShapeCascade::Reader {
 public:
  Reader(std::string_view bytes, std::string where) : p_(bytes), where_(std::move(where)) {}
  Reader(std::FILE* file, std::string where) : file_(file), where_(std::move(where)) {}

  uint64_t Unsigned() {
    uint64_t v = 0;
    if (Fast(0x8F, &v)) return v;
    const unsigned size = Byte() & 0x8F;
    if (size == 0 || size > 8) Fail("bad integer");
    return Bytes(size);
  }
  int64_t Signed() {
    uint64_t v = 0;
    unsigned control = 0;
    if (Fast(0x0F, &v, &control)) {
      if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) Fail("integer overflow");
      const int64_t s = static_cast<int64_t>(v);
      return (control & 0x80) ? -s : s;
    }
    control = Byte();
    const unsigned size = control & 0x0F;
    if (size == 0 || size > 8) Fail("bad integer");
    v = Bytes(size);
    if (v > static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) Fail("integer overflow");
    const int64_t s = static_cast<int64_t>(v);
    return (control & 0x80) ? -s : s;
  }
  float Float() {
    Ensure(1);
    if (pos_ < p_.size() && (static_cast<unsigned char>(p_[pos_]) & 0x70) != 0) {
      Fail("floating-point number in dlib's old text format (re-save the model with a current dlib)");
    }
    const int64_t mantissa = Signed();
    const int64_t exponent = Signed();
    if (exponent >= -126 && exponent <= 127) {
      // 2^exponent is a normal float: one multiplication, rounded as ldexp rounds (the mantissa
      // of a serialised float has at most 24 bits, so the conversion is exact). ldexp itself was
      // a third of the load time.
      const float scale = std::bit_cast<float>(static_cast<uint32_t>(exponent + 127) << 23);
      return static_cast<float>(mantissa) * scale;
    }
    if (exponent < 32000) return std::ldexp(static_cast<float>(mantissa), static_cast<int>(exponent));
    if (exponent == 32000) return std::numeric_limits<float>::infinity();
    if (exponent == 32001) return -std::numeric_limits<float>::infinity();
    return std::numeric_limits<float>::quiet_NaN();
  }
  // A column vector (matrix<float,0,1>) of `expected` elements (any size when expected < 0).
  std::vector<float> FloatColumn(int64_t expected) {
    int64_t rows = Signed(), cols = Signed();
    rows = std::abs(rows);
    cols = std::abs(cols);
    if (cols != 1 || (expected >= 0 && rows != expected) || rows > (1 << 20)) {
      Fail("unexpected matrix of " + std::to_string(rows) + "x" + std::to_string(cols));
    }
    std::vector<float> v(static_cast<size_t>(rows));
    for (float& x : v) x = Float();
    return v;
  }
  uint64_t Size(uint64_t max) {
    const uint64_t n = Unsigned();
    if (n > max) Fail("implausible count " + std::to_string(n));
    return n;
  }
  bool AtEnd() {
    Ensure(1);
    return pos_ == p_.size();
  }
  [[noreturn]] void Fail(const std::string& what) const {
    throw Error("cannot read dlib shape predictor model '" + where_ + "' (byte " +
                std::to_string(consumed_ + pos_) + "): " + what +
                " (corrupt or not a dlib shape_predictor; reinstall libdlib-data)");
  }

 private:
  // The common case of an integer (the whole file is integers): 9 bytes at hand on a
  // little-endian machine, one 8-byte load instead of a loop (the parse was 0.13 s of a run).
  bool Fast(unsigned size_mask, uint64_t* v, unsigned* control = nullptr) {
    if constexpr (std::endian::native != std::endian::little) return false;
    Ensure(9);
    if (p_.size() - pos_ < 9) return false;
    const unsigned c = static_cast<unsigned char>(p_[pos_]);
    const unsigned size = c & size_mask;
    if (size == 0 || size > 8) return false;  // the slow path reports it
    uint64_t raw = 0;
    std::memcpy(&raw, p_.data() + pos_ + 1, 8);
    *v = size == 8 ? raw : raw & ((uint64_t{1} << (8 * size)) - 1);
    if (control) *control = c;
    pos_ += 1 + size;
    return true;
  }
  // Makes at least n bytes available at pos_ when the file has them.
  void Ensure(size_t n) {
    if (file_ == nullptr || p_.size() - pos_ >= n) return;
    buffer_.erase(0, pos_);
    consumed_ += pos_;
    pos_ = 0;
    const size_t have = buffer_.size();
    buffer_.resize(have + (1 << 20));
    const size_t got = std::fread(buffer_.data() + have, 1, 1 << 20, file_);
    buffer_.resize(have + got);
    p_ = buffer_;
  }
  unsigned Byte() {
    Ensure(1);
    if (pos_ >= p_.size()) Fail("unexpected end of file");
    return static_cast<unsigned char>(p_[pos_++]);
  }
  uint64_t Bytes(unsigned size) {
    Ensure(size);
    if (p_.size() - pos_ < size) Fail("unexpected end of file");
    uint64_t v = 0;
    for (unsigned i = size; i-- > 0;) v = (v << 8) | static_cast<unsigned char>(p_[pos_ + i]);
    pos_ += size;
    return v;
  }
  std::string_view p_;
  size_t pos_ = 0;
  std::FILE* file_ = nullptr;
  std::string buffer_;
  size_t consumed_ = 0;  // bytes before buffer_
  std::string where_;  // names the source in errors
};

namespace {

dlib::rectangle ToDlib(const cv::Rect& r) {
  return dlib::rectangle(r.x, r.y, r.x + r.width - 1, r.y + r.height - 1);
}

std::vector<dlib::vector<float, 2>> AsPoints(const std::vector<float>& flat) {
  std::vector<dlib::vector<float, 2>> out(flat.size() / 2);
  for (size_t i = 0; i < out.size(); ++i) out[i] = dlib::vector<float, 2>(flat[2 * i], flat[2 * i + 1]);
  return out;
}

}  // namespace

ShapeCascade ShapeCascade::Parse(std::string_view bytes, const std::string& where) {
  Reader in(bytes, where);
  return Read(in);
}

namespace {

// `bytes` rounded up to whole 2 MB pages, 2 MB aligned, advised for transparent huge pages (a
// no-op where the kernel has none); std::free releases it.
void* AllocateHuge(size_t bytes) {
  constexpr size_t kHuge = size_t{2} << 20;
  const size_t size = std::max<size_t>(kHuge, (bytes + kHuge - 1) / kHuge * kHuge);
  void* p = std::aligned_alloc(kHuge, size);
  if (p == nullptr) throw std::bad_alloc();
  madvise(p, size, MADV_HUGEPAGE);  // advice only: failure leaves ordinary pages
  return p;
}

}  // namespace

ShapeCascade ShapeCascade::Read(Reader& in) {
  if (in.Signed() != 1) in.Fail("unknown shape_predictor version");
  ShapeCascade c;
  c.mean_ = in.FloatColumn(-1);
  if (c.mean_.empty() || c.mean_.size() % 2 != 0) in.Fail("odd or empty mean shape");
  c.num_parts_ = static_cast<int>(c.mean_.size() / 2);
  const size_t dims = c.mean_.size();
  const uint64_t num_levels = in.Size(1000);
  c.levels_.resize(num_levels);
  for (Level& level : c.levels_) {
    level.num_trees = static_cast<int>(in.Size(100000));
    for (int t = 0; t < level.num_trees; ++t) {
      const uint64_t splits = in.Size(1 << 16);
      if (t == 0) {
        level.num_splits = static_cast<int>(splits);
        level.num_leaves = level.num_splits + 1;
        if ((level.num_leaves & (level.num_leaves - 1)) != 0) in.Fail("tree is not complete");
        level.splits.reserve(static_cast<size_t>(level.num_trees) * splits);
        level.leaves.reserve(static_cast<size_t>(level.num_trees) * level.num_leaves * dims);
      } else if (static_cast<int>(splits) != level.num_splits) {
        in.Fail("trees of one level differ in depth");
      }
      for (uint64_t s = 0; s < splits; ++s) {
        Split sp;
        sp.idx1 = static_cast<uint32_t>(in.Size(1 << 20));
        sp.idx2 = static_cast<uint32_t>(in.Size(1 << 20));
        sp.thresh = in.Float();
        level.splits.push_back(sp);
      }
      if (in.Size(1 << 17) != static_cast<uint64_t>(level.num_leaves)) {
        in.Fail("leaf count is not splits + 1");
      }
      for (int l = 0; l < level.num_leaves; ++l) {
        const std::vector<float> leaf = in.FloatColumn(static_cast<int64_t>(dims));
        level.leaves.insert(level.leaves.end(), leaf.begin(), leaf.end());
      }
    }
  }
  if (in.Size(1000) != num_levels) in.Fail("anchor list does not match the levels");
  for (Level& level : c.levels_) {
    const uint64_t n = in.Size(1 << 20);
    level.anchor.resize(n);
    for (uint32_t& a : level.anchor) {
      a = static_cast<uint32_t>(in.Size(static_cast<uint64_t>(c.num_parts_ - 1)));
    }
  }
  if (in.Size(1000) != num_levels) in.Fail("offset list does not match the levels");
  for (Level& level : c.levels_) {
    const uint64_t n = in.Size(1 << 20);
    if (n != level.anchor.size()) in.Fail("offsets and anchors differ in number");
    level.delta.resize(2 * n);
    for (float& d : level.delta) d = in.Float();
    for (const Split& s : level.splits) {
      if (s.idx1 >= n || s.idx2 >= n) in.Fail("split on a feature pixel that does not exist");
    }
  }
  if (!in.AtEnd()) in.Fail("trailing bytes after the model");
  // The leaves into one huge-page block, level by level (each parsed vector freed once copied,
  // so the peak is one level above the model's size).
  size_t total = 0;
  for (const Level& level : c.levels_) total += level.leaves.size();
  c.leaf_arena_.reset(static_cast<float*>(AllocateHuge(std::max<size_t>(total, 1) * sizeof(float))));
  float* at = c.leaf_arena_.get();
  for (Level& level : c.levels_) {
    std::copy(level.leaves.begin(), level.leaves.end(), at);
    level.leaf_data = at;
    at += level.leaves.size();
    std::vector<float>().swap(level.leaves);
  }
  return c;
}


std::shared_ptr<const ShapeCascade> ShapeCascade::Load(const std::filesystem::path& path) {
  static std::mutex mutex;
  static std::map<std::string, std::shared_ptr<const ShapeCascade>> cache;
  std::error_code ec;
  Require(!path.empty(), "dlib shape predictor model path is empty: install the Debian package "
                         "libdlib-data or give the path of shape_predictor_68_face_landmarks.dat");
  Require(std::filesystem::is_regular_file(path, ec),
          "dlib shape predictor model not found at '" + path.string() +
              "': install the Debian package libdlib-data (apt-get install libdlib-data) or give "
              "the path of shape_predictor_68_face_landmarks.dat");
  const std::string key = std::filesystem::weakly_canonical(path, ec).string();
  std::lock_guard<std::mutex> lock(mutex);
  if (auto it = cache.find(key); it != cache.end()) return it->second;
  std::FILE* f = std::fopen(path.c_str(), "rb");
  Require(f != nullptr, "cannot open dlib shape predictor model '" + path.string() + "'");
  std::shared_ptr<const ShapeCascade> model;
  try {
    Reader in(f, path.string());
    model = std::make_shared<const ShapeCascade>(Read(in));
  } catch (...) {
    std::fclose(f);
    throw;
  }
  std::fclose(f);
  cache.emplace(key, model);
  return model;
}

std::vector<Eigen::Vector2d> ShapeCascade::Fit(const cv::Mat& image, const cv::Rect& box) const {
  return Run(image, box, mean_);
}

std::vector<Eigen::Vector2d> ShapeCascade::Run(const cv::Mat& image, const cv::Rect& box,
                                               std::vector<float> shape) const {
  Require(!image.empty() && (image.type() == CV_8UC3 || image.type() == CV_8UC1),
          "shape cascade: expected an 8-bit BGR or gray image");
  Require(box.width > 0 && box.height > 0, "shape cascade: empty box");
  const dlib::rectangle rect = ToDlib(box);
  const dlib::point_transform_affine to_img = dlib::impl::unnormalizing_tform(rect);
  const std::vector<dlib::vector<float, 2>> mean_points = AsPoints(mean_);
  const size_t dims = mean_.size();
  const bool bgr = image.type() == CV_8UC3;
  std::vector<float> feature;
  std::vector<const float*> leaf_of;  // per tree of a level: its leaf
  for (const Level& level : levels_) {
    // Feature pixels relative to the current shape (dlib's extract_feature_pixel_values, the
    // same arithmetic so that the same pixels are read): the similarity mean -> current shape
    // moves each pixel's offset from its anchor part.
    const dlib::matrix<float, 2, 2> tform = dlib::matrix_cast<float>(
        dlib::find_similarity_transform(mean_points, AsPoints(shape)).get_m());
    const size_t n = level.anchor.size();
    feature.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const uint32_t a = level.anchor[i];
      const dlib::vector<float, 2> d(level.delta[2 * i], level.delta[2 * i + 1]);
      const dlib::vector<float, 2> at(shape[2 * a], shape[2 * a + 1]);
      const dlib::point p = to_img(tform * d + at);
      if (p.x() < 0 || p.y() < 0 || p.x() >= image.cols || p.y() >= image.rows) {
        feature[i] = 0.f;
      } else if (bgr) {
        const uint8_t* px = image.ptr<uint8_t>(static_cast<int>(p.y())) + 3 * p.x();
        feature[i] = static_cast<float>((static_cast<unsigned>(px[0]) + px[1] + px[2]) / 3);
      } else {
        feature[i] = image.at<uint8_t>(static_cast<int>(p.y()), static_cast<int>(p.x()));
      }
    }
    // The trees: walk each complete tree to its leaf (the features are fixed for the level, so
    // all leaves are known first), then add the leaves' shape increments in tree order (dlib's
    // order: the same float sums). The leaves are the model's bulk (65 MB) and a fit reads one
    // per tree from memory: the next leaves are prefetched while one is added (-20 % per fit).
    const Split* splits = level.splits.data();
    const float* leaves = level.leaf_data;
    const size_t tree_stride = static_cast<size_t>(level.num_leaves) * dims;
    leaf_of.resize(static_cast<size_t>(level.num_trees));
    for (int t = 0; t < level.num_trees; ++t) {
      const Split* s = splits + static_cast<size_t>(t) * level.num_splits;
      int i = 0;
      while (i < level.num_splits) {
        i = feature[s[i].idx1] - feature[s[i].idx2] > s[i].thresh ? 2 * i + 1 : 2 * i + 2;
      }
      leaf_of[static_cast<size_t>(t)] = leaves + t * tree_stride + (i - level.num_splits) * dims;
    }
    constexpr int kAhead = 4;  // leaves in flight
    constexpr size_t kLine = 64 / sizeof(float);
    for (int t = 0; t < std::min(kAhead, level.num_trees); ++t) {
      for (size_t k = 0; k < dims; k += kLine) __builtin_prefetch(leaf_of[static_cast<size_t>(t)] + k);
    }
    float* out = shape.data();
    for (int t = 0; t < level.num_trees; ++t) {
      if (t + kAhead < level.num_trees) {
        const float* next = leaf_of[static_cast<size_t>(t + kAhead)];
        for (size_t k = 0; k < dims; k += kLine) __builtin_prefetch(next + k);
      }
      const float* leaf = leaf_of[static_cast<size_t>(t)];
#pragma omp simd
      for (size_t k = 0; k < dims; ++k) out[k] += leaf[k];
    }
  }
  std::vector<Eigen::Vector2d> out(static_cast<size_t>(num_parts_));
  for (int i = 0; i < num_parts_; ++i) {
    const dlib::vector<double, 2> p = to_img(dlib::vector<float, 2>(shape[2 * i], shape[2 * i + 1]));
    out[static_cast<size_t>(i)] = {p.x(), p.y()};
  }
  return out;
}

}  // namespace expcap::tracking
