add_executable(mvfilter_demo demo.cc)
target_link_libraries(mvfilter_demo PRIVATE mvfilter::mvfilter mvfilter_synthetic)
