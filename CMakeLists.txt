# flexvo: direct visual odometry for flexible multi-camera rigs (Vulkan compute).
cmake_minimum_required(VERSION 3.25)
project(flexvo VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(FLEXVO_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FLEXVO_BUILD_TOOLS "Build the flexvo command line" ON)
option(FLEXVO_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FLEXVO_WERROR "Treat warnings as errors" OFF)
option(FLEXVO_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; implies ASan + UBSan)" OFF)

add_compile_options(-Wall -Wextra)
if(FLEXVO_WERROR)
  add_compile_options(-Werror)
endif()
if(FLEXVO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # GCC 12's flow analysis under ASan reports std::regex/std::function internals as "maybe
  # uninitialized" (false positives in libstdc++ headers); the Release build keeps the warning.
  add_compile_options(-Wno-maybe-uninitialized)
endif()

if(FLEXVO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FLEXVO_FUZZ needs clang (configure with CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Vulkan REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# No imgcodecs (or videoio) in OpenCV_LIBS: on Debian they load about 240 shared libraries, 58 MiB
# of every process's resident memory. Image files go through libpng and libjpeg-turbo
# (vo/io/image_file.h), video through a module loaded when it is used (vo/io/CMakeLists.txt);
# the tests link imgcodecs themselves.
find_package(OpenCV REQUIRED COMPONENTS core imgproc features2d calib3d)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
# Video files (`flexvo run --video`, vo/io/dataset_video.cpp) need OpenCV's videoio module; where
# it is missing flexvo builds without video input and says so when --video is given. Only flexvo_io
# links it, so OpenCV_LIBS (what every other target links) stays as it was.
option(FLEXVO_VIDEO "Read video files through OpenCV videoio when it is installed" ON)
set(FLEXVO_HAVE_VIDEOIO OFF)
if(FLEXVO_VIDEO)
  set(flexvo_opencv_libs ${OpenCV_LIBS})
  find_package(OpenCV QUIET OPTIONAL_COMPONENTS videoio)
  set(OpenCV_LIBS ${flexvo_opencv_libs})
  if(OpenCV_videoio_FOUND AND TARGET opencv_videoio)
    set(FLEXVO_HAVE_VIDEOIO ON)
  endif()
endif()
if(NOT FLEXVO_HAVE_VIDEOIO)
  message(STATUS "flexvo: building without video input (OpenCV videoio not found, or FLEXVO_VIDEO=OFF)")
endif()
# ROS 1 bags (`flexvo run BAG.bag --topics ...`, vo/io/dataset_rosbag.cpp) need Debian's
# librosbag-storage-dev and libsensor-msgs-dev (the C++ storage API, no ROS installation); where
# they are missing flexvo builds without bag input and says so when a bag is given. Debian's
# pluginlib (which rosbag/bag.h includes) keeps its headers one folder deeper, as ROS 2 does, and
# ships no usable pkg-config file, so the pieces are found one by one. Only flexvo_io links them.
option(FLEXVO_ROSBAG "Read ROS 1 bags through librosbag_storage when it is installed" ON)
set(FLEXVO_HAVE_ROSBAG OFF)
if(FLEXVO_ROSBAG)
  find_path(FLEXVO_ROSBAG_INCLUDE_DIR rosbag/bag.h)
  find_path(FLEXVO_SENSOR_MSGS_INCLUDE_DIR sensor_msgs/Image.h)
  set(FLEXVO_ROSBAG_INCLUDE_DIRS)
  foreach(sub pluginlib class_loader rcpputils rcutils ament_index_cpp)
    if(EXISTS ${FLEXVO_ROSBAG_INCLUDE_DIR}/${sub}/${sub})
      list(APPEND FLEXVO_ROSBAG_INCLUDE_DIRS ${FLEXVO_ROSBAG_INCLUDE_DIR}/${sub})
    endif()
  endforeach()
  set(FLEXVO_ROSBAG_LIBRARIES)
  set(flexvo_rosbag_found ON)
  foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge)
    find_library(FLEXVO_ROSBAG_LIB_${lib} ${lib})
    if(FLEXVO_ROSBAG_LIB_${lib})
      list(APPEND FLEXVO_ROSBAG_LIBRARIES ${FLEXVO_ROSBAG_LIB_${lib}})
    else()
      set(flexvo_rosbag_found OFF)
    endif()
  endforeach()
  if(flexvo_rosbag_found AND FLEXVO_ROSBAG_INCLUDE_DIR AND FLEXVO_SENSOR_MSGS_INCLUDE_DIR
     AND EXISTS ${FLEXVO_ROSBAG_INCLUDE_DIR}/pluginlib/pluginlib/class_loader.hpp)
    set(FLEXVO_HAVE_ROSBAG ON)
  endif()
endif()
if(NOT FLEXVO_HAVE_ROSBAG)
  message(STATUS "flexvo: building without ROS bag input (librosbag-storage-dev or libsensor-msgs-dev not found, or FLEXVO_ROSBAG=OFF)")
endif()
# The viewer (`flexvo view`, `flexvo run --view`, tools/view/) needs Debian's libcpp-httplib-dev
# (a header plus a shared library, found through pkg-config) and libjs-three (three.js r111 and
# its OrbitControls, embedded into the binary at build time: no CDN, no runtime lookup); where
# either is missing flexvo builds without it and says so when it is asked for.
option(FLEXVO_VIEWER "Build the browser viewer when cpp-httplib and three.js are installed" ON)
set(FLEXVO_HAVE_VIEWER OFF)
if(FLEXVO_VIEWER)
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    pkg_check_modules(FLEXVO_HTTPLIB QUIET IMPORTED_TARGET cpp-httplib)
  endif()
  find_file(FLEXVO_THREE_JS three.min.js PATHS /usr/share/javascript/three NO_DEFAULT_PATH)
  find_file(FLEXVO_ORBIT_CONTROLS_JS OrbitControls.js
    PATHS /usr/share/javascript/three/examples/js/controls NO_DEFAULT_PATH)
  if(FLEXVO_HTTPLIB_FOUND AND FLEXVO_THREE_JS AND FLEXVO_ORBIT_CONTROLS_JS)
    set(FLEXVO_HAVE_VIEWER ON)
  endif()
endif()
if(NOT FLEXVO_HAVE_VIEWER)
  message(STATUS "flexvo: building without the viewer (libcpp-httplib-dev or libjs-three not found, or FLEXVO_VIEWER=OFF)")
endif()
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

include(GNUInstallDirs)
include(cmake/FlexvoShaders.cmake)

add_subdirectory(shaders)
add_subdirectory(runtime)
add_subdirectory(rigs)
add_subdirectory(vo)
if(FLEXVO_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
# The Python module (tools/python): the system Python 3 (/usr/bin/python3 unless
# Python_EXECUTABLE says otherwise) and Debian's pybind11. Not in sanitizer or fuzzer builds: a
# module built with ASan loads only into an interpreter started with the ASan runtime.
option(FLEXVO_PYTHON "Build the Python module (pybind11) when Python's headers and pybind11 are found" ON)
set(FLEXVO_HAVE_PYTHON OFF)
if(FLEXVO_PYTHON AND NOT FLEXVO_SANITIZE AND NOT FLEXVO_FUZZ)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
  endif()
  find_package(Python 3 QUIET COMPONENTS Interpreter Development.Module)
  if(Python_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 2.6 CONFIG QUIET)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    set(FLEXVO_HAVE_PYTHON ON)
    # Where `cmake --install` puts the module: Python's own platlib (Debian:
    # /usr/local/lib/python3.11/dist-packages), relative to the install prefix when it lies
    # under it; else the prefix's lib/pythonX.Y/site-packages.
    execute_process(COMMAND ${Python_EXECUTABLE} -c
      "import sysconfig; print(sysconfig.get_path('platlib'))"
      OUTPUT_VARIABLE flexvo_platlib OUTPUT_STRIP_TRAILING_WHITESPACE)
    cmake_path(IS_PREFIX CMAKE_INSTALL_PREFIX "${flexvo_platlib}" NORMALIZE flexvo_under_prefix)
    if(flexvo_platlib AND flexvo_under_prefix)
      cmake_path(RELATIVE_PATH flexvo_platlib BASE_DIRECTORY ${CMAKE_INSTALL_PREFIX}
        OUTPUT_VARIABLE flexvo_python_dir)
    else()
      set(flexvo_python_dir
        lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/site-packages)
    endif()
    set(FLEXVO_PYTHON_INSTALL_DIR ${flexvo_python_dir} CACHE PATH
      "Where cmake --install puts the Python module (relative: under the install prefix)")
    add_subdirectory(tools/python)
  else()
    set(flexvo_found_headers NO)
    set(flexvo_found_pybind11 NO)
    if(Python_Development.Module_FOUND)
      set(flexvo_found_headers YES)
    endif()
    if(pybind11_FOUND)
      set(flexvo_found_pybind11 YES)
    endif()
    message(STATUS "flexvo: building without the Python module (needs python3-dev and "
      "pybind11-dev; Python headers found: ${flexvo_found_headers}, pybind11 found: "
      "${flexvo_found_pybind11})")
  endif()
endif()

if(FLEXVO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FLEXVO_FUZZ AND FLEXVO_BUILD_TOOLS)
  add_subdirectory(tests/fuzz)
endif()

# Installed CMake package: find_package(flexvo) gives flexvo::flexvo (and the other libraries).
include(CMakePackageConfigHelpers)
install(EXPORT flexvoTargets NAMESPACE flexvo:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flexvo)
configure_package_config_file(cmake/flexvoConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/flexvoConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flexvo)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/flexvoConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/flexvoConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/flexvoConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flexvo)
