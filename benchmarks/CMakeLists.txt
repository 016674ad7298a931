find_package(benchmark REQUIRED)
add_executable(mvfilter_benchmarks benchmarks.cc)
# The solver and RANSAC benchmarks time the internal estimators.
target_include_directories(mvfilter_benchmarks PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(mvfilter_benchmarks PRIVATE mvfilter::mvfilter mvfilter_synthetic
                                                  benchmark::benchmark opencv_calib3d opencv_imgproc)
if(MVFILTER_BUILD_TESTS)
  # Keeps the suite building and running; timing is never asserted in tests.
  add_test(NAME benchmarks_smoke
           COMMAND mvfilter_benchmarks --benchmark_filter=^BM_Select/250/10$|^BM_OpenCV_USAC_MAGSAC/250/10$|^BM_EightPointSolve$|^BM_Sequence640$|^BM_SelectOnThread/matches:50000/where:1$
                   --benchmark_min_time=0.01)
endif()
