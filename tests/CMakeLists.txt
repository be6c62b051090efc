# GoogleTest suite. Test files are grouped into binaries by prefix:
#   runtime_*.cpp / kernels_*.cpp -> flexvo_test_runtime (labels runtime, kernels)
#   rigs_*.cpp                    -> flexvo_test_rigs    (label rigs)
#   vo_*.cpp                      -> flexvo_test_vo      (label vo)
#   host_*.cpp                    -> flexvo_test_host    (label host: host-side vo and run
#                                    outputs, no device; also run under the sanitizers)
#   cli_*.cpp                     -> flexvo_test_cli     (label cli)
# CPU references of the kernels live in reference/ (double precision, written for clarity).
find_package(GTest REQUIRED)
# The tests write and check their image files with OpenCV's imgcodecs, which flexvo's own
# libraries do not link (vo/io/image_file.h): an independent codec for the parity of ours.
find_package(OpenCV REQUIRED COMPONENTS imgcodecs)

# Support + image references depend only on runtime and rigs, so the sanitizer build of the
# runtime, kernel and rigs tests does not compile vo/.
add_library(flexvo_test_support STATIC support/test_support.cpp reference/image_reference.cpp)
target_include_directories(flexvo_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexvo_test_support PUBLIC flexvo_runtime flexvo_rigs opencv_imgcodecs
  GTest::gtest)
file(GLOB FLEXVO_REFERENCE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/reference/*.cpp)
list(REMOVE_ITEM FLEXVO_REFERENCE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/reference/image_reference.cpp)
add_library(flexvo_test_reference STATIC ${FLEXVO_REFERENCE_SOURCES})
target_link_libraries(flexvo_test_reference PUBLIC flexvo flexvo_test_support)
target_compile_definitions(flexvo_test_support PUBLIC
  FLEXVO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  FLEXVO_BINARY_DIR="${PROJECT_BINARY_DIR}"
  FLEXVO_CLI="$<IF:$<TARGET_EXISTS:flexvo_cli>,$<TARGET_FILE:flexvo_cli>,flexvo>")

function(flexvo_test_binary name labels timeout libs)
  set(sources)
  foreach(prefix IN LISTS ARGN)
    file(GLOB s CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${prefix}_*.cpp)
    list(APPEND sources ${s})
  endforeach()
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${libs} flexvo_test_support nlohmann_json::nlohmann_json yaml-cpp)
  add_test(NAME ${name} COMMAND ${name} --gtest_brief=1)
  set_tests_properties(${name} PROPERTIES LABELS "${labels}" TIMEOUT ${timeout})
endfunction()

flexvo_test_binary(flexvo_test_runtime "runtime;kernels" 600 "flexvo_runtime" runtime kernels)
flexvo_test_binary(flexvo_test_rigs "rigs" 300 "flexvo_rigs" rigs)
flexvo_test_binary(flexvo_test_vo "vo" 900
  "flexvo_test_reference;flexvo;flexvo_io;flexvo_synth;flexvo_eval" vo)
if(TARGET flexvo_run_outputs)
  flexvo_test_binary(flexvo_test_host "host" 300
    "flexvo_run_outputs;flexvo;flexvo_io;flexvo_eval" host)
endif()
# host_image_file.cpp writes PNG CRCs of its own.
if(TARGET flexvo_test_host)
  find_package(ZLIB REQUIRED)
  target_link_libraries(flexvo_test_host PRIVATE ZLIB::ZLIB)
endif()
if(TARGET flexvo_cli)
  flexvo_test_binary(flexvo_test_cli "cli" 600 "flexvo;flexvo_io;flexvo_eval" cli)
  if(TARGET flexvo_test_cli)
    add_dependencies(flexvo_test_cli flexvo_cli)
  endif()
endif()
# The video tests write their input with OpenCV's VideoWriter (tests/support/video_writer.h).
foreach(binary flexvo_test_host flexvo_test_cli)
  if(TARGET ${binary} AND FLEXVO_HAVE_VIDEOIO)
    target_link_libraries(${binary} PRIVATE opencv_videoio)
    target_compile_definitions(${binary} PRIVATE FLEXVO_HAVE_VIDEOIO)
  endif()
endforeach()
# The viewer tests (cli_view.cpp) need to know whether flexvo has the viewer; they drive
# Debian's chromium through tests/browser/page_check.py and skip where it is missing.
if(TARGET flexvo_test_cli AND FLEXVO_HAVE_VIEWER)
  target_compile_definitions(flexvo_test_cli PRIVATE FLEXVO_HAVE_VIEWER)
endif()
# The viewer's server (host_view_server.cpp): the bounded event queues, without a device.
if(TARGET flexvo_test_host AND TARGET flexvo_view)
  target_link_libraries(flexvo_test_host PRIVATE flexvo_view)
  target_compile_definitions(flexvo_test_host PRIVATE FLEXVO_HAVE_VIEWER)
endif()
# The ROS bag tests write their input with librosbag_storage (tests/support/rosbag_writer.h), in
# a C++17 object library like the reader's (vo/io/CMakeLists.txt).
if(FLEXVO_HAVE_ROSBAG AND (TARGET flexvo_test_host OR TARGET flexvo_test_cli))
  add_library(flexvo_test_rosbag OBJECT support/rosbag_writer.cpp)
  set_target_properties(flexvo_test_rosbag PROPERTIES CXX_STANDARD 17)
  target_include_directories(flexvo_test_rosbag PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_include_directories(flexvo_test_rosbag SYSTEM PRIVATE ${FLEXVO_ROSBAG_INCLUDE_DIR}
    ${FLEXVO_SENSOR_MSGS_INCLUDE_DIR} ${FLEXVO_ROSBAG_INCLUDE_DIRS})
  foreach(binary flexvo_test_host flexvo_test_cli)
    if(TARGET ${binary})
      target_sources(${binary} PRIVATE $<TARGET_OBJECTS:flexvo_test_rosbag>)
      target_link_libraries(${binary} PRIVATE ${FLEXVO_ROSBAG_LIBRARIES})
      target_compile_definitions(${binary} PRIVATE FLEXVO_HAVE_ROSBAG)
    endif()
  endforeach()
endif()

# The kernel parity tests once more under GPU-assisted validation, which instruments every
# shader and reports out-of-bounds descriptor accesses (synchronisation validation is part of
# every run with validation). Label gpuav only: the sanitizer build does not run them.
set(FLEXVO_GPUAV_RUNTIME_TESTS "Sizes/ImageKernels.*:Variants/Reduction.MatchesDoubleSum/*_1:Variants/Reduction.MatchesDoubleSum/*_129:Variants/Reduction.MatchesDoubleSum/*_703")
set(FLEXVO_GPUAV_VO_TESTS "DepthKernels.*:DepthMapper.InitialisePropagateToNewKeyframe:Levels/TrackKernelParity.MatchesReference/1:Levels/TrackKernelParity.MatchesReference/5")
foreach(binary runtime vo)
  string(TOUPPER ${binary} upper)
  if(TARGET flexvo_test_${binary} AND NOT FLEXVO_SANITIZE)
    add_test(NAME flexvo_gpuav_${binary} COMMAND flexvo_test_${binary} --gtest_brief=1
      --gtest_filter=${FLEXVO_GPUAV_${upper}_TESTS})
    set_tests_properties(flexvo_gpuav_${binary} PROPERTIES LABELS "gpuav" TIMEOUT 300
      ENVIRONMENT "FLEXVO_VALIDATION=gpu"
      # fails too if no test ran or the context came up without GPU-assisted validation
      FAIL_REGULAR_EXPRESSION "validation off;validation ON\n;PASSED  \\] 0 tests")
  endif()
endforeach()

# A short soak (issue 14; tools/soak.sh runs the 10,000-frame one as a benchmark): 300 frames of
# flex-3deg's loop at 128x128 with validation; tools/soak_report.py fails it on memory growth
# over 5% after warm-up, a NaN pose, a validation message or a lost frame.
if(TARGET flexvo_cli AND NOT FLEXVO_SANITIZE)
  add_test(NAME flexvo_soak_300
    COMMAND bash ${PROJECT_SOURCE_DIR}/tools/soak.sh 300 ${PROJECT_BINARY_DIR}/soak_test 128x128)
  set_tests_properties(flexvo_soak_300 PROPERTIES LABELS "soak" TIMEOUT 600
    ENVIRONMENT "FLEXVO_BIN=$<TARGET_FILE:flexvo_cli>;FLEXVO_VALIDATION=1")
endif()

# The installed package is consumable: install into a scratch prefix, then configure, build and
# run a tiny consumer with find_package(flexvo).
if(NOT FLEXVO_SANITIZE)
  add_test(NAME flexvo_install_consumer
    COMMAND ${CMAKE_COMMAND}
      -DBUILD_DIR=${PROJECT_BINARY_DIR}
      -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DWORK_DIR=${PROJECT_BINARY_DIR}/install_test
      -DGENERATOR=${CMAKE_GENERATOR}
      "-DPYTHON_DIR=$<$<BOOL:${FLEXVO_HAVE_PYTHON}>:${FLEXVO_PYTHON_INSTALL_DIR}>"
      -DPYTHON=${Python_EXECUTABLE}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
  set_tests_properties(flexvo_install_consumer PROPERTIES LABELS "install" TIMEOUT 600)
endif()

# The Python module under pytest (tests/python): parity of poses with `flexvo run`, options,
# input checks, the keyframe callback, the dataset readers and evaluate().
if(FLEXVO_HAVE_PYTHON AND TARGET flexvo_cli)
  add_test(NAME flexvo_python_pytest
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  set_tests_properties(flexvo_python_pytest PROPERTIES LABELS "python" TIMEOUT 300
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;FLEXVO_BIN=$<TARGET_FILE:flexvo_cli>;FLEXVO_VALIDATION=1")
endif()
