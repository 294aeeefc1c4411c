cmake_minimum_required(VERSION 3.22)
project(shape_retrieval VERSION 0.1.0 LANGUAGES CXX)

# Release by default: the numeric core is unusably slow without optimisation.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# The numeric core (Gram-Schmidt sweeps, the block triangular solves, Eigen's kernels) is
# 1.3-1.5x faster with the machine's vector units (AVX2/AVX-512 instead of SSE2).
# "native" suits a build that runs where it is compiled (the README, CI); a portable image
# sets e.g. -DSHAPE_ARCH=x86-64-v3 (AVX2, any x86 server since ~2015); empty = the
# compiler's default.
set(SHAPE_ARCH "native" CACHE STRING "CPU for -march= (native, x86-64-v3, ..., or empty)")
if(SHAPE_ARCH)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag("-march=${SHAPE_ARCH}" SHAPE_MARCH_WORKS)
  if(SHAPE_MARCH_WORKS)
    add_compile_options(-march=${SHAPE_ARCH})
  else()
    message(WARNING "-march=${SHAPE_ARCH} is not accepted by the compiler; building without it")
  endif()
endif()

# Sanitizer builds (scripts/sanitize.sh): -DSHAPE_SANITIZE=address,undefined or thread.
# A sanitizer needs the whole program instrumented and its runtime linked into every
# executable, so this is the one flag set that goes on every target (compile and link).
# UBSan findings abort instead of printing and carrying on, so that they fail a test.
set(SHAPE_SANITIZE "" CACHE STRING "Sanitizers for -fsanitize= (address,undefined; thread; empty = none)")
if(SHAPE_SANITIZE)
  set(shape_sanitize_flags -fsanitize=${SHAPE_SANITIZE} -fno-omit-frame-pointer)
  if(SHAPE_SANITIZE MATCHES "undefined")
    list(APPEND shape_sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${shape_sanitize_flags})
  add_link_options(${shape_sanitize_flags})
endif()

# Eigen never threads on its own: with FMA its kernels round differently depending on how
# a product is split between threads, and a shape must get the same numbers whether it is
# computed alone (a server request) or next to others (a data-set evaluation). The
# parallel loops are the project's own, with splits that do not depend on the thread count.
add_compile_definitions(EIGEN_DONT_PARALLELIZE)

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
  # -Wmaybe-uninitialized: g++ 12 flags its own AVX-512 intrinsics (_mm512_undefined_pd,
  # GCC bug 105593) once Eigen uses them under -march=native; fixed in g++ 13.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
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
if(SHAPE_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
