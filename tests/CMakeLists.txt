find_package(GTest CONFIG REQUIRED)
include(GoogleTest)

# One executable per layer keeps link time low on two cores.
function(shape_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE SHAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  shape_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

shape_test(mesh_test mesh_test.cpp)
target_link_libraries(mesh_test PRIVATE shape_mesh)
shape_test(read_mesh_test read_mesh_test.cpp)
target_link_libraries(read_mesh_test PRIVATE shape_mesh)
# Every committed fuzz finding and hostile input, through the fuzz target's own entry point.
add_executable(replay_mesh_reader fuzz_replay.cpp ${PROJECT_SOURCE_DIR}/fuzz/mesh_reader_fuzz.cpp)
target_link_libraries(replay_mesh_reader PRIVATE shape_mesh)
shape_warnings(replay_mesh_reader)
add_test(NAME FuzzReplay.mesh_reader
         COMMAND replay_mesh_reader ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_regressions/mesh_reader)
add_executable(replay_geodesic fuzz_replay.cpp ${PROJECT_SOURCE_DIR}/fuzz/geodesic_fuzz.cpp)
target_link_libraries(replay_geodesic PRIVATE shape_descriptors)
shape_warnings(replay_geodesic)
add_test(NAME FuzzReplay.geodesic
         COMMAND replay_geodesic ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_regressions/geodesic)
add_executable(replay_request_checks fuzz_replay.cpp ${PROJECT_SOURCE_DIR}/fuzz/request_checks_fuzz.cpp)
target_link_libraries(replay_request_checks PRIVATE shape_service)
shape_warnings(replay_request_checks)
add_test(NAME FuzzReplay.request_checks
         COMMAND replay_request_checks ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_regressions/request_checks)
shape_test(spectral_test spectral_test.cpp)
target_link_libraries(spectral_test PRIVATE shape_descriptors)
shape_test(descriptors_test descriptors_test.cpp)
target_link_libraries(descriptors_test PRIVATE shape_descriptors)
shape_test(describe_test describe_test.cpp)
target_link_libraries(describe_test PRIVATE shape_client_commands)
target_compile_definitions(describe_test PRIVATE SHAPE_CLIENT_BINARY="$<TARGET_FILE:shape-client>")
add_dependencies(describe_test shape-client)
shape_test(retrieval_test retrieval_test.cpp)
target_link_libraries(retrieval_test PRIVATE shape_retrieval)
shape_test(store_test store_test.cpp)
target_link_libraries(store_test PRIVATE shape_store shape_index SQLite::SQLite3)
shape_test(service_test service_test.cpp)
target_link_libraries(service_test PRIVATE shape_proto shape_store shape_mesh shape_retrieval)
target_compile_definitions(service_test PRIVATE
  SHAPE_SERVER_BINARY="$<TARGET_FILE:shape-server>" SHAPE_CLIENT_BINARY="$<TARGET_FILE:shape-client>")
add_dependencies(service_test shape-server shape-client)
# Hostile input, admission control, cancellation and auth through the running server.
shape_test(hostile_test hostile_test.cpp)
target_link_libraries(hostile_test PRIVATE shape_proto shape_store shape_mesh)
target_compile_definitions(hostile_test PRIVATE
  SHAPE_SERVER_BINARY="$<TARGET_FILE:shape-server>" SHAPE_CLIENT_BINARY="$<TARGET_FILE:shape-client>")
add_dependencies(hostile_test shape-server shape-client)
# The client's server commands against a gmock stub (no server).
shape_test(client_test client_test.cpp)
target_link_libraries(client_test PRIVATE shape_client_commands GTest::gmock CLI11::CLI11)
shape_test(fsg_test fsg_test.cpp)
target_link_libraries(fsg_test PRIVATE shape_fsg)
# Ingest, query, delete and train at once on one Collection, in process (scripts/sanitize.sh
# runs it under ThreadSanitizer).
shape_test(collection_test collection_test.cpp)
target_link_libraries(collection_test PRIVATE shape_collection)
shape_test(local_scale_test local_scale_test.cpp)
target_link_libraries(local_scale_test PRIVATE shape_collection SQLite::SQLite3)
shape_test(concurrency_test concurrency_test.cpp)
target_link_libraries(concurrency_test PRIVATE shape_collection)
shape_test(correspondence_test correspondence_test.cpp)
target_link_libraries(correspondence_test PRIVATE shape_correspondence)
add_subdirectory(python)
# The HTTP/JSON surface (shape-server --http) end to end: routes, status mapping, token,
# limits, TLS.
shape_test(http_test http_test.cpp)
target_link_libraries(http_test PRIVATE shape_http shape_proto shape_mesh PkgConfig::HTTPLIB)
target_compile_definitions(http_test PRIVATE
  SHAPE_SERVER_BINARY="$<TARGET_FILE:shape-server>" SHAPE_CLIENT_BINARY="$<TARGET_FILE:shape-client>")
add_dependencies(http_test shape-server shape-client)
# The web page in a real browser: Debian's chromium driven by playwright-core (web/,
# `npm ci --prefix web`) against shape-server --http with SHREC'11. Skipped, with the reason,
# when node, chromium, playwright-core or the data is missing; screenshots go to
# build/tests/browser/.
find_program(SHAPE_NODE node)
if(NOT SHAPE_NODE)
  add_test(NAME Browser.web COMMAND sh -c "echo 'SKIPPED: node is not installed (apt-get install nodejs npm)'; exit 77")
else()
  add_test(NAME Browser.web
           COMMAND ${SHAPE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/browser/web_test.mjs
                   --server $<TARGET_FILE:shape-server> --client $<TARGET_FILE:shape-client>
                   --web ${PROJECT_SOURCE_DIR}/web
                   --data ${PROJECT_SOURCE_DIR}/../shared/data/shrec11-simplified
                   --out ${CMAKE_CURRENT_BINARY_DIR}/browser)
  set_tests_properties(Browser.web PROPERTIES TIMEOUT 900)
endif()
set_tests_properties(Browser.web PROPERTIES SKIP_RETURN_CODE 77)
# Restarts: the index file brought up to date after kill -9 and deletes (restart_worker is
# the process the test kills), and queries served while a vocabulary is retrained.
add_executable(restart_worker restart_worker.cpp)
target_link_libraries(restart_worker PRIVATE shape_collection)
target_include_directories(restart_worker PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(restart_worker PRIVATE SHAPE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
shape_warnings(restart_worker)
shape_test(restart_test restart_test.cpp)
target_link_libraries(restart_test PRIVATE shape_collection)
target_compile_definitions(restart_test PRIVATE
  RESTART_WORKER_BINARY="$<TARGET_FILE:restart_worker>")
add_dependencies(restart_test restart_worker)
# Extraction workers on loopback: a primary with --workers and two --role worker servers.
shape_test(worker_test worker_test.cpp)
target_link_libraries(worker_test PRIVATE shape_service shape_store shape_mesh)
target_compile_definitions(worker_test PRIVATE
  SHAPE_SERVER_BINARY="$<TARGET_FILE:shape-server>" SHAPE_CLIENT_BINARY="$<TARGET_FILE:shape-client>")
add_dependencies(worker_test shape-server shape-client)
# The compose file and Kubernetes manifests against shape-server's own flags (PyYAML).
add_test(NAME Deploy.manifests
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/deploy_manifest_test.py
                 $<TARGET_FILE:shape-server> ${PROJECT_SOURCE_DIR})
