# base tests: SHA-256 (OpenSSL) against the FIPS 180-4 vectors; the data search path; whole-file reads and JSON errors.
expcap_add_test(base sha256 SRCS sha256_test.cc LINK expcap::base)
expcap_add_test(base data_path SRCS data_path_test.cc LINK expcap::base)
expcap_add_test(base text_file SRCS text_file_test.cc LINK expcap::base)
expcap_add_test(base two_lanes SRCS two_lanes_test.cc LINK expcap::base)
