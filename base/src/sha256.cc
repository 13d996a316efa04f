// SHA-256 through OpenSSL's EVP digest interface (EVP_MD_CTX, EVP_sha256), which picks the
// fastest implementation for the CPU (SHA extensions, AVX2) and is maintained upstream.
#include "expcap/base/sha256.h"

#include <openssl/evp.h>

#include <fstream>
#include <memory>
#include <system_error>
#include <vector>

#include "expcap/base/error.h"

namespace expcap {
namespace {

struct MdContextDeleter {
  void operator()(EVP_MD_CTX* ctx) const { EVP_MD_CTX_free(ctx); }
};

// One digest in progress; every OpenSSL failure (out of memory, a disabled algorithm) is an Error.
class Hasher {
 public:
  explicit Hasher(const std::string& what) : what_(what), ctx_(EVP_MD_CTX_new()) {
    Require(ctx_ != nullptr, what_ + ": cannot allocate an OpenSSL digest context");
    Require(EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) == 1,
            what_ + ": OpenSSL cannot start SHA-256");
  }
  void Update(const void* data, size_t size) {
    if (size == 0) return;
    if (EVP_DigestUpdate(ctx_.get(), data, size) != 1) throw Error(what_ + ": OpenSSL SHA-256 failed");
  }
  std::string HexDigest() {
    unsigned char digest[EVP_MAX_MD_SIZE];
    unsigned int length = 0;
    Require(EVP_DigestFinal_ex(ctx_.get(), digest, &length) == 1 && length == 32,
            what_ + ": OpenSSL SHA-256 failed");
    static constexpr char kHex[] = "0123456789abcdef";
    std::string hex(2 * length, '0');
    for (unsigned int i = 0; i < length; ++i) {
      hex[2 * i] = kHex[digest[i] >> 4];
      hex[2 * i + 1] = kHex[digest[i] & 0xf];
    }
    return hex;
  }

 private:
  std::string what_;
  std::unique_ptr<EVP_MD_CTX, MdContextDeleter> ctx_;
};

}  // namespace

std::string Sha256Hex(std::string_view bytes) {
  Hasher h("sha256");
  h.Update(bytes.data(), bytes.size());
  return h.HexDigest();
}

std::string Sha256FileHex(const std::filesystem::path& path) {
  std::error_code ec;
  Require(!std::filesystem::is_directory(path, ec), path.string() + ": is a folder, not a file to hash");
  std::ifstream in(path, std::ios::binary);
  Require(static_cast<bool>(in), path.string() + ": cannot open for hashing");
  Hasher h(path.string());
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const std::streamsize got = in.gcount();
    if (got > 0) h.Update(buffer.data(), static_cast<size_t>(got));
  }
  Require(!in.bad(), path.string() + ": read error while hashing");
  return h.HexDigest();
}

}  // namespace expcap
