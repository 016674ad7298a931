# Command-line tools: pair evaluation, two-image matching, select() on a CSV of matches, the
# sequence front end on a video, and the renderer of annotated pairs.
# JSON through nlohmann-json and argument parsing through CLI11 (Debian: nlohmann-json3-dev,
# libcli11-dev), both header-only.
find_package(nlohmann_json 3.9 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS videoio)
# FFmpeg (Debian: libavformat-dev, libavcodec-dev, libswscale-dev, libavutil-dev), the libraries
# under OpenCV's video backend: the frame reader counts FFmpeg's decoding errors and prints one
# line instead of hundreds, and decodes grey frames straight from a video's luma plane
# (luma_video.h).
find_path(AVUTIL_INCLUDE_DIR libavutil/log.h)
find_path(AVFORMAT_INCLUDE_DIR libavformat/avformat.h)
find_path(AVCODEC_INCLUDE_DIR libavcodec/avcodec.h)
find_path(SWSCALE_INCLUDE_DIR libswscale/swscale.h)
find_library(AVUTIL_LIBRARY avutil)
find_library(AVFORMAT_LIBRARY avformat)
find_library(AVCODEC_LIBRARY avcodec)
find_library(SWSCALE_LIBRARY swscale)
if(NOT AVUTIL_INCLUDE_DIR OR NOT AVUTIL_LIBRARY OR NOT AVFORMAT_INCLUDE_DIR OR NOT AVFORMAT_LIBRARY
   OR NOT AVCODEC_INCLUDE_DIR OR NOT AVCODEC_LIBRARY OR NOT SWSCALE_INCLUDE_DIR
   OR NOT SWSCALE_LIBRARY)
  message(FATAL_ERROR "the tools need FFmpeg's libavformat, libavcodec, libswscale and libavutil "
                      "(Debian: libavformat-dev libavcodec-dev libswscale-dev libavutil-dev)")
endif()
add_library(mvfilter_tools STATIC annotated_pair.cc evaluation.cc drawing.cc cli.cc report.cc
                                  frames.cc gms.cc luma_video.cc tissue.cc rendered_sequence.cc
                                  track_scoring.cc)
target_include_directories(mvfilter_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(mvfilter_tools PRIVATE ${AVUTIL_INCLUDE_DIR} ${AVFORMAT_INCLUDE_DIR}
                                                  ${AVCODEC_INCLUDE_DIR} ${SWSCALE_INCLUDE_DIR})
target_link_libraries(mvfilter_tools PUBLIC mvfilter::mvfilter opencv_imgproc opencv_imgcodecs
                                            opencv_calib3d opencv_videoio nlohmann_json::nlohmann_json
                                            CLI11::CLI11)
target_link_libraries(mvfilter_tools PRIVATE ${AVFORMAT_LIBRARY} ${AVCODEC_LIBRARY}
                                             ${SWSCALE_LIBRARY} ${AVUTIL_LIBRARY})
target_compile_options(mvfilter_tools PRIVATE -Wall -Wextra)

foreach(tool evaluate match render select track)
  set(src ${tool}.cc)
  if(tool STREQUAL "render")
    set(src render_pairs.cc)
  endif()
  add_executable(mvfilter_${tool} ${src})
  target_link_libraries(mvfilter_${tool} PRIVATE mvfilter_tools)
  target_compile_options(mvfilter_${tool} PRIVATE -Wall -Wextra)
  # Each tool records only the libraries that it calls: mvfilter_select reads no images, and
  # Debian's OpenCV image codecs load over a hundred more libraries (GDAL, GDCM, ...) at start-up.
  target_link_options(mvfilter_${tool} PRIVATE -Wl,--as-needed)
endforeach()

# The tools go with the library: cmake --install puts them in bin/.
install(TARGETS mvfilter_evaluate mvfilter_match mvfilter_render mvfilter_select
        mvfilter_track RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
