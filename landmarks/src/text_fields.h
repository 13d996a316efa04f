// Private helpers of the landmarks readers and writers: strict number parsing and exact
// (round-trip) number formatting. Not part of the public interface.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace expcap::landmarks::internal {

// Whole-field parses: the entire (already trimmed) text must be the number, otherwise nullopt.
// Doubles accept what std::from_chars accepts in general format, including "nan" and "inf";
// callers decide whether non-finite values are allowed.
std::optional<double> ParseDouble(std::string_view text);
std::optional<int64_t> ParseInt64(std::string_view text);

// Shortest decimal text that reads back to exactly the same double (std::to_chars); non-finite
// values come out as "nan", "inf", "-inf".
std::string FormatDouble(double value);

// Removes leading and trailing spaces, tabs and a trailing '\r'.
std::string_view Trim(std::string_view text);

// Splits text at `sep`, without trimming.
std::vector<std::string_view> Split(std::string_view text, char sep);

// Splits on runs of spaces/tabs, dropping empty pieces.
std::vector<std::string_view> SplitWhitespace(std::string_view text);

// Printable, shortened quote of a field for an error message ("'abc'", long text cut at 40 chars).
std::string Quote(std::string_view text);

}  // namespace expcap::landmarks::internal
