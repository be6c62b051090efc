// Two-pass reduction of 29 floats per element, shared-memory tree variant.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "reduce29.glsl"
#include "reduce29_main.glsl"
