# flexvo_io: dataset readers (KITTI, EuRoC, the synthetic layout, Middlebury, video files, ROS
# bags) behind one interface, trajectory files (KITTI, TUM, EuRoC) and PFM images. Readers produce
# the pipeline's input type (FrameBundle, vo/frame.h), so this target sits on top of `flexvo`.
file(GLOB FLEXVO_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_IO_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
list(FILTER FLEXVO_IO_HEADERS EXCLUDE REGEX "_internal\\.h$")  # shared by the readers only
list(REMOVE_ITEM FLEXVO_IO_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/rosbag_file.cpp)
add_library(flexvo_io ${FLEXVO_IO_SOURCES})
target_link_libraries(flexvo_io PUBLIC flexvo PRIVATE yaml-cpp)
if(FLEXVO_HAVE_VIDEOIO)  # without it, open_video refuses with a message (dataset_video.cpp)
  target_link_libraries(flexvo_io PRIVATE opencv_videoio)
  target_compile_definitions(flexvo_io PRIVATE FLEXVO_HAVE_VIDEOIO)
endif()
# ROS bags: the one file that includes ROS headers (rosbag_file.cpp) is built as C++17, since
# the generated message headers use std::allocator<void>::rebind, gone in C++20; its objects go
# into flexvo_io. The libraries are linked by path, so the installed package needs no ROS
# CMake files (flexvoConfig.cmake only checks that they are still there).
if(FLEXVO_HAVE_ROSBAG)
  add_library(flexvo_io_rosbag OBJECT rosbag_file.cpp)
  set_target_properties(flexvo_io_rosbag PROPERTIES CXX_STANDARD 17 POSITION_INDEPENDENT_CODE ON)
  target_include_directories(flexvo_io_rosbag PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(flexvo_io_rosbag SYSTEM PRIVATE ${FLEXVO_ROSBAG_INCLUDE_DIR}
    ${FLEXVO_SENSOR_MSGS_INCLUDE_DIR} ${FLEXVO_ROSBAG_INCLUDE_DIRS})
  target_sources(flexvo_io PRIVATE $<TARGET_OBJECTS:flexvo_io_rosbag>)
  target_link_libraries(flexvo_io PRIVATE ${FLEXVO_ROSBAG_LIBRARIES})
  target_compile_definitions(flexvo_io PRIVATE FLEXVO_HAVE_ROSBAG)
endif()
set_target_properties(flexvo_io PROPERTIES EXPORT_NAME io)
install(TARGETS flexvo_io EXPORT flexvoTargets)
install(FILES ${FLEXVO_IO_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/flexvo/vo/io)
