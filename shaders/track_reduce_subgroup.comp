// Pass 2 of the tracker's reduction, 46-float brightness layout, subgroup variant.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "track_layouts.h"
#define TRACK_WIDTH 46
#define TRACK_REDUCE_SUBGROUP
#include "track_reduce.glsl"
#include "track_reduce_main.glsl"
