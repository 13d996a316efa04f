// Encoding of shapes and numbers as SQLite BLOBs: little-endian IEEE-754 float64 / int64,
// independent of the host byte order, so a library file moves between machines. Private.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "expcap/landmarks/shape.h"

namespace expcap::library::internal {

std::string EncodeShapes(const std::vector<landmarks::Shape>& shapes);
std::string EncodeShape(const landmarks::Shape& shape);
std::string EncodeDoubles(const std::vector<double>& values);
std::string EncodeInt64s(const std::vector<int64_t>& values);

// Decoders throw expcap::Error naming `what` when the size is not what `count` asks for.
std::vector<landmarks::Shape> DecodeShapes(std::string_view blob, size_t count,
                                           const std::string& what);
landmarks::Shape DecodeShape(std::string_view blob, const std::string& what);
std::vector<double> DecodeDoubles(std::string_view blob, size_t count, const std::string& what);
std::vector<int64_t> DecodeInt64s(std::string_view blob, size_t count, const std::string& what);

}  // namespace expcap::library::internal
