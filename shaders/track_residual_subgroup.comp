// Tracking residuals with affine brightness (46 floats), subgroup reduction variant.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "track_layouts.h"
#define TRACK_WIDTH 46
#define TRACK_REDUCE_SUBGROUP
#include "track_reduce.glsl"
#include "track_residual_main.glsl"
