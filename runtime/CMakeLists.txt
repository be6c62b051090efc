# flexvo_runtime: the thin Vulkan compute layer (no Eigen, no OpenCV, no VO).
file(GLOB FLEXVO_RUNTIME_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_RUNTIME_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
add_library(flexvo_runtime ${FLEXVO_RUNTIME_SOURCES} $<TARGET_OBJECTS:flexvo_shaders>)
target_include_directories(flexvo_runtime PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/shaders/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexvo>)
target_link_libraries(flexvo_runtime PUBLIC Vulkan::Vulkan)
add_dependencies(flexvo_runtime flexvo_shaders)
set_target_properties(flexvo_runtime PROPERTIES EXPORT_NAME runtime)
install(TARGETS flexvo_runtime EXPORT flexvoTargets)
install(FILES ${FLEXVO_RUNTIME_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/runtime)
# Layout headers shared by GLSL and C++ (layouts.h, track_layouts.h, depth_layouts.h, ...).
file(GLOB FLEXVO_LAYOUT_HEADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/shaders/include/*.h)
install(FILES ${FLEXVO_LAYOUT_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo)
