add_executable(shape-bench-spectral spectral_bench.cpp)
target_link_libraries(shape-bench-spectral PRIVATE shape_descriptors)
shape_warnings(shape-bench-spectral)

add_executable(shape-bench-service service_bench.cpp)
target_link_libraries(shape-bench-service PRIVATE shape_service)
shape_warnings(shape-bench-service)

add_executable(shape-bench-fsg fsg_bench.cpp)
target_link_libraries(shape-bench-fsg PRIVATE shape_fsg OpenMP::OpenMP_CXX)
shape_warnings(shape-bench-fsg)

add_executable(shape-bench-corr corr_bench.cpp)
target_link_libraries(shape-bench-corr PRIVATE shape_correspondence OpenMP::OpenMP_CXX)
shape_warnings(shape-bench-corr)
