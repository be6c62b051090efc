# Installs the build tree into WORK_DIR/prefix, then builds and runs consumers against it.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix
                RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "cmake --install failed (${rc})")
endif()
foreach(consumer consumer)
  set(src ${SOURCE_DIR}/tests/install/${consumer})
  set(bin ${WORK_DIR}/${consumer}-build)
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${src} -B ${bin} -G ${GENERATOR}
                  -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release
                  RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "configuring ${consumer} against the installed flexvo failed (${rc})")
  endif()
  execute_process(COMMAND ${CMAKE_COMMAND} --build ${bin} RESULT_VARIABLE rc)
  if(rc)
    message(FATAL_ERROR "building ${consumer} against the installed flexvo failed (${rc})")
  endif()
  execute_process(COMMAND ${bin}/flexvo_consumer RESULT_VARIABLE rc OUTPUT_VARIABLE out
                  ERROR_VARIABLE err)
  message(STATUS "${consumer} said: ${out}${err}")
  if(rc)
    message(FATAL_ERROR "${consumer} exited with ${rc}")
  endif()
  if(NOT out MATCHES "flexvo [0-9]+\\.[0-9]+\\.[0-9]+")
    message(FATAL_ERROR "${consumer} did not print the flexvo version")
  endif()
endforeach()

# The embedding example of tools/examples/, built against the installed package and run on a
# small synthetic sequence: the rig must move forward (the preset drives along +z of camera 0).
set(bin ${WORK_DIR}/example-build)
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tools/examples -B ${bin} -G ${GENERATOR}
                -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix -DCMAKE_BUILD_TYPE=Release RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "configuring tools/examples against the installed flexvo failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${bin} RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "building tools/examples against the installed flexvo failed (${rc})")
endif()
execute_process(COMMAND ${WORK_DIR}/prefix/bin/flexvo synth --preset kitti-like --frames 6
                --size 310x94 --no-depth --quiet --out ${WORK_DIR}/seq RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "flexvo synth (installed) failed (${rc})")
endif()
execute_process(COMMAND ${bin}/flexvo_example ${WORK_DIR}/seq 6 RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "example said:\n${out}${err}")
if(rc)
  message(FATAL_ERROR "the example exited with ${rc}")
endif()
string(REGEX MATCHALL "[^\n]+" lines "${out}")
list(LENGTH lines n)
if(NOT n EQUAL 6)
  message(FATAL_ERROR "the example printed ${n} pose lines, expected 6")
endif()
list(GET lines 5 last)
if(NOT last MATCHES "^5 (ok|weak) ")
  message(FATAL_ERROR "the example's last frame was not tracked: ${last}")
endif()

# The custom-source example on the same frames, listed in its own format: the same poses as the
# dataset reader gives (the odometry sees the same rig, images and timestamps).
file(STRINGS ${WORK_DIR}/seq/times.txt times)
set(list "")
set(i 0)
foreach(t IN LISTS times)
  string(STRIP "${t}" t)
  if(t STREQUAL "")
    continue()
  endif()
  string(LENGTH "${i}" digits)
  math(EXPR pad "6 - ${digits}")
  string(REPEAT "0" ${pad} zeros)
  string(APPEND list "${t} image_0/${zeros}${i}.png image_1/${zeros}${i}.png\n")
  math(EXPR i "${i} + 1")
endforeach()
file(WRITE ${WORK_DIR}/seq/list.txt "${list}")
execute_process(COMMAND ${bin}/flexvo_custom_source ${WORK_DIR}/seq/rig.yaml ${WORK_DIR}/seq/list.txt
                RESULT_VARIABLE rc OUTPUT_VARIABLE custom_out ERROR_VARIABLE err)
message(STATUS "custom-source example said:\n${custom_out}${err}")
if(rc)
  message(FATAL_ERROR "the custom-source example exited with ${rc}")
endif()
if(NOT custom_out STREQUAL out)
  message(FATAL_ERROR "the custom-source example's poses differ from the dataset reader's")
endif()

# The capture module, where this build has video input: the installed flexvo finds its own
# (relative to the program, not the build tree's, which comes later in its search) when a camera
# opens; the dynamic loader's trace says which file it initialised. Two videotestsrc cameras of
# the sequence's size, three frames each.
file(GLOB capture_module ${WORK_DIR}/prefix/lib*/flexvo/libflexvo_capture.so
     ${WORK_DIR}/prefix/lib*/*/flexvo/libflexvo_capture.so)
if(capture_module)
  set(cam "videotestsrc num-buffers=3 ! video/x-raw,format=GRAY8,width=310,height=94,framerate=10/1 ! appsink sync=false")
  execute_process(COMMAND ${CMAKE_COMMAND} -E env LD_DEBUG=libs
                  ${WORK_DIR}/prefix/bin/flexvo run --gstreamer ${cam} --gstreamer ${cam}
                  --rig ${WORK_DIR}/seq/rig.yaml --rig-model rigid --pairs L2L+S --quiet
                  --out ${WORK_DIR}/live
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc)
    string(REGEX MATCH "error: [^\n]*" said "${err}")
    message(FATAL_ERROR "the installed flexvo with two test cameras exited with ${rc}: ${said}")
  endif()
  if(NOT err MATCHES "calling init: ${WORK_DIR}/prefix/lib[^\n]*/flexvo/libflexvo_capture\\.so")
    string(REGEX MATCH "calling init: [^\n]*libflexvo_capture[^\n]*" said "${err}")
    message(FATAL_ERROR "the installed flexvo did not load the installed capture module (${said})")
  endif()
  message(STATUS "the installed flexvo loaded ${capture_module} for its cameras")
endif()

# The Python module, where this build has one: installed into FLEXVO_PYTHON_INSTALL_DIR under the
# prefix, and importable from there.
if(PYTHON_DIR)
  if(IS_ABSOLUTE "${PYTHON_DIR}")
    message(STATUS "FLEXVO_PYTHON_INSTALL_DIR is absolute (${PYTHON_DIR}): not under the prefix, not checked")
  else()
    file(GLOB module ${WORK_DIR}/prefix/${PYTHON_DIR}/flexvo*.so)
    if(NOT module)
      message(FATAL_ERROR "the Python module is not in ${WORK_DIR}/prefix/${PYTHON_DIR}")
    endif()
    execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${WORK_DIR}/prefix/${PYTHON_DIR}
                    ${PYTHON} -c "import flexvo; print('flexvo', flexvo.__version__, flexvo.__file__)"
                    RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    message(STATUS "python said: ${out}${err}")
    if(rc OR NOT out MATCHES "flexvo [0-9]+\\.[0-9]+\\.[0-9]+ ${WORK_DIR}/prefix/")
      message(FATAL_ERROR "the installed Python module did not import from the prefix (${rc})")
    endif()
  endif()
endif()
