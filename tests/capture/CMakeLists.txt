# capture tests: generated clips written and read back (with ffprobe as the independent judge),
# broken inputs, image folders, and the `expcap probe` command.
expcap_add_test(capture video_io SRCS video_io_test.cc
  LINK expcap::capture nlohmann_json::nlohmann_json)
expcap_add_test(capture video_reader_errors SRCS video_reader_errors_test.cc
  LINK expcap::capture nlohmann_json::nlohmann_json)
expcap_add_test(capture image_folder_source SRCS image_folder_source_test.cc
  LINK expcap::capture)
expcap_add_test(capture probe_cli SRCS probe_cli_test.cc
  LINK expcap::capture nlohmann_json::nlohmann_json)
add_dependencies(capture_probe_cli expcap)
expcap_add_test(capture skin_segmentation SRCS skin_segmentation_test.cc
  LINK expcap::capture)
expcap_add_test(capture autorotate SRCS autorotate_test.cc
  LINK expcap::capture nlohmann_json::nlohmann_json)
expcap_add_test(capture video_audio SRCS video_audio_test.cc
  LINK expcap::capture nlohmann_json::nlohmann_json)
expcap_add_test(capture letterbox SRCS letterbox_test.cc
  LINK expcap::capture)
expcap_add_test(capture prefetch_source SRCS prefetch_source_test.cc
  LINK expcap::capture nlohmann_json::nlohmann_json)
