find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(mvfilter_tests
  ransac_test.cc
  fundamental_test.cc
  essential_test.cc
  rotation_compensation_test.cc
  motion_vector_test.cc
  refine_test.cc
  select_test.cc
  matching_test.cc
)
target_link_libraries(mvfilter_tests PRIVATE mvfilter::mvfilter mvfilter_synthetic GTest::gtest GTest::gtest_main
                                             opencv_imgproc)
target_compile_options(mvfilter_tests PRIVATE -Wall -Wextra)
gtest_discover_tests(mvfilter_tests DISCOVERY_TIMEOUT 60)

add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DBINARY_DIR=${PROJECT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)
