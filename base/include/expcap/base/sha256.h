// SHA-256 (FIPS 180-4) content hashes, for the provenance of videos and tracks (expression
// library, batch resumption). Computed by OpenSSL's EVP interface (libcrypto), linked privately.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace expcap {

// Lower-case hex digest (64 characters) of the bytes.
std::string Sha256Hex(std::string_view bytes);
// Digest of a file's bytes, read in 64 KiB blocks. Throws expcap::Error naming the file if it
// cannot be opened or read.
std::string Sha256FileHex(const std::filesystem::path& path);

}  // namespace expcap
