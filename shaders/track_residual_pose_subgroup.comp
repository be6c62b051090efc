// Tracking residuals, pose only (29 floats), subgroup reduction variant.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "track_layouts.h"
#define TRACK_WIDTH 29
#define TRACK_REDUCE_SUBGROUP
#include "track_reduce.glsl"
#include "track_residual_main.glsl"
