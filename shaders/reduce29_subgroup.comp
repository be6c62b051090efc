// Two-pass reduction of 29 floats per element, subgroup-arithmetic variant.
#version 450
#extension GL_GOOGLE_include_directive : require
#define REDUCE_SUBGROUP 1
#include "common.glsl"
#include "reduce29.glsl"
#include "reduce29_main.glsl"
