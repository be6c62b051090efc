# flexvo_io: dataset readers (KITTI, EuRoC, the synthetic layout, Middlebury, video files) behind one
# interface, trajectory files (KITTI, TUM, EuRoC) and PFM images. Readers produce the pipeline's
# input type (FrameBundle, vo/frame.h), so this target sits on top of `flexvo`, not inside it.
file(GLOB FLEXVO_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_IO_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
list(FILTER FLEXVO_IO_HEADERS EXCLUDE REGEX "_internal\\.h$")  # shared by the readers only
add_library(flexvo_io ${FLEXVO_IO_SOURCES})
target_link_libraries(flexvo_io PUBLIC flexvo PRIVATE yaml-cpp)
if(FLEXVO_HAVE_VIDEOIO)  # without it, open_video refuses with a message (dataset_video.cpp)
  target_link_libraries(flexvo_io PRIVATE opencv_videoio)
  target_compile_definitions(flexvo_io PRIVATE FLEXVO_HAVE_VIDEOIO)
endif()
set_target_properties(flexvo_io PROPERTIES EXPORT_NAME io)
install(TARGETS flexvo_io EXPORT flexvoTargets)
install(FILES ${FLEXVO_IO_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/vo/io)
