expcap_add_library(capture
  SRCS src/video_reader.cc src/video_writer.cc src/image_folder_source.cc
       src/skin_segmentation.cc src/letterbox.cc src/prefetch_source.cc
  PUBLIC_LINK expcap::base expcap_opencv
  PRIVATE_LINK PkgConfig::FFMPEG)
