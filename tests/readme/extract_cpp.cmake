# Writes README.md's first C++ block as a function, so that the test suite compiles and runs the
# snippet exactly as the README shows it: its #include lines go to the top, the rest becomes the
# body of readme_cpp_snippet(image_a, image_b, K), which returns the snippet's Selection `s`.
# Usage: cmake -DREADME=... -DOUT=... -P extract_cpp.cmake
file(READ "${README}" text)
string(FIND "${text}" "```cpp\n" start)
if(start EQUAL -1)
  message(FATAL_ERROR "${README}: no ```cpp block")
endif()
math(EXPR start "${start} + 7")
string(SUBSTRING "${text}" ${start} -1 rest)
string(FIND "${rest}" "```" stop)
string(SUBSTRING "${rest}" 0 ${stop} block)
# A CMake list splits at semicolons: hide the code's own before splitting at line ends.
string(REPLACE ";" "<semicolon>" block "${block}")
string(REPLACE "\n" ";" lines "${block}")
set(includes "")
set(body "")
foreach(line IN LISTS lines)
  string(REPLACE "<semicolon>" ";" line "${line}")
  if(line MATCHES "^#include")
    string(APPEND includes "${line}\n")
  else()
    string(APPEND body "  ${line}\n")
  endif()
endforeach()
file(WRITE "${OUT}.tmp"
  "// Generated from README.md by tests/readme/extract_cpp.cmake; do not edit.\n"
  "${includes}\n"
  "#include <Eigen/Core>\n#include <opencv2/core.hpp>\n\n"
  "mvfilter::Selection readme_cpp_snippet(const cv::Mat& image_a, const cv::Mat& image_b,\n"
  "                                       const Eigen::Matrix3d& K) {\n"
  "${body}"
  "  return s;\n}\n")
# Rewritten only when it changes, so that an unchanged README rebuilds nothing.
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different "${OUT}.tmp" "${OUT}")
file(REMOVE "${OUT}.tmp")
