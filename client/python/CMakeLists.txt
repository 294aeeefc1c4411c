# The Python client package (shape_retrieval). Its sources are copied into the build tree
# with the gRPC stubs generated from proto/ beside them (by shape_retrieval/build.py, the
# script a user without CMake runs), so that PYTHONPATH=<build>/client/python imports it.
# Nothing generated is written to the source tree.
#
# Debian's python3-grpcio and python3-protobuf install for /usr/bin/python3, so that is the
# interpreter unless -DPython3_EXECUTABLE=... says otherwise.
if(EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the Python client")
endif()
find_package(Python3 COMPONENTS Interpreter)
find_program(SHAPE_GRPC_PYTHON_PLUGIN grpc_python_plugin)

set(out ${CMAKE_CURRENT_BINARY_DIR})
# Why the Python client cannot be built or tested here ("" = it can): tests/python reads it.
set(missing "")
if(NOT Python3_Interpreter_FOUND)
  set(missing "no Python 3 interpreter")
elseif(NOT SHAPE_GRPC_PYTHON_PLUGIN)
  set(missing "grpc_python_plugin not found (apt-get install protobuf-compiler-grpc)")
else()
  # Code from Debian 12's protoc (3.21) needs the protobuf runtime's builder (>= 3.20).
  foreach(module grpc "google.protobuf.internal.builder" pytest numpy)
    execute_process(COMMAND ${Python3_EXECUTABLE} -c "import ${module}"
                    RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
    if(NOT rc EQUAL 0)
      list(APPEND missing ${module})
    endif()
  endforeach()
  if(missing)
    list(JOIN missing ", " missing)
    string(CONCAT missing "${Python3_EXECUTABLE} cannot import ${missing} (apt-get install "
                          "python3-grpcio python3-protobuf python3-pytest python3-numpy)")
  endif()
endif()
set(SHAPE_PYTHON_CLIENT_MISSING "${missing}" CACHE INTERNAL "")
set(SHAPE_PYTHON_CLIENT_DIR "${out}" CACHE INTERNAL "")
set(SHAPE_PYTHON_EXECUTABLE "${Python3_EXECUTABLE}" CACHE INTERNAL "")
if(missing)
  message(STATUS "Python client: not tested (${missing})")
endif()

if(Python3_Interpreter_FOUND AND SHAPE_GRPC_PYTHON_PLUGIN)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shape_retrieval/*.py)
  set(outputs)
  foreach(src ${sources})
    get_filename_component(name ${src} NAME)
    add_custom_command(OUTPUT ${out}/shape_retrieval/${name}
                       COMMAND ${CMAKE_COMMAND} -E copy_if_different ${src}
                               ${out}/shape_retrieval/${name}
                       DEPENDS ${src} VERBATIM)
    list(APPEND outputs ${out}/shape_retrieval/${name})
  endforeach()
  set(generated ${out}/shape_retrieval/_generated)
  add_custom_command(
    OUTPUT ${generated}/__init__.py ${generated}/shape_retrieval_pb2.py
           ${generated}/shape_retrieval_pb2.pyi ${generated}/shape_retrieval_pb2_grpc.py
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/shape_retrieval/build.py
            --out ${generated} --proto-dir ${PROJECT_SOURCE_DIR}/proto
            --protoc $<TARGET_FILE:protobuf::protoc> --plugin ${SHAPE_GRPC_PYTHON_PLUGIN}
    DEPENDS ${PROJECT_SOURCE_DIR}/proto/shape_retrieval.proto
            ${CMAKE_CURRENT_SOURCE_DIR}/shape_retrieval/build.py
    COMMENT "Generating the Python gRPC stubs of shape_retrieval.proto"
    VERBATIM)
  list(APPEND outputs ${generated}/shape_retrieval_pb2_grpc.py)
  add_custom_target(shape_python ALL DEPENDS ${outputs})
endif()
