# The Python client's tests (pytest) against a real shape-server of this build tree. Without
# python3-grpcio, python3-protobuf, python3-pytest or python3-numpy the test is reported as
# skipped, with the reason, instead of passing.
if(SHAPE_PYTHON_CLIENT_MISSING)
  add_test(NAME Python.client
           COMMAND sh -c "echo \"SKIPPED: the Python client is not tested: $1\"; exit 77"
                   sh "${SHAPE_PYTHON_CLIENT_MISSING}")
  set_tests_properties(Python.client PROPERTIES SKIP_RETURN_CODE 77)
else()
  # -p no:cacheprovider and PYTHONDONTWRITEBYTECODE keep the source tree clean.
  add_test(NAME Python.client
           COMMAND ${SHAPE_PYTHON_EXECUTABLE} -m pytest -q -rs -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR})
  set(environment
    PYTHONPATH=${SHAPE_PYTHON_CLIENT_DIR}
    PYTHONDONTWRITEBYTECODE=1
    SHAPE_SERVER_BINARY=$<TARGET_FILE:shape-server>
    SHAPE_SOURCE_DIR=${PROJECT_SOURCE_DIR})
  set_tests_properties(Python.client PROPERTIES TIMEOUT 600 ENVIRONMENT "${environment}")
endif()
