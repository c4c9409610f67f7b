# The examples as a program outside the tree builds them, against an
# installed libreflecta: cmake -S examples -B B -DCMAKE_PREFIX_PATH=PREFIX
cmake_minimum_required(VERSION 3.18)
project(reflecta_examples LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_C_STANDARD 11)

find_package(reflecta 0.1 REQUIRED)

if(reflecta_HAVE_LIVE)
  add_executable(live_client live_client.cpp)
  target_link_libraries(live_client PRIVATE reflecta::reflecta)
endif()
add_executable(read_take read_take.c)
target_link_libraries(read_take PRIVATE reflecta::reflecta)
add_executable(convert_min convert_min.c)
target_link_libraries(convert_min PRIVATE reflecta::reflecta)
