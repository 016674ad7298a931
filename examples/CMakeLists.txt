add_executable(mvfilter_demo demo.cc)
target_link_libraries(mvfilter_demo PRIVATE mvfilter::mvfilter mvfilter_synthetic)

add_executable(mvfilter_jhu_rotation jhu_rotation.cc)
target_link_libraries(mvfilter_jhu_rotation PRIVATE mvfilter::mvfilter opencv_imgproc
                                                    opencv_imgcodecs opencv_calib3d)
