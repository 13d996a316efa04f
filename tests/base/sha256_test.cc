// SHA-256 (OpenSSL EVP) against the FIPS 180-4 / NIST example vectors and across block boundaries.
#include "expcap/base/sha256.h"

#include <fstream>

#include <gtest/gtest.h>

#include "expcap/base/error.h"
#include "test_support.h"

namespace expcap {
namespace {

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(Sha256Hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(Sha256Hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, FileEqualsBytesAcrossBlockSizes) {
  expcap::testing::TempDir dir;
  for (size_t size : {0u, 55u, 56u, 63u, 64u, 65u, 119u, 65536u, 65537u, 200000u}) {
    std::string bytes(size, '\0');
    for (size_t i = 0; i < size; ++i) bytes[i] = static_cast<char>((i * 131 + 7) & 0xff);
    const auto path = dir / ("f" + std::to_string(size));
    std::ofstream(path, std::ios::binary) << bytes;
    EXPECT_EQ(Sha256FileHex(path), Sha256Hex(bytes)) << size;
  }
  EXPECT_NE(Sha256Hex("abd"), Sha256Hex("abc"));
  EXPECT_THROW(Sha256FileHex(dir / "missing"), Error);
  EXPECT_THROW(Sha256FileHex(dir.path()), Error);  // a folder is not a file's bytes
}

// coreutils' sha256sum, an implementation independent of OpenSSL, agrees on a file.
TEST(Sha256, AgreesWithSha256sum) {
  expcap::testing::TempDir dir;
  std::string bytes(300000, '\0');
  for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * i + 3 * i) & 0xff);
  const auto path = dir / "blob.bin";
  std::ofstream(path, std::ios::binary) << bytes;
  const auto r = expcap::testing::RunCommand("sha256sum '" + path.string() + "'");
  if (r.exit_code != 0) GTEST_SKIP() << "sha256sum not available";
  EXPECT_EQ(r.out.substr(0, 64), Sha256FileHex(path));
}

}  // namespace
}  // namespace expcap
