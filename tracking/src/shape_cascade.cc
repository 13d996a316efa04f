#include "expcap/tracking/shape_cascade.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <new>
#include <utility>

#include <dlib/geometry.h>
#include <dlib/image_processing/shape_predictor.h>
#include <dlib/matrix.h>

#include "expcap/base/data_path.h"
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

// dlib::impl::unnormalizing_tform(rect): the affine map of the unit square onto the face box,
// which dlib finds as a least-squares fit through an SVD (LAPACK; LAPACK and ATLAS were 3.1 % of
// a one-thread track, 2.5 % with this, issue 7). It depends on the box alone, and a fit calls it
// twice (and consecutive fits often have the same whole-pixel box): the last box's map is kept
// per thread, so the map is dlib's own.
dlib::point_transform_affine UnnormalizingTform(const dlib::rectangle& rect) {
  thread_local bool have = false;
  thread_local dlib::rectangle last;
  thread_local dlib::point_transform_affine tform;
  if (!have || rect != last) {
    tform = dlib::impl::unnormalizing_tform(rect);
    last = rect;
    have = true;
  }
  return tform;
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
        // Reserved up to a bound: the counts come from the file.
        level.splits.reserve(std::min<size_t>(static_cast<size_t>(level.num_trees) * splits, 1 << 20));
        level.leaves.reserve(std::min<size_t>(
            static_cast<size_t>(level.num_trees) * level.num_leaves * dims, size_t{1} << 24));
        level.depth = std::countr_zero(static_cast<unsigned>(level.num_leaves));
      } else if (static_cast<int>(splits) != level.num_splits) {
        in.Fail("trees of one level differ in depth");
      }
      for (uint64_t s = 0; s < splits; ++s) {
        Split sp;
        const uint64_t idx1 = in.Size(1 << 20), idx2 = in.Size(1 << 20);
        if (idx1 > 0xFFFF || idx2 > 0xFFFF) in.Fail("more than 65536 feature pixels in a level");
        sp.idx1 = static_cast<uint16_t>(idx1);
        sp.idx2 = static_cast<uint16_t>(idx2);
        const float thresh = in.Float();  // NaN: `diff > NaN` is never true
        sp.thresh = static_cast<int16_t>(
            std::isnan(thresh) ? 255.f : std::clamp(std::floor(thresh), -256.f, 255.f));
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
  c.leaf_arena_.reset(AllocateHuge(std::max<size_t>(total, 1) * sizeof(float)));
  float* at = static_cast<float*>(c.leaf_arena_.get());
  for (Level& level : c.levels_) {
    std::copy(level.leaves.begin(), level.leaves.end(), at);
    level.leaf_data = at;
    at += level.leaves.size();
    std::vector<float>().swap(level.leaves);
  }
  return c;
}



// ---- The compiled form (see the header) ------------------------------------------------------
// Layout, all little-endian, every array at a multiple of its element size:
//   char[8] "EXPCASC1"; u32 0x01020304 (byte order); u32 num_parts; u32 num_levels; u32 0;
//   u64 source size; i64 source mtime (ns);
//   per level: u32 num_trees, num_splits (per tree), num_features, 0;
//   f32 mean[2 num_parts];
//   per level: u32 anchor[num_features]; f32 delta[2 num_features];
//              Split splits[num_trees num_splits] (u16 idx1, u16 idx2, i16 thresh, i16 0);
//   zero bytes to a multiple of 64; per level: f32 leaves[num_trees (num_splits + 1) 2 num_parts].
namespace {

constexpr char kMagic[8] = {'E', 'X', 'P', 'C', 'A', 'S', 'C', '1'};
constexpr uint32_t kByteOrder = 0x01020304;

void Put(std::string& out, const void* p, size_t n) { out.append(static_cast<const char*>(p), n); }
template <typename T>
void PutValue(std::string& out, T v) {
  Put(out, &v, sizeof v);
}

// Reads the compiled form from memory; every failure is one line naming the file.
class CompiledReader {
 public:
  CompiledReader(const char* data, size_t size, const std::string& where)
      : data_(data), size_(size), where_(where) {}
  template <typename T>
  T Value() {
    T v;
    std::memcpy(&v, Take(sizeof v), sizeof v);
    return v;
  }
  // `count` elements of T (count bounded by the caller), copied out.
  template <typename T>
  std::vector<T> Array(uint64_t count) {
    if (count > (size_ - pos_) / sizeof(T)) Fail("truncated");
    std::vector<T> v(static_cast<size_t>(count));
    // An empty array has no storage (data() may be null, which memcpy must not get).
    if (!v.empty()) std::memcpy(v.data(), Take(v.size() * sizeof(T)), v.size() * sizeof(T));
    return v;
  }
  const char* Take(size_t n) {
    if (n > size_ - pos_) Fail("truncated");
    const char* p = data_ + pos_;
    pos_ += n;
    return p;
  }
  size_t pos() const { return pos_; }
  size_t left() const { return size_ - pos_; }
  [[noreturn]] void Fail(const std::string& what) const {
    throw Error("cannot read compiled shape cascade '" + where_ + "' (byte " + std::to_string(pos_) +
                "): " + what + " (corrupt; rebuild it with expcap_write_cascade or delete it)");
  }

 private:
  const char* data_;
  size_t size_;
  size_t pos_ = 0;
  const std::string& where_;
};

bool AllFinite(const std::vector<float>& v, float bound) {
  return std::all_of(v.begin(), v.end(), [bound](float x) { return std::abs(x) <= bound; });
}

// Whether every |v[i]| <= 1 (NaN is not): a branch-free maximum per 4096 values, which the
// compiler vectorises (std::all_of's early exit kept it scalar: 16 M leaves, 25 ms a load).
bool AllWithinOne(const float* v, size_t n) {
  constexpr size_t kChunk = 4096;
  for (size_t at = 0; at < n; at += kChunk) {
    const size_t end = std::min(n, at + kChunk);
    int bad = 0;
#pragma omp simd reduction(| : bad)
    for (size_t i = at; i < end; ++i) bad |= !(std::abs(v[i]) <= 1.f);
    if (bad != 0) return false;
  }
  return true;
}

}  // namespace

ShapeCascade::SourceStamp ShapeCascade::StampOf(const std::filesystem::path& model) {
  struct stat st {};
  Require(::stat(model.c_str(), &st) == 0, "cannot stat '" + model.string() + "'");
  SourceStamp stamp;
  stamp.size = static_cast<uint64_t>(st.st_size);
  stamp.mtime_ns = static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  return stamp;
}

std::string ShapeCascade::Compiled(const SourceStamp& stamp) const {
  std::string out;
  Put(out, kMagic, sizeof kMagic);
  PutValue<uint32_t>(out, kByteOrder);
  PutValue<uint32_t>(out, static_cast<uint32_t>(num_parts_));
  PutValue<uint32_t>(out, static_cast<uint32_t>(levels_.size()));
  PutValue<uint32_t>(out, 0);
  PutValue<uint64_t>(out, stamp.size);
  PutValue<int64_t>(out, stamp.mtime_ns);
  for (const Level& level : levels_) {
    PutValue<uint32_t>(out, static_cast<uint32_t>(level.num_trees));
    PutValue<uint32_t>(out, static_cast<uint32_t>(level.num_splits));
    PutValue<uint32_t>(out, static_cast<uint32_t>(level.anchor.size()));
    PutValue<uint32_t>(out, 0);
  }
  Put(out, mean_.data(), mean_.size() * sizeof(float));
  for (const Level& level : levels_) {
    Put(out, level.anchor.data(), level.anchor.size() * sizeof(uint32_t));
    Put(out, level.delta.data(), level.delta.size() * sizeof(float));
    Put(out, level.splits.data(), level.splits.size() * sizeof(Split));
  }
  out.append((64 - out.size() % 64) % 64, '\0');
  for (const Level& level : levels_) {
    const size_t n = static_cast<size_t>(level.num_trees) * level.num_leaves * mean_.size();
    Put(out, level.leaf_data, n * sizeof(float));
  }
  return out;
}

ShapeCascade ShapeCascade::ParseCompiled(std::string_view bytes, const std::string& where,
                                         SourceStamp* stamp) {
  return FromCompiled(bytes.data(), bytes.size(), where, stamp);
}

void ShapeCascade::LeafDeleter::operator()(void* p) const {
  if (mapped > 0) {
    ::munmap(p, mapped);
  } else {
    std::free(p);
  }
}

ShapeCascade ShapeCascade::FromCompiled(const char* data, size_t size, const std::string& where,
                                        SourceStamp* stamp,
                                        const std::function<void(void*, size_t, size_t)>& read_leaves,
                                        bool leaves_in_place) {
  if constexpr (std::endian::native != std::endian::little) {
    throw Error("compiled shape cascade '" + where + "': only little-endian machines read it");
  }
  CompiledReader in(data, size, where);
  if (std::memcmp(in.Take(sizeof kMagic), kMagic, sizeof kMagic) != 0) {
    in.Fail("not a compiled shape cascade");
  }
  if (in.Value<uint32_t>() != kByteOrder) in.Fail("wrong byte order");
  ShapeCascade c;
  const uint32_t parts = in.Value<uint32_t>(), num_levels = in.Value<uint32_t>();
  if (parts == 0 || parts > 1000) in.Fail("implausible number of parts " + std::to_string(parts));
  if (num_levels > 1000) in.Fail("implausible number of levels " + std::to_string(num_levels));
  if (in.Value<uint32_t>() != 0) in.Fail("reserved field not 0");
  SourceStamp source;
  source.size = in.Value<uint64_t>();
  source.mtime_ns = in.Value<int64_t>();
  if (stamp) *stamp = source;
  c.num_parts_ = static_cast<int>(parts);
  const size_t dims = 2 * size_t{parts};
  c.levels_.resize(num_levels);
  uint64_t total_leaves = 0;  // floats
  for (Level& level : c.levels_) {
    const uint32_t trees = in.Value<uint32_t>(), splits = in.Value<uint32_t>();
    const uint32_t features = in.Value<uint32_t>();
    if (in.Value<uint32_t>() != 0) in.Fail("reserved field not 0");
    if (trees > 100000 || splits > 0xFFFF || features > 0xFFFF) in.Fail("implausible level size");
    if (((splits + 1) & splits) != 0) in.Fail("tree is not complete");
    level.num_trees = static_cast<int>(trees);
    level.num_splits = static_cast<int>(splits);
    level.num_leaves = level.num_splits + 1;
    level.depth = std::countr_zero(static_cast<unsigned>(level.num_leaves));
    level.anchor.resize(features);  // sizes only, filled below
    total_leaves += uint64_t{trees} * level.num_leaves * dims;
    if (total_leaves > in.left() / sizeof(float)) in.Fail("truncated");
  }
  // A bound on coordinates (normalised box units) far beyond any face, so that Fit's arithmetic
  // stays finite whatever a damaged file holds.
  constexpr float kBound = 1e3f;
  c.mean_ = in.Array<float>(dims);
  if (!AllFinite(c.mean_, kBound)) in.Fail("mean shape out of range");
  for (Level& level : c.levels_) {
    const size_t n = level.anchor.size();
    level.anchor = in.Array<uint32_t>(n);
    for (uint32_t a : level.anchor) {
      if (a >= parts) in.Fail("anchor part " + std::to_string(a) + " does not exist");
    }
    level.delta = in.Array<float>(2 * uint64_t{n});
    if (!AllFinite(level.delta, kBound)) in.Fail("feature offset out of range");
    level.splits = in.Array<Split>(uint64_t{static_cast<uint32_t>(level.num_trees)} *
                                   static_cast<uint32_t>(level.num_splits));
    for (const Split& sp : level.splits) {
      if (sp.idx1 >= n || sp.idx2 >= n) in.Fail("split on a feature pixel that does not exist");
      if (sp.thresh < -256 || sp.thresh > 255 || sp.unused != 0) in.Fail("bad split threshold");
    }
  }
  const size_t pad = (64 - in.pos() % 64) % 64;
  const char* zeros = in.Take(pad);
  if (std::any_of(zeros, zeros + pad, [](char b) { return b != 0; })) in.Fail("bad padding");
  const size_t leaf_bytes = total_leaves * sizeof(float);
  if (in.left() != leaf_bytes) in.Fail(in.left() < leaf_bytes ? "truncated" : "trailing bytes");
  const size_t offset = in.pos();
  const char* leaves = in.Take(leaf_bytes);
  const float* values = nullptr;
  if (leaves_in_place) {
    // The caller keeps `data` mapped for the cascade's life (floats: offset is a multiple of 64).
    values = reinterpret_cast<const float*>(leaves);
  } else {
    c.leaf_arena_.reset(AllocateHuge(std::max<size_t>(leaf_bytes, 1)));
    if (read_leaves) {
      read_leaves(c.leaf_arena_.get(), offset, leaf_bytes);
    } else {
      std::memcpy(c.leaf_arena_.get(), leaves, leaf_bytes);
    }
    values = static_cast<const float*>(c.leaf_arena_.get());
  }
  // Leaf values bounded (|v| <= 1 box: dlib's are far smaller), so that no level's sum of up to
  // 100000 trees leaves the float range, whatever a damaged file holds.
  if (!AllWithinOne(values, total_leaves)) in.Fail("leaf value out of range");
  const float* at = values;
  for (Level& level : c.levels_) {
    level.leaf_data = at;
    at += static_cast<size_t>(level.num_trees) * level.num_leaves * dims;
  }
  return c;
}

ShapeCascade ShapeCascade::Truncated(int levels, int trees) const {
  Require(levels >= 1 && trees >= 1, "shape cascade: truncated to nothing");
  ShapeCascade c;
  c.num_parts_ = num_parts_;
  c.mean_ = mean_;
  c.levels_.assign(levels_.begin(), levels_.begin() + std::min<size_t>(levels_.size(), levels));
  size_t total = 0;
  for (Level& level : c.levels_) {
    level.num_trees = std::min(level.num_trees, trees);
    level.splits.resize(static_cast<size_t>(level.num_trees) * level.num_splits);
    total += static_cast<size_t>(level.num_trees) * level.num_leaves * mean_.size();
  }
  c.leaf_arena_.reset(AllocateHuge(std::max<size_t>(total, 1) * sizeof(float)));
  float* at = static_cast<float*>(c.leaf_arena_.get());
  for (Level& level : c.levels_) {
    const size_t n = static_cast<size_t>(level.num_trees) * level.num_leaves * mean_.size();
    std::memcpy(at, level.leaf_data, n * sizeof(float));
    level.leaf_data = at;
    at += n;
  }
  return c;
}

namespace {

// A read-only private mapping of a whole file at a 2 MB-aligned address, advised for huge pages:
// the page cache holds a file written in one piece (the build's expcap_write_cascade) or read
// through such a mapping in 2 MB folios at 2 MB file offsets, which the kernel then maps with one
// page-table entry each (FilePmdMapped), as it would anonymous huge pages. nullptr on failure.
void* MapFileAligned(int fd, size_t size) {
  constexpr size_t kHuge = size_t{2} << 20;
  const size_t page = static_cast<size_t>(::sysconf(_SC_PAGESIZE));
  const size_t len = (size + page - 1) / page * page;
  void* reserved = ::mmap(nullptr, len + kHuge, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE,
                          -1, 0);
  if (reserved == MAP_FAILED) return nullptr;
  const uintptr_t start = reinterpret_cast<uintptr_t>(reserved);
  const uintptr_t aligned = (start + kHuge - 1) & ~(kHuge - 1);
  if (aligned > start) ::munmap(reserved, aligned - start);
  if (start + kHuge > aligned) {
    ::munmap(reinterpret_cast<void*>(aligned + len), start + kHuge - aligned);
  }
  void* p = ::mmap(reinterpret_cast<void*>(aligned), size, PROT_READ, MAP_PRIVATE | MAP_FIXED, fd, 0);
  if (p == MAP_FAILED) {
    ::munmap(reinterpret_cast<void*>(aligned), len);
    return nullptr;
  }
  ::madvise(p, size, MADV_HUGEPAGE);  // advice only
  return p;
}

// The bytes of the mapping that starts at `addr` that the kernel maps with 2 MB entries
// (FilePmdMapped in /proc/self/smaps); 0 when there are none or /proc says nothing.
size_t PmdMappedBytes(const void* addr) {
  std::FILE* f = std::fopen("/proc/self/smaps", "r");
  if (f == nullptr) return 0;
  char head[32];
  std::snprintf(head, sizeof head, "%lx-", static_cast<unsigned long>(reinterpret_cast<uintptr_t>(addr)));
  char line[512];
  bool in_vma = false;
  size_t bytes = 0;
  while (std::fgets(line, sizeof line, f) != nullptr) {
    if (!in_vma) {
      in_vma = std::strncmp(line, head, std::strlen(head)) == 0;
    } else if (std::strncmp(line, "FilePmdMapped:", 14) == 0) {
      bytes = std::strtoull(line + 14, nullptr, 10) * 1024;
      break;
    } else if (std::strncmp(line, "VmFlags:", 8) == 0) {
      break;  // the mapping's last line
    }
  }
  std::fclose(f);
  return bytes;
}

}  // namespace

// The compiled file made for `model` by the build (or installed), if there is one with the
// model's stamp: <stem>.cascade in the build's models folder or the data search path. Its leaves
// are used in place, from the page cache, when the kernel maps them in 2 MB pages (or the file
// is small); else they are copied into a block of fresh huge pages as before. The copy costs
// the kernel zeroing 66 MB of huge pages first: 0.05-0.7 s of system time a run on the
// development VM (perf: clear_page_erms under do_huge_pmd_anonymous_page, 21 % of a one-thread
// `expcap track` of the dev slice), the mapping ~1 ms, and it is shared by every process
// that runs at once (batch workers).
std::shared_ptr<const ShapeCascade> ShapeCascade::LoadCompiledFor(const std::filesystem::path& model) {
  SourceStamp want;
  try {
    want = StampOf(model);
  } catch (const Error&) {
    return nullptr;
  }
  std::vector<std::filesystem::path> dirs = {EXPCAP_BUILD_MODELS_DIR};
  for (const auto& dir : DataSearchPath()) dirs.push_back(dir);
  const std::string name = model.stem().string() + ".cascade";
  // Below this size 4 kB pages cost a fit little (the TLB covers a few MB).
  constexpr size_t kSmall = size_t{4} << 20;
  for (const auto& dir : dirs) {
    const std::filesystem::path file = dir / name;
    const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) continue;
    struct stat st {};
    void* map = nullptr;
    if (::fstat(fd, &st) == 0 && st.st_size >= 40) map = MapFileAligned(fd, static_cast<size_t>(st.st_size));
    std::shared_ptr<const ShapeCascade> c;
    if (map != nullptr) {
      const size_t size = static_cast<size_t>(st.st_size);
      bool keep_map = false;
      try {
        // The stamp first: a file made from another model is skipped without reading on.
        SourceStamp got;
        std::memcpy(&got.size, static_cast<const char*>(map) + 24, sizeof got.size);
        std::memcpy(&got.mtime_ns, static_cast<const char*>(map) + 32, sizeof got.mtime_ns);
        if (got.size == want.size && got.mtime_ns == want.mtime_ns) {
#ifdef MADV_POPULATE_READ
          ::madvise(map, size, MADV_POPULATE_READ);  // every page now (failure: on first use)
#endif
          const size_t whole = size / (size_t{2} << 20) * (size_t{2} << 20);
          if (size < kSmall || PmdMappedBytes(map) + (whole / 10) >= whole) {
            ShapeCascade in_place = FromCompiled(static_cast<const char*>(map), size, file.string(),
                                                 nullptr, {}, /*leaves_in_place=*/true);
            in_place.leaf_arena_ = std::unique_ptr<void, LeafDeleter>(map, LeafDeleter{size});
            keep_map = true;
            c = std::make_shared<const ShapeCascade>(std::move(in_place));
          } else {
            const auto read_leaves = [&](void* to, size_t offset, size_t bytes) {
              size_t done = 0;
              while (done < bytes) {
                const ssize_t n = ::pread(fd, static_cast<char*>(to) + done, bytes - done,
                                          static_cast<off_t>(offset + done));
                if (n <= 0) throw Error("cannot read '" + file.string() + "'");
                done += static_cast<size_t>(n);
              }
            };
            c = std::make_shared<const ShapeCascade>(
                FromCompiled(static_cast<const char*>(map), size, file.string(), nullptr, read_leaves));
          }
        }
      } catch (const Error&) {
        // Damaged: parse dlib's file instead.
        c.reset();
      }
      if (!keep_map) ::munmap(map, size);
    }
    ::close(fd);
    if (c) return c;
  }
  return nullptr;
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
  if (auto compiled = LoadCompiledFor(path)) {
    cache.emplace(key, compiled);
    return compiled;
  }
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
  Require(!image.empty() && (image.type() == CV_8UC3 || image.type() == CV_8UC1),
          "shape cascade: expected an 8-bit BGR or gray image");
  Require(box.width > 0 && box.height > 0, "shape cascade: empty box");
  std::vector<float> shape = mean_;
  RunLevels(image, box, shape);
  const dlib::point_transform_affine to_img = UnnormalizingTform(ToDlib(box));
  std::vector<Eigen::Vector2d> out(static_cast<size_t>(num_parts_));
  for (int i = 0; i < num_parts_; ++i) {
    const dlib::vector<double, 2> p = to_img(dlib::vector<float, 2>(shape[2 * i], shape[2 * i + 1]));
    out[static_cast<size_t>(i)] = {p.x(), p.y()};
  }
  return out;
}

void ShapeCascade::RunLevels(const cv::Mat& image, const cv::Rect& box,
                             std::vector<float>& shape) const {
  const dlib::rectangle rect = ToDlib(box);
  const dlib::point_transform_affine to_img = UnnormalizingTform(rect);
  const std::vector<dlib::vector<float, 2>> mean_points = AsPoints(mean_);
  const size_t dims = mean_.size();
  const bool bgr = image.type() == CV_8UC3;
  std::vector<int> feature;  // whole intensities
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
      const dlib::dpoint q = to_img(tform * d + at);
      // Far outside (or NaN, from a degenerate shape): not converted to whole pixels at all.
      if (!(std::abs(q.x()) < 1e9 && std::abs(q.y()) < 1e9)) {
        feature[i] = 0;
        continue;
      }
      const dlib::point p(q);  // rounded as dlib rounds
      if (p.x() < 0 || p.y() < 0 || p.x() >= image.cols || p.y() >= image.rows) {
        feature[i] = 0;
      } else if (bgr) {
        const uint8_t* px = image.ptr<uint8_t>(static_cast<int>(p.y())) + 3 * p.x();
        feature[i] = static_cast<int>((static_cast<unsigned>(px[0]) + px[1] + px[2]) / 3);
      } else {
        feature[i] = image.at<uint8_t>(static_cast<int>(p.y()), static_cast<int>(p.x()));
      }
    }
    // The trees: walk each complete tree to its leaf (the features are fixed for the level, so
    // all leaves are known first), then add the leaves' shape increments in tree order (dlib's
    // order). The walks go kWalks trees at a time without branches (every tree has the same
    // depth): the split loads of one tree overlap the others' and no branch is mispredicted
    // (perf: the walk was half the cascade's time with one data-dependent branch a node).
    // The leaves are the model's bulk (65 MB) and a fit reads one per tree from memory: the
    // next leaves are prefetched while one is added (-20 % per fit).
    const Split* splits = level.splits.data();
    const float* leaves = level.leaf_data;
    const size_t tree_stride = static_cast<size_t>(level.num_leaves) * dims;
    const int* f = feature.data();
    leaf_of.resize(static_cast<size_t>(level.num_trees));
    constexpr int kWalks = 8;
    int t = 0;
    for (; t + kWalks <= level.num_trees; t += kWalks) {
      int node[kWalks] = {};
      for (int d = 0; d < level.depth; ++d) {
        for (int j = 0; j < kWalks; ++j) {
          const Split& sp = splits[static_cast<size_t>(t + j) * level.num_splits + node[j]];
          node[j] = 2 * node[j] + 2 - static_cast<int>(f[sp.idx1] - f[sp.idx2] > sp.thresh);
        }
      }
      for (int j = 0; j < kWalks; ++j) {
        leaf_of[static_cast<size_t>(t + j)] =
            leaves + (t + j) * tree_stride + (node[j] - level.num_splits) * dims;
      }
    }
    for (; t < level.num_trees; ++t) {
      const Split* sp = splits + static_cast<size_t>(t) * level.num_splits;
      int i = 0;
      for (int d = 0; d < level.depth; ++d) {
        i = 2 * i + 2 - static_cast<int>(f[sp[i].idx1] - f[sp[i].idx2] > sp[i].thresh);
      }
      leaf_of[static_cast<size_t>(t)] = leaves + t * tree_stride + (i - level.num_splits) * dims;
    }
    constexpr int kAhead = 4;  // leaves in flight
    // Every cache line a leaf touches (a leaf is not line-aligned).
    const auto prefetch = [dims](const float* leaf) {
      const uintptr_t first = reinterpret_cast<uintptr_t>(leaf) & ~uintptr_t{63};
      const uintptr_t last = reinterpret_cast<uintptr_t>(leaf + dims) - 1;
      for (uintptr_t a = first; a <= last; a += 64) __builtin_prefetch(reinterpret_cast<const void*>(a));
    };
    for (t = 0; t < std::min(kAhead, level.num_trees); ++t) prefetch(leaf_of[static_cast<size_t>(t)]);
    float* out = shape.data();
    for (t = 0; t < level.num_trees; ++t) {
      if (t + kAhead < level.num_trees) {
        prefetch(leaf_of[static_cast<size_t>(t + kAhead)]);
      }
      const float* leaf = leaf_of[static_cast<size_t>(t)];
#pragma omp simd
      for (size_t k = 0; k < dims; ++k) out[k] += leaf[k];
    }
  }
}

}  // namespace expcap::tracking
