# The commands as a library (tests call them in-process), and a thin main.
add_library(shape_client_commands command_util.cpp describe_command.cpp evaluate_command.cpp server_commands.cpp fsg_commands.cpp)
target_include_directories(shape_client_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(shape_client_commands PUBLIC shape_retrieval shape_fsg PRIVATE shape_proto nlohmann_json::nlohmann_json)
shape_warnings(shape_client_commands)

add_executable(shape-client main.cpp)
target_link_libraries(shape-client PRIVATE shape_client_commands CLI11::CLI11)
shape_warnings(shape-client)
