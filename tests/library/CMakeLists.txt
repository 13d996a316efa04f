expcap_add_test(library storage SRCS library_test.cc LINK expcap::library expcap::samples)
expcap_add_test(library robustness SRCS robustness_test.cc LINK expcap::library expcap::samples SQLiteCpp)
expcap_add_test(library ingest SRCS ingest_test.cc LINK expcap::library expcap::samples)
expcap_add_test(library merge SRCS merge_test.cc LINK expcap::library expcap::samples)
