# An outside project that uses an installed mvfilter.
cmake_minimum_required(VERSION 3.16)
project(mvfilter_consumer LANGUAGES CXX)
find_package(mvfilter REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE mvfilter::mvfilter)
