# libFuzzer targets for the parsers (clang only: configure with CXX=clang++ -DFLEXVO_FUZZ=ON,
# which instruments every library for coverage, ASan and UBSan). tools/test.sh runs each for
# about 10 s when a fuzz build exists; the seed corpus is tests/fuzz/corpus/<target>/.
set(FLEXVO_FUZZ_TARGETS fuzz_rig fuzz_trajectory fuzz_pfm fuzz_options fuzz_specs fuzz_dataset
  fuzz_image)
foreach(t IN LISTS FLEXVO_FUZZ_TARGETS)
  add_executable(${t} ${t}.cpp)
  target_link_libraries(${t} PRIVATE flexvo flexvo_io flexvo_eval flexvo_run_outputs)
  target_link_libraries(${t} PRIVATE opencv_imgcodecs)  # fuzz_dataset writes its PNGs with it
  target_include_directories(${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(fuzz_all DEPENDS ${FLEXVO_FUZZ_TARGETS})
