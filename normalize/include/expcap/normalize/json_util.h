// JSON encoding of shapes and transforms shared by the motion and expression files, with strict
// readers whose errors name the file and the field ("m.json: frames[3].displacement[7]: ...").
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "expcap/landmarks/shape.h"

namespace expcap::normalize::jsonio {

// [[x,y] * 59]; a non-finite point is written as null.
nlohmann::json ShapeToJson(const landmarks::Shape& shape);
// Reads [[x,y] * 59]. null points become NaN only when allow_null; otherwise an Error.
landmarks::Shape ShapeFromJson(const nlohmann::json& j, const std::string& where,
                               bool allow_null = false);
// [[a,b,c],[d,e,f]], or null when not finite.
nlohmann::json AffineToJson(const landmarks::Affine2d& t);
landmarks::Affine2d AffineFromJson(const nlohmann::json& j, const std::string& where);

// Field access that throws expcap::Error "<where>.<key>: missing" / "...: expected a number".
const nlohmann::json& Field(const nlohmann::json& object, std::string_view key,
                            const std::string& where);
double NumberField(const nlohmann::json& object, std::string_view key, const std::string& where);
int64_t IntField(const nlohmann::json& object, std::string_view key, const std::string& where);
bool BoolField(const nlohmann::json& object, std::string_view key, const std::string& where);
std::string StringField(const nlohmann::json& object, std::string_view key,
                        const std::string& where);
// The value of an optional string field, "" when absent or null.
std::string OptionalString(const nlohmann::json& object, std::string_view key,
                           const std::string& where);

// Parses text as JSON; throws "<origin>: not valid JSON: ..." on a syntax error.
nlohmann::json Parse(std::string_view text, std::string_view origin);

// A file's "settings" value from settings JSON text: the JSON itself when it parses, the text as
// a string otherwise, null when empty (the motion and expression writers).
nlohmann::json SettingsToJson(const std::string& settings_json);
// Checks {"format": format, "version": <= version}; throws naming origin otherwise.
void CheckHeader(const nlohmann::json& root, std::string_view format, int version,
                 std::string_view origin);

// Throws unless root["scheme"] names the point scheme expcap uses (landmarks::kSchemeName).
void CheckScheme(const nlohmann::json& root, std::string_view origin);

// Reads a whole file into a string; throws expcap::Error naming it when it cannot be read.
std::string ReadFileText(const std::filesystem::path& path);

}  // namespace expcap::normalize::jsonio
