cmake_minimum_required(VERSION 3.22)
project(shape_retrieval VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the numeric core is unusably slow without optimisation.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

option(SHAPE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SHAPE_BUILD_BENCHMARKS "Build the benchmark commands" ON)

find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(Spectra 1.0 REQUIRED CONFIG)
find_package(OpenMesh REQUIRED CONFIG)
find_package(OpenMP REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)         # core/store only
find_package(flann CONFIG REQUIRED)     # core/index only
# The service layers only (core/ never includes gRPC or protobuf headers).
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)

# Warnings per target, never global.
function(shape_warnings target)
  # -Wuse-after-free: a g++ 12 false positive inside Eigen's aligned_free.
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-use-after-free)
endfunction()

add_subdirectory(core)
add_subdirectory(proto)
add_subdirectory(server)
add_subdirectory(client)
if(SHAPE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(SHAPE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
