# base tests: SHA-256 (OpenSSL) against the FIPS 180-4 vectors.
expcap_add_test(base sha256 SRCS sha256_test.cc LINK expcap::base)
