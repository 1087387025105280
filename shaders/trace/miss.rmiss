#version 460
#extension GL_EXT_ray_tracing : require

#include "include/rt_payload.glsl"

layout(location = 0) rayPayloadInEXT RayPayload payload;

void main() {
    payload.t = -1.0;
}
