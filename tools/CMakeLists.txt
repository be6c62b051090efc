# The flexvo command line. One file per subcommand (cmd_*.cpp); the outputs of `flexvo run`
# (run_outputs.cpp) form a small library of their own so host tests can drive them without a
# device.
find_package(CLI11 REQUIRED)
add_library(flexvo_run_outputs STATIC ${CMAKE_CURRENT_SOURCE_DIR}/run_outputs.cpp)
target_link_libraries(flexvo_run_outputs PUBLIC flexvo
  PRIVATE flexvo_io nlohmann_json::nlohmann_json)
file(GLOB FLEXVO_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM FLEXVO_CLI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/run_outputs.cpp)
add_executable(flexvo_cli ${FLEXVO_CLI_SOURCES})
set_target_properties(flexvo_cli PROPERTIES OUTPUT_NAME flexvo)
target_link_libraries(flexvo_cli PRIVATE flexvo flexvo_io flexvo_synth flexvo_eval
  flexvo_run_outputs CLI11::CLI11 nlohmann_json::nlohmann_json yaml-cpp Threads::Threads)
install(TARGETS flexvo_cli)

install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/plot.py DESTINATION ${CMAKE_INSTALL_DATADIR}/flexvo)
