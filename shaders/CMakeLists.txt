# Compiles every kernel; the generated arrays are linked into flexvo_runtime. Kernels with
# variants are one source compiled with different defines (names as the runtime loads them).
foreach(kernel u8_to_float downsample gradients depth_search depth_fuse depth_regularise
               depth_propagate_zbuf depth_propagate_write depth_pack_rows stereo_match)
  flexvo_shader(${kernel} ${kernel}.comp)
endforeach()
flexvo_shader(depth_search_select depth_search.comp DEFINES FLEXVO_SEARCH_SELECT)
flexvo_shader(depth_search_prior depth_search.comp DEFINES FLEXVO_SEARCH_PRIOR)
flexvo_shader(depth_fuse_listed depth_fuse.comp DEFINES FLEXVO_FUSE_LISTED)
flexvo_shader(reduce29_shared reduce29.comp)
flexvo_shader(reduce29_subgroup reduce29.comp DEFINES FLEXVO_SUBGROUP)
foreach(kernel track_residual track_reduce)
  foreach(reduction shared subgroup)
    set(subgroup_defines)
    set(suffix)
    if(reduction STREQUAL "subgroup")
      set(subgroup_defines FLEXVO_SUBGROUP)
      set(suffix _subgroup)
    endif()
    flexvo_shader(${kernel}_pose${suffix} ${kernel}.comp
                  DEFINES TRACK_WIDTH=TRACK_WIDTH_POSE ${subgroup_defines})
    flexvo_shader(${kernel}${suffix} ${kernel}.comp
                  DEFINES TRACK_WIDTH=TRACK_WIDTH_BRIGHT ${subgroup_defines})
  endforeach()
endforeach()
flexvo_embed_shaders(FLEXVO_SHADER_HEADERS FLEXVO_SHADER_REGISTRY)
add_library(flexvo_shaders OBJECT ${FLEXVO_SHADER_REGISTRY} ${FLEXVO_SHADER_HEADERS})
target_include_directories(flexvo_shaders PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
