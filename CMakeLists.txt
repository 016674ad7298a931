cmake_minimum_required(VERSION 3.16)
project(mvfilter VERSION 0.1.0 LANGUAGES CXX)

option(MVFILTER_BUILD_TESTS "Build the GoogleTest suite" ON)
option(MVFILTER_BUILD_EXAMPLES "Build the examples and the command-line tools" ON)
option(MVFILTER_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
option(MVFILTER_BUILD_PYTHON "Build the Python module (pybind11)" OFF)
option(MVFILTER_SANITIZE "Build everything with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MVFILTER_TSAN "Build everything with ThreadSanitizer" OFF)
option(MVFILTER_FUZZ "Build the libFuzzer targets (needs clang; implies ASan and UBSan)" OFF)
option(MVFILTER_WERROR "Treat the project's compiler warnings as errors (CI)" OFF)

if(MVFILTER_SANITIZE OR MVFILTER_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MVFILTER_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
if(MVFILTER_WERROR)
  add_compile_options(-Werror)
endif()
if(MVFILTER_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

include(GNUInstallDirs)

# Public dependencies: Eigen (geometry types in every header) and OpenCV (the cv::Point2f
# overload of select() and the ORB matching stage). Ceres is private to the refinement stage.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core features2d calib3d imgproc imgcodecs)
find_package(Ceres REQUIRED)

add_library(mvfilter
  src/internal/checks.cc
  src/internal/coherence.cc
  src/internal/depth_consistency.cc
  src/internal/focal.cc
  src/internal/motion_consistency.cc
  src/internal/estimators.cc
  src/internal/calibration.cc
  src/internal/gates.cc
  src/internal/descriptor_search.cc
  src/internal/model_selection.cc
  src/internal/reference_age.cc
  src/internal/rival.cc
  src/internal/real_eigenvalues.cc
  src/internal/sturm.cc
  src/internal/sampson_fit.cc
  src/internal/scratch.cc
  src/solvers/eight_point.cc
  src/solvers/five_point.cc
  src/solvers/seven_point.cc
  src/matching.cc
  src/ransac.cc
  src/epipolar.cc
  src/essential.cc
  src/homography.cc
  src/rotation_compensation.cc
  src/motion_vector.cc
  src/refine.cc
  src/options.cc
  src/select.cc
  src/sequence.cc
  src/types.cc
)
add_library(mvfilter::mvfilter ALIAS mvfilter)
target_compile_features(mvfilter PUBLIC cxx_std_17)
set_target_properties(mvfilter PROPERTIES CXX_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON
                                          VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(mvfilter
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(mvfilter
  PUBLIC Eigen3::Eigen opencv_core opencv_features2d
  PRIVATE opencv_calib3d
  PRIVATE Ceres::ceres)
target_compile_options(mvfilter PRIVATE -Wall -Wextra -Wpedantic -fno-math-errno)
# The descriptor search's builds must agree bit for bit on which keypoints lie within the radius:
# no build may fuse the squared distance's multiply and add where another does not.
set_source_files_properties(src/internal/descriptor_search.cc PROPERTIES
                            COMPILE_OPTIONS -ffp-contract=off)

# Synthetic two-view scenes and videos with known truth, for the tests, the demo and the
# benchmarks.
if(MVFILTER_BUILD_TESTS OR MVFILTER_BUILD_EXAMPLES OR MVFILTER_BUILD_BENCHMARKS)
  add_library(mvfilter_synthetic STATIC tests/support/synthetic.cc tests/support/video.cc)
  target_include_directories(mvfilter_synthetic PUBLIC ${PROJECT_SOURCE_DIR}/tests/support)
  target_link_libraries(mvfilter_synthetic PUBLIC mvfilter::mvfilter PRIVATE opencv_imgproc)
endif()

if(MVFILTER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(MVFILTER_BUILD_EXAMPLES)
  add_subdirectory(examples)
  add_subdirectory(tools)
endif()
if(MVFILTER_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(MVFILTER_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# ---- install and export ---------------------------------------------------------------------
include(CMakePackageConfigHelpers)
install(TARGETS mvfilter EXPORT mvfilterTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/mvfilter DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(MVFILTER_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/mvfilter)
install(EXPORT mvfilterTargets NAMESPACE mvfilter:: DESTINATION ${MVFILTER_CMAKE_DIR})
get_target_property(MVFILTER_TYPE mvfilter TYPE)
if(MVFILTER_TYPE STREQUAL "STATIC_LIBRARY")
  set(MVFILTER_STATIC ON)
else()
  set(MVFILTER_STATIC OFF)
endif()
configure_package_config_file(cmake/mvfilterConfig.cmake.in
  ${PROJECT_BINARY_DIR}/mvfilterConfig.cmake INSTALL_DESTINATION ${MVFILTER_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mvfilterConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mvfilterConfig.cmake
              ${PROJECT_BINARY_DIR}/mvfilterConfigVersion.cmake
        DESTINATION ${MVFILTER_CMAKE_DIR})
