# The contract: generated message and service code in one library, kept out of core/.

add_library(shape_proto shape_retrieval.proto)
target_link_libraries(shape_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(shape_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET shape_proto LANGUAGE cpp)
protobuf_generate(TARGET shape_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
