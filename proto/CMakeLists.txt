# The contract: generated message and service code in one library, kept out of core/.

add_library(shape_proto shape_retrieval.proto)
target_link_libraries(shape_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(shape_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET shape_proto LANGUAGE cpp)
# The service code, plus a gmock stub of the client interface
# (shape_retrieval_mock.grpc.pb.h: only tests include it, and link GTest::gmock).
# CMake 3.25's protobuf_generate passes no plugin options, hence the command of its own.
set(shape_grpc_outputs
  ${CMAKE_CURRENT_BINARY_DIR}/shape_retrieval.grpc.pb.h
  ${CMAKE_CURRENT_BINARY_DIR}/shape_retrieval.grpc.pb.cc
  ${CMAKE_CURRENT_BINARY_DIR}/shape_retrieval_mock.grpc.pb.h)
add_custom_command(
  OUTPUT ${shape_grpc_outputs}
  COMMAND protobuf::protoc
  ARGS --grpc_out=generate_mock_code=true:${CMAKE_CURRENT_BINARY_DIR}
       --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
       -I ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/shape_retrieval.proto
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shape_retrieval.proto protobuf::protoc
  COMMENT "Running the gRPC C++ plugin (with mock stubs) on shape_retrieval.proto"
  VERBATIM)
target_sources(shape_proto PRIVATE ${shape_grpc_outputs})
