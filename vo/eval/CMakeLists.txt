# flexvo_eval: evaluation against ground truth (trajectory alignment, ATE, RPE, KITTI segment
# errors, drift, loop gap, rig parameter error; depth accuracy, coverage and recall). Behind
# `flexvo eval`; not part of the embeddable library `flexvo`.
file(GLOB FLEXVO_EVAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_EVAL_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
add_library(flexvo_eval ${FLEXVO_EVAL_SOURCES})
target_link_libraries(flexvo_eval PUBLIC flexvo_io PRIVATE nlohmann_json::nlohmann_json)
set_target_properties(flexvo_eval PROPERTIES EXPORT_NAME eval)
install(TARGETS flexvo_eval EXPORT flexvoTargets)
install(FILES ${FLEXVO_EVAL_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/vo/eval)
