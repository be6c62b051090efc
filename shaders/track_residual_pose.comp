// Tracking residuals, Jacobians and per-workgroup sums, pose only (29 floats).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "track_layouts.h"
#define TRACK_WIDTH 29
#include "track_reduce.glsl"
#include "track_residual_main.glsl"
