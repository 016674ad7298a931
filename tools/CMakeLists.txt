# Command-line tools: pair evaluation, two-image matching, and the renderer of annotated pairs.
add_library(mvfilter_tools STATIC annotated_pair.cc evaluation.cc drawing.cc cli.cc)
target_include_directories(mvfilter_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mvfilter_tools PUBLIC mvfilter::mvfilter opencv_imgproc opencv_imgcodecs
                                            opencv_calib3d)
target_compile_options(mvfilter_tools PRIVATE -Wall -Wextra)

foreach(tool evaluate match render)
  set(src ${tool}.cc)
  if(tool STREQUAL "render")
    set(src render_pairs.cc)
  endif()
  add_executable(mvfilter_${tool} ${src})
  target_link_libraries(mvfilter_${tool} PRIVATE mvfilter_tools)
  target_compile_options(mvfilter_${tool} PRIVATE -Wall -Wextra)
endforeach()
