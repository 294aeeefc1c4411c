add_executable(shape-bench-spectral spectral_bench.cpp)
target_link_libraries(shape-bench-spectral PRIVATE shape_descriptors)
shape_warnings(shape-bench-spectral)
