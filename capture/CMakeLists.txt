expcap_add_library(capture
  SRCS src/video_reader.cc src/video_writer.cc src/image_folder_source.cc
       src/skin_segmentation.cc src/letterbox.cc src/prefetch_source.cc src/image_io.cc
  PUBLIC_LINK expcap::base expcap_opencv
  PRIVATE_LINK PkgConfig::FFMPEG ${CMAKE_DL_LIBS})
# Image I/O loads OpenCV's imgcodecs on first use (src/image_io.cc): the program does not link it.
target_compile_definitions(expcap_capture PRIVATE
  EXPCAP_IMGCODECS_SONAME="$<TARGET_SONAME_FILE_NAME:opencv_imgcodecs>")
