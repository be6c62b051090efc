# The flexvo command line. One file per subcommand (cmd_*.cpp).
find_package(CLI11 REQUIRED)
file(GLOB FLEXVO_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(flexvo_cli ${FLEXVO_CLI_SOURCES})
set_target_properties(flexvo_cli PROPERTIES OUTPUT_NAME flexvo)
target_link_libraries(flexvo_cli PRIVATE flexvo CLI11::CLI11 nlohmann_json::nlohmann_json
  yaml-cpp Threads::Threads)
install(TARGETS flexvo_cli)

install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/plot.py DESTINATION ${CMAKE_INSTALL_DATADIR}/flexvo)
