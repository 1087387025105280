#version 460
// Closest hit: records what shading needs; shading itself runs in ray generation.
#extension GL_EXT_ray_tracing : require

#include "include/rt_payload.glsl"

layout(location = 0) rayPayloadInEXT RayPayload payload;
hitAttributeEXT vec2 attribs;

void main() {
    payload.t = gl_HitTEXT;
    payload.instance = gl_InstanceCustomIndexEXT;
    payload.geometry = gl_GeometryIndexEXT;
    payload.primitive = gl_PrimitiveID;
    payload.bary = attribs;
}
