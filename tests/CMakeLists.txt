find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(mvfilter_tests
  ransac_test.cc
  sprt_test.cc
  samplers_test.cc
  solvers_test.cc
  epipolar_test.cc
  essential_test.cc
  rotation_compensation_test.cc
  motion_vector_test.cc
  refine_test.cc
  select_test.cc
  focal_test.cc
  sequence_test.cc
  matching_test.cc
  thread_test.cc
  internal_test.cc
  scratch_test.cc
  degenerate_test.cc
)
target_link_libraries(mvfilter_tests PRIVATE mvfilter::mvfilter mvfilter_synthetic GTest::gtest GTest::gtest_main
                                             opencv_imgproc)
target_compile_options(mvfilter_tests PRIVATE -Wall -Wextra)

# The README's C++ snippet, extracted from README.md at build time and run by readme_test.cc.
set(readme_snippet ${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cc)
add_custom_command(OUTPUT ${readme_snippet}
                   COMMAND ${CMAKE_COMMAND} -DREADME=${PROJECT_SOURCE_DIR}/README.md
                           -DOUT=${readme_snippet}
                           -P ${CMAKE_CURRENT_SOURCE_DIR}/readme/extract_cpp.cmake
                   DEPENDS ${PROJECT_SOURCE_DIR}/README.md readme/extract_cpp.cmake
                   COMMENT "Extracting the README's C++ snippet")
target_sources(mvfilter_tests PRIVATE readme/readme_test.cc ${readme_snippet})
# Tests of the internal machinery (RANSAC, SPRT, samplers, estimators, kernels) include src/.
target_include_directories(mvfilter_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
gtest_discover_tests(mvfilter_tests DISCOVERY_TIMEOUT 60)

add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DBINARY_DIR=${PROJECT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer.cmake)

if(MVFILTER_BUILD_EXAMPLES)
  add_executable(mvfilter_tools_tests tools_test.cc real_data_test.cc rendered_sequence_test.cc
                                     fuzz/corpus_test.cc)
  target_link_libraries(mvfilter_tools_tests PRIVATE mvfilter_tools mvfilter_synthetic GTest::gtest
                                                     GTest::gtest_main)
  target_compile_definitions(mvfilter_tools_tests PRIVATE
    MVFILTER_EVALUATE="$<TARGET_FILE:mvfilter_evaluate>"
    MVFILTER_MATCH="$<TARGET_FILE:mvfilter_match>"
    MVFILTER_RENDER="$<TARGET_FILE:mvfilter_render>"
    MVFILTER_SELECT="$<TARGET_FILE:mvfilter_select>"
    MVFILTER_TRACK="$<TARGET_FILE:mvfilter_track>"
    MVFILTER_JHU_ROTATION="$<TARGET_FILE:mvfilter_jhu_rotation>"
    MVFILTER_POSED_PAIRS="$<TARGET_FILE:mvfilter_posed_pairs>"
    MVFILTER_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
    MVFILTER_FUZZ_CORPUS="${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus")
  target_include_directories(mvfilter_tools_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fuzz)
  add_dependencies(mvfilter_tools_tests mvfilter_evaluate mvfilter_match mvfilter_render
                   mvfilter_select mvfilter_track mvfilter_jhu_rotation mvfilter_posed_pairs)
  gtest_discover_tests(mvfilter_tools_tests DISCOVERY_TIMEOUT 60)
endif()

# libFuzzer targets (clang): scripts/fuzz builds and runs them.
if(MVFILTER_FUZZ)
  foreach(target parse select)
    add_executable(mvfilter_${target}_fuzzer fuzz/${target}_fuzzer.cc)
    target_link_libraries(mvfilter_${target}_fuzzer PRIVATE mvfilter_tools)
    target_link_options(mvfilter_${target}_fuzzer PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
