// Small helpers the subcommands share: the one-line error text, lower-casing, output folders and
// extension checks. Every check throws expcap::Error naming the option and the value.
#pragma once

#include <filesystem>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "expcap/normalize/motion.h"

namespace expcap::cli {

// --json output: `value` indented by 2, then a newline, on stdout.
void PrintJson(const nlohmann::ordered_json& value);

// JSON has no NaN: a value that does not exist (e.g. no frame compared) is null.
nlohmann::ordered_json JsonNumber(double value);

// "expcap: error: <message>\n" with any line breaks (and the whitespace around them) in `message`
// replaced by "; ", so that a failure is always exactly one line.
std::string OneLineError(const std::string& message);

// A number as a user would type it: "-1", "0.5", "1e+09", "nan".
std::string FormatNumber(double value);

// ASCII lower case.
std::string Lower(std::string text);

// The extension of `path` in lower case, with its dot (".png"), or "" when it has none.
std::string LowerExtension(const std::filesystem::path& path);

// Whether `path` names a still image expcap reads (by extension: png, jpg/jpeg, bmp, tif/tiff,
// webp, pgm, ppm: what OpenCV's imgcodecs decodes here).
bool IsImagePath(const std::filesystem::path& path);

// A photograph: an image, or a video's first frame (where a track starts), 8-bit BGR. Throws
// "<option> PATH: neither an image OpenCV can read nor a video with a frame".
cv::Mat ReadPhotoOrFirstFrame(const std::string& path, const std::string& option);

// The inputs of a command that takes files and folders: a file as given (not checked here: the
// caller says how a missing one is reported), a folder as its regular files that `keep` accepts,
// in name order. Throws "cannot list folder 'X': why" and "folder 'X' holds no KINDS".
std::vector<std::filesystem::path> ExpandFolders(
    const std::vector<std::string>& inputs,
    const std::function<bool(const std::filesystem::path&)>& keep, const std::string& kinds);

// Throws unless the extension of `path` (case-insensitive) is one of `allowed` (each with its dot):
// "<option> <path>: expected <expected>".
void RequireExtension(const std::filesystem::path& path, std::initializer_list<const char*> allowed,
                      const std::string& option, const std::string& expected);

// Throws unless the folder an output file `path` goes into exists (checked before any output of a
// command is written, so that a command either writes all its outputs or none).
void RequireOutputFolder(const std::filesystem::path& path, const std::string& option);

// Throws when the output file `output` is the file `input` (same file, by any path): writing it
// would destroy an input, e.g. `library export -o LIB.sqlite --db LIB.sqlite`.
void RequireNotAnInput(const std::filesystem::path& output, const std::filesystem::path& input,
                       const std::string& option, const std::string& input_what);

// Creates the folder `dir` (and its parents) if missing; throws naming `option` when it cannot.
void CreateOutputFolder(const std::filesystem::path& dir, const std::string& option);

// --neutral: 'first' (tracked frame), 'auto' (the calmest stretch), or a frame number; sets
// options->rule and ->frame. Throws naming --neutral otherwise.
void ParseNeutralOption(const std::string& value, normalize::NeutralOptions* options);

}  // namespace expcap::cli
