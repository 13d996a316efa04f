// Whole-file reads and JSON parsing with expcap's error policy (error.h): every reader of a text
// format starts here, so a missing file, a folder, a read error and malformed JSON are reported
// the same way everywhere (one line naming the file).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace expcap {

// The bytes of `path`. Throws Error "PATH: file not found", "PATH: is a folder, expected WHAT", "PATH: cannot open for
// reading (HINT)" or "PATH: read error". `what` names the expected content ("a points file");
// `hint`, when given, says where such a file comes from.
std::string ReadFileText(const std::filesystem::path& path, std::string_view what = "a file",
                         std::string_view hint = "");

// nlohmann's parse of `text`, any of its exceptions (a syntax error, or out_of_range 406 for a
// number beyond double) thrown as Error "ORIGIN: not valid JSON: WHY".
nlohmann::json ParseJsonText(std::string_view text, std::string_view origin);

}  // namespace expcap
