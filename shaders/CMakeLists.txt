# Compiles every kernel; the generated arrays are linked into flexvo_runtime.
file(GLOB FLEXVO_SHADER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.comp)
flexvo_embed_shaders(FLEXVO_SHADER_HEADERS FLEXVO_SHADER_REGISTRY ${FLEXVO_SHADER_SOURCES})
add_library(flexvo_shaders OBJECT ${FLEXVO_SHADER_REGISTRY} ${FLEXVO_SHADER_HEADERS})
target_include_directories(flexvo_shaders PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
