# flexvo: the embeddable library, the algorithm (frames, pyramids, tracker, depth mapper,
# keyframes, odometry). Beside it, each its own target: vo/io/ (flexvo_io: datasets, trajectory
# and PFM files), vo/synth/ (flexvo_synth: the synthetic renderer), vo/eval/ (flexvo_eval).
configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/vo/version.h @ONLY)
file(GLOB FLEXVO_VO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_VO_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
add_library(flexvo ${FLEXVO_VO_SOURCES})
target_include_directories(flexvo PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexvo>)
target_include_directories(flexvo PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(flexvo PUBLIC flexvo_runtime flexvo_rigs Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json Threads::Threads)
set_target_properties(flexvo PROPERTIES EXPORT_NAME flexvo)
install(TARGETS flexvo EXPORT flexvoTargets)
install(FILES ${FLEXVO_VO_HEADERS} ${CMAKE_CURRENT_BINARY_DIR}/generated/vo/version.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/vo)

add_subdirectory(io)
add_subdirectory(synth)
add_subdirectory(eval)
