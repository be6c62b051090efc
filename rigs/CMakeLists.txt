# flexvo_rigs: cameras, rig calibration, rig models, calibration loaders (no Vulkan: it links
# flexvo_error for the error type, not flexvo_runtime).
file(GLOB FLEXVO_RIGS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_RIGS_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
list(FILTER FLEXVO_RIGS_HEADERS EXCLUDE REGEX "_internal\\.h$")  # shared by the loaders only
add_library(flexvo_rigs ${FLEXVO_RIGS_SOURCES})
target_include_directories(flexvo_rigs PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexvo>)
# OpenCV is public: rigs/camera.h hands out cv::Mat (Undistorter).
target_link_libraries(flexvo_rigs PUBLIC flexvo_error Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE flexvo_image yaml-cpp)
target_include_directories(flexvo_rigs PRIVATE ${OpenCV_INCLUDE_DIRS})
set_target_properties(flexvo_rigs PROPERTIES EXPORT_NAME rigs)
install(TARGETS flexvo_rigs EXPORT flexvoTargets)
install(FILES ${FLEXVO_RIGS_HEADERS}
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/rigs)
