# flexvo_error: header-only, the one error type (error.h) and safe quoting of file contents in
# messages (excerpt.h). Used by runtime and by rigs, which knows nothing of Vulkan and so does
# not link flexvo_runtime.
set(FLEXVO_ERROR_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/error.h ${CMAKE_CURRENT_SOURCE_DIR}/excerpt.h)
add_library(flexvo_error INTERFACE)
target_include_directories(flexvo_error INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexvo>)
set_target_properties(flexvo_error PROPERTIES EXPORT_NAME error)
install(TARGETS flexvo_error EXPORT flexvoTargets)
install(FILES ${FLEXVO_ERROR_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/runtime)

# flexvo_runtime: the thin Vulkan compute layer (no Eigen, no OpenCV, no VO).
file(GLOB FLEXVO_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_RUNTIME_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
list(REMOVE_ITEM FLEXVO_RUNTIME_HEADERS ${FLEXVO_ERROR_HEADERS})
add_library(flexvo_runtime ${FLEXVO_RUNTIME_SOURCES} $<TARGET_OBJECTS:flexvo_shaders>)
target_include_directories(flexvo_runtime PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/shaders/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexvo>)
target_link_libraries(flexvo_runtime PUBLIC flexvo_error Vulkan::Vulkan)
add_dependencies(flexvo_runtime flexvo_shaders)
set_target_properties(flexvo_runtime PROPERTIES EXPORT_NAME runtime)
install(TARGETS flexvo_runtime EXPORT flexvoTargets)
install(FILES ${FLEXVO_RUNTIME_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/runtime)
# Layout headers shared by GLSL and C++ (layouts.h, track_layouts.h, depth_layouts.h, ...).
file(GLOB FLEXVO_LAYOUT_HEADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/shaders/include/*.h)
install(FILES ${FLEXVO_LAYOUT_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo)
