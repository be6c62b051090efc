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

# The viewer (tools/view/): an HTTP server (cpp-httplib) for the page in tools/view/page/, which
# is embedded at build time together with Debian's three.js (cmake/FlexvoEmbed.cmake).
if(FLEXVO_HAVE_VIEWER)
  set(flexvo_view_assets
    page_html=${CMAKE_CURRENT_SOURCE_DIR}/view/page/index.html
    viewer_js=${CMAKE_CURRENT_SOURCE_DIR}/view/page/viewer.js
    three_js=${FLEXVO_THREE_JS}
    orbit_controls_js=${FLEXVO_ORBIT_CONTROLS_JS})
  set(flexvo_view_asset_files)
  foreach(item IN LISTS flexvo_view_assets)
    string(REGEX REPLACE "^[^=]*=" "" f "${item}")
    list(APPEND flexvo_view_asset_files ${f})
  endforeach()
  set(flexvo_view_assets_cpp ${CMAKE_CURRENT_BINARY_DIR}/view_assets.cpp)
  string(REPLACE ";" "\\;" flexvo_view_assets_arg "${flexvo_view_assets}")
  add_custom_command(OUTPUT ${flexvo_view_assets_cpp}
    COMMAND ${CMAKE_COMMAND} "-DFILES=${flexvo_view_assets_arg}" -DOUT=${flexvo_view_assets_cpp}
      -P ${PROJECT_SOURCE_DIR}/cmake/FlexvoEmbed.cmake
    DEPENDS ${flexvo_view_asset_files} ${PROJECT_SOURCE_DIR}/cmake/FlexvoEmbed.cmake
    COMMENT "Embedding the viewer page and three.js")
  add_library(flexvo_view STATIC ${CMAKE_CURRENT_SOURCE_DIR}/view/run_view.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/view/view_server.cpp ${CMAKE_CURRENT_SOURCE_DIR}/view/page.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/view/live_view.cpp
    ${flexvo_view_assets_cpp})
  target_include_directories(flexvo_view PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(flexvo_view PUBLIC flexvo flexvo_io nlohmann_json::nlohmann_json
    PRIVATE PkgConfig::FLEXVO_HTTPLIB Threads::Threads)
  target_link_libraries(flexvo_cli PRIVATE flexvo_view)
  target_compile_definitions(flexvo_cli PRIVATE FLEXVO_HAVE_VIEWER)
endif()
