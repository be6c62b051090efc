# flexvo_synth: the synthetic renderer behind `flexvo synth` (scenes, motion and flex, ray
# casting, the layout of SYNTH_LAYOUT.md). Not part of the embeddable library `flexvo`.
file(GLOB FLEXVO_SYNTH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_SYNTH_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
add_library(flexvo_synth ${FLEXVO_SYNTH_SOURCES})
target_link_libraries(flexvo_synth PUBLIC flexvo_rigs PRIVATE flexvo_io yaml-cpp Threads::Threads)
set_target_properties(flexvo_synth PROPERTIES EXPORT_NAME synth)
install(TARGETS flexvo_synth EXPORT flexvoTargets)
install(FILES ${FLEXVO_SYNTH_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/vo/synth)
