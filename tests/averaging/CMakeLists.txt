# averaging tests (paper 6.2 steps 2-3, 6.3): time alignment, recovery of the generator's
# mean expression, retargeting, expression files.
expcap_add_test(averaging averaging
  SRCS align_test.cc average_test.cc retarget_test.cc expression_test.cc
  LINK expcap::averaging expcap::samples)
