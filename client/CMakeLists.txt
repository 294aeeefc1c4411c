# The commands as a library (tests call them in-process, over a fake stub for the server's),
# and a thin main that opens the channel.
add_library(shape_client_commands
  command_util.cpp
  connection.cpp
  describe_command.cpp
  evaluate_command.cpp
  evaluate_server.cpp
  ingest_command.cpp
  records_commands.cpp
  svg_plot.cpp
  train_commands.cpp
  fsg_commands.cpp
  correspondence_commands.cpp)
target_include_directories(shape_client_commands PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(shape_client_commands
  PUBLIC shape_retrieval shape_fsg shape_correspondence shape_proto nlohmann_json::nlohmann_json
  PRIVATE CLI11::CLI11)
shape_warnings(shape_client_commands)

add_executable(shape-client main.cpp)
target_link_libraries(shape-client PRIVATE shape_client_commands CLI11::CLI11)
shape_warnings(shape-client)
add_subdirectory(python)
