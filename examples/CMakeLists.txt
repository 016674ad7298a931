add_executable(mvfilter_demo demo.cc)
target_link_libraries(mvfilter_demo PRIVATE mvfilter::mvfilter mvfilter_synthetic)

find_package(CLI11 2.1 REQUIRED)  # argument parsing (Debian: libcli11-dev)
add_executable(mvfilter_jhu_rotation jhu_rotation.cc)
target_link_libraries(mvfilter_jhu_rotation PRIVATE mvfilter::mvfilter opencv_imgproc
                                                    opencv_imgcodecs opencv_calib3d CLI11::CLI11)

add_executable(mvfilter_refine_methods refine_methods.cc)
target_link_libraries(mvfilter_refine_methods PRIVATE mvfilter::mvfilter mvfilter_synthetic)

add_executable(mvfilter_posed_pairs posed_pairs.cc)
target_link_libraries(mvfilter_posed_pairs PRIVATE mvfilter::mvfilter opencv_imgcodecs
                                                   opencv_calib3d CLI11::CLI11)
