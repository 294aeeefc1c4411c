# libFuzzer targets, built only with -DSHAPE_BUILD_FUZZERS=ON and clang, in a build folder of
# their own (scripts/fuzz.sh makes build-fuzz):
#   CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -DSHAPE_BUILD_FUZZERS=ON \
#     -DSHAPE_BUILD_TESTS=OFF -DSHAPE_BUILD_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHAPE_ARCH=
# Conventions scripts/fuzz.sh relies on: a target is an executable fuzz_<name> made with
# shape_fuzzer(); its seed generator, if any, is seed_fuzz_<name> FOLDER; its dictionary, if
# any, is fuzz/fuzz_<name>.dict; its committed findings are tests/fuzz_regressions/<name>/
# (replayed by ctest in the normal build). Target `fuzzers` builds them all.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SHAPE_BUILD_FUZZERS needs clang for libFuzzer: CC=clang-14 CXX=clang++-14")
endif()

# UBSan aborts on its first report (-fno-sanitize-recover), so libFuzzer records it.
set(SHAPE_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)

# shape_warnings() holds g++-only switches; clang need not list them.
set(SHAPE_FUZZ_QUIET -Wno-unknown-warning-option)

# shape_fuzz_instrument(lib...): compiles the libraries a target exercises with libFuzzer's
# coverage and the sanitizers; whatever links them (in this build folder) gets the runtimes.
function(shape_fuzz_instrument)
  foreach(lib ${ARGN})
    target_compile_options(${lib} PRIVATE ${SHAPE_FUZZ_SANITIZERS} -fsanitize=fuzzer-no-link
                           ${SHAPE_FUZZ_QUIET})
    target_link_options(${lib} INTERFACE -fsanitize=address,undefined)
  endforeach()
endfunction()

add_custom_target(fuzzers)

# shape_fuzzer(name SOURCES file... LIBS lib...): the libFuzzer executable fuzz_<name>.
function(shape_fuzzer name)
  cmake_parse_arguments(FUZZ "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(fuzz_${name} ${FUZZ_SOURCES})
  target_link_libraries(fuzz_${name} PRIVATE ${FUZZ_LIBS})
  target_compile_options(fuzz_${name} PRIVATE ${SHAPE_FUZZ_SANITIZERS} -fsanitize=fuzzer
                         ${SHAPE_FUZZ_QUIET})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  shape_warnings(fuzz_${name})
  add_dependencies(fuzzers fuzz_${name})
endfunction()

# shape_fuzz_seeds(name SOURCES file...): the seed generator seed_fuzz_<name> (not instrumented).
function(shape_fuzz_seeds name)
  cmake_parse_arguments(SEEDS "" "" "SOURCES" ${ARGN})
  add_executable(seed_fuzz_${name} ${SEEDS_SOURCES})
  shape_warnings(seed_fuzz_${name})
  target_compile_options(seed_fuzz_${name} PRIVATE ${SHAPE_FUZZ_QUIET})
  add_dependencies(fuzzers seed_fuzz_${name})
endfunction()

shape_fuzz_instrument(shape_util shape_mesh shape_spectral shape_descriptors)

# The mesh reader on any bytes, then repair on what it reads.
shape_fuzzer(mesh_reader SOURCES mesh_reader_fuzz.cpp LIBS shape_mesh)
shape_fuzz_seeds(mesh_reader SOURCES mesh_reader_seeds.cpp)

# The decoding and checks of every heavy request (server/request_checks.cpp, compiled into
# the target), then the reader and repair on a mesh that passes them.
shape_fuzzer(request_checks
  SOURCES request_checks_fuzz.cpp ${PROJECT_SOURCE_DIR}/server/request_checks.cpp
  LIBS shape_proto shape_fsg shape_mesh)
target_include_directories(fuzz_request_checks PRIVATE ${PROJECT_SOURCE_DIR}/server)
shape_fuzz_seeds(request_checks SOURCES request_checks_seeds.cpp)
target_link_libraries(seed_fuzz_request_checks PRIVATE shape_proto)

# The geodesic channel's kernel (core/descriptors/geodesic_spectrum.cpp) on any mesh that reads
# and prepares as an ingest's, at face budgets from 4 to 259.
shape_fuzzer(geodesic SOURCES geodesic_fuzz.cpp LIBS shape_descriptors)
shape_fuzz_seeds(geodesic SOURCES geodesic_seeds.cpp)
