#include "blob.h"

#include <bit>
#include <cstring>

#include "expcap/base/error.h"

namespace expcap::library::internal {
namespace {

constexpr size_t kShapeDoubles = 2 * landmarks::kNumPoints;

void PutU64(std::string& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
uint64_t GetU64(const char* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= uint64_t{static_cast<unsigned char>(p[i])} << (8 * i);
  return v;
}
void PutDouble(std::string& out, double d) { PutU64(out, std::bit_cast<uint64_t>(d)); }
double GetDouble(const char* p) { return std::bit_cast<double>(GetU64(p)); }

void AppendShape(std::string& out, const landmarks::Shape& shape) {
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    PutDouble(out, shape[i].x());
    PutDouble(out, shape[i].y());
  }
}
landmarks::Shape ReadShape(const char* p) {
  landmarks::Shape s;
  for (int i = 0; i < landmarks::kNumPoints; ++i) {
    s[i] = Eigen::Vector2d(GetDouble(p + 16 * i), GetDouble(p + 16 * i + 8));
  }
  return s;
}
void RequireSize(std::string_view blob, size_t expected, const std::string& what) {
  Require(blob.size() == expected, "library: " + what + ": stored data has " +
                                       std::to_string(blob.size()) + " bytes, expected " +
                                       std::to_string(expected) + " (damaged entry)");
}

}  // namespace

std::string EncodeShapes(const std::vector<landmarks::Shape>& shapes) {
  std::string out;
  out.reserve(shapes.size() * kShapeDoubles * 8);
  for (const auto& s : shapes) AppendShape(out, s);
  return out;
}
std::string EncodeShape(const landmarks::Shape& shape) {
  std::string out;
  AppendShape(out, shape);
  return out;
}
std::string EncodeDoubles(const std::vector<double>& values) {
  std::string out;
  for (double v : values) PutDouble(out, v);
  return out;
}
std::string EncodeInt64s(const std::vector<int64_t>& values) {
  std::string out;
  for (int64_t v : values) PutU64(out, static_cast<uint64_t>(v));
  return out;
}

std::vector<landmarks::Shape> DecodeShapes(std::string_view blob, size_t count,
                                           const std::string& what) {
  RequireSize(blob, count * kShapeDoubles * 8, what);
  std::vector<landmarks::Shape> shapes;
  shapes.reserve(count);
  for (size_t k = 0; k < count; ++k) shapes.push_back(ReadShape(blob.data() + k * kShapeDoubles * 8));
  return shapes;
}
landmarks::Shape DecodeShape(std::string_view blob, const std::string& what) {
  RequireSize(blob, kShapeDoubles * 8, what);
  return ReadShape(blob.data());
}
std::vector<double> DecodeDoubles(std::string_view blob, size_t count, const std::string& what) {
  RequireSize(blob, count * 8, what);
  std::vector<double> v(count);
  for (size_t k = 0; k < count; ++k) v[k] = GetDouble(blob.data() + 8 * k);
  return v;
}
std::vector<int64_t> DecodeInt64s(std::string_view blob, size_t count, const std::string& what) {
  RequireSize(blob, count * 8, what);
  std::vector<int64_t> v(count);
  for (size_t k = 0; k < count; ++k) v[k] = static_cast<int64_t>(GetU64(blob.data() + 8 * k));
  return v;
}

}  // namespace expcap::library::internal
