cmake_minimum_required(VERSION 3.25)
project(hmdsim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HMDSIM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HMDSIM_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(HMDSIM_BUILD_PYTHON "Build the Python module (pybind11)" ON)
# The libFuzzer targets (fuzz/, docs/reliability.md): a separate build with clang, every library
# instrumented with ASan + UBSan and coverage; scripts/fuzz.sh configures it.
option(HMDSIM_BUILD_FUZZ "Build the libFuzzer targets (clang only; instruments every library)" OFF)
if(HMDSIM_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HMDSIM_BUILD_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fsanitize=fuzzer-no-link
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
# The libraries go into the Python module (a shared object) as well as the executables.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(TBB REQUIRED)
find_package(OpenImageIO REQUIRED)
find_package(TinyGLTF REQUIRED)

# Warnings are errors on project code only (third-party headers are SYSTEM includes).
# -Wno-restrict: GCC 12 reports false -Wrestrict overlaps in libstdc++'s std::string operator+ at -O3
# (GCC bug 105329).
add_library(hmd_warnings INTERFACE)
target_compile_options(hmd_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                              -Wno-sign-conversion)
# The warning set is held at zero with GCC 12, Debian's compiler; clang (the fuzz build) reports but
# does not stop on its own extra warnings.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(hmd_warnings INTERFACE -Wno-restrict -Werror)
endif()

add_subdirectory(core)
add_subdirectory(gaze_lut)
add_subdirectory(optics)
add_subdirectory(sim)
add_subdirectory(tracking)
add_subdirectory(calib)
add_subdirectory(workflow)
add_subdirectory(apps)
if(HMDSIM_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(HMDSIM_BUILD_PYTHON)
  add_subdirectory(python)
endif()

if(HMDSIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(HMDSIM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
