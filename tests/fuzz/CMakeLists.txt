# The libFuzzer target fuzz_urdf (make fuzz), a project of its own: libFuzzer needs clang, and the
# harness needs only the kinematics sources, compiled here directly with the fuzzer's
# instrumentation and ASan + UBSan (pivot::core would drag OpenCV and the rest in).
#   CXX=clang++ cmake -S tests/fuzz -B build/fuzz -G Ninja && cmake --build build/fuzz
cmake_minimum_required(VERSION 3.18)
project(pivotcpp_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "pivotcpp fuzz: libFuzzer needs clang, got ${CMAKE_CXX_COMPILER_ID}; "
                      "configure with -DCMAKE_CXX_COMPILER=clang++ (Debian: clang, "
                      "libclang-rt-14-dev)")
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  # -O1 -g, and no NDEBUG: Eigen's size and index assertions stay on and count as crashes.
  set(CMAKE_BUILD_TYPE Fuzz CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_FUZZ "-O1 -g")

get_filename_component(PIVOT_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
include(${PIVOT_ROOT}/cmake/PivotDependencies.cmake)  # the same wrapped system libraries

set(PIVOT_FUZZ_SANITIZERS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
add_executable(fuzz_urdf
  fuzz_urdf.cpp
  ${PIVOT_ROOT}/cpp/src/kinematics/urdf_tree.cpp
  ${PIVOT_ROOT}/cpp/src/kinematics/arm_kinematics.cpp)
target_include_directories(fuzz_urdf PRIVATE ${PIVOT_ROOT}/cpp/include)
target_link_libraries(fuzz_urdf PRIVATE Eigen3::Eigen pivot::kdl urdfdom::urdfdom_model)
# No -march=native (unlike pivot::core): liborocos-kdl's Eigen members are built without it.
target_compile_options(fuzz_urdf PRIVATE ${PIVOT_FUZZ_SANITIZERS} -fno-omit-frame-pointer
                                         -Wall -Wextra -Werror)
target_link_options(fuzz_urdf PRIVATE ${PIVOT_FUZZ_SANITIZERS})
