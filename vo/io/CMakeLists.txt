# flexvo_io: dataset readers (KITTI, EuRoC, the synthetic layout, Middlebury, video files, ROS
# bags) behind one interface, trajectory files (KITTI, TUM, EuRoC) and PFM images. Readers produce
# the pipeline's input type (FrameBundle, vo/frame.h), so this target sits on top of `flexvo`.
file(GLOB FLEXVO_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB FLEXVO_IO_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
list(FILTER FLEXVO_IO_HEADERS EXCLUDE REGEX "_internal\\.h$")  # shared by the readers only
list(REMOVE_ITEM FLEXVO_IO_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/rosbag_file.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/image_file.cpp ${CMAKE_CURRENT_SOURCE_DIR}/capture_module.cpp)
# flexvo_image: the image files (PNG, JPEG, PGM/PPM) of the readers, the calibration loaders
# (flexvo_rigs) and the run's outputs, on libpng and libjpeg-turbo rather than OpenCV imgcodecs.
add_library(flexvo_image image_file.cpp)
target_include_directories(flexvo_image PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/flexvo>)
target_include_directories(flexvo_image PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(flexvo_image PUBLIC flexvo_error opencv_core PRIVATE opencv_imgproc PNG::PNG
  JPEG::JPEG)
set_target_properties(flexvo_image PROPERTIES EXPORT_NAME image)
install(TARGETS flexvo_image EXPORT flexvoTargets)
add_library(flexvo_io ${FLEXVO_IO_SOURCES})
target_link_libraries(flexvo_io PUBLIC flexvo flexvo_image PRIVATE yaml-cpp)
# Video files and cameras: OpenCV's videoio in a module of its own (capture_internal.h), loaded
# when a video or camera is opened. Without videoio, open_video and open_cameras refuse with a
# message.
if(FLEXVO_HAVE_VIDEOIO)
  add_library(flexvo_capture MODULE capture_module.cpp)
  target_include_directories(flexvo_capture PRIVATE ${PROJECT_SOURCE_DIR} ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(flexvo_capture PRIVATE opencv_videoio opencv_core)
  set(flexvo_capture_file libflexvo_capture.so)
  set_target_properties(flexvo_capture PROPERTIES PREFIX "" OUTPUT_NAME libflexvo_capture
    SUFFIX .so LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib/flexvo
    CXX_VISIBILITY_PRESET hidden)
  install(TARGETS flexvo_capture LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/flexvo)
  file(RELATIVE_PATH flexvo_capture_from_bindir ${CMAKE_INSTALL_FULL_BINDIR}
    ${CMAKE_INSTALL_FULL_LIBDIR}/flexvo/${flexvo_capture_file})
  target_compile_definitions(flexvo_io PRIVATE FLEXVO_HAVE_VIDEOIO
    FLEXVO_CAPTURE_MODULE_BUILD="${PROJECT_BINARY_DIR}/lib/flexvo/${flexvo_capture_file}"
    FLEXVO_CAPTURE_MODULE_INSTALL="${CMAKE_INSTALL_FULL_LIBDIR}/flexvo/${flexvo_capture_file}"
    FLEXVO_CAPTURE_MODULE_FROM_BINDIR="${flexvo_capture_from_bindir}")
  target_link_libraries(flexvo_io PRIVATE ${CMAKE_DL_LIBS})
  add_dependencies(flexvo_io flexvo_capture)  # whatever links flexvo_io has the module built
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
