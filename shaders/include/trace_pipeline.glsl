// Tracing with a ray-tracing pipeline (VK_KHR_ray_tracing_pipeline), from the
// ray generation shader. Hit group 0 = closest hit + any hit (alpha), miss 0.
#ifndef TRACE_PIPELINE_GLSL
#define TRACE_PIPELINE_GLSL

#include "scene.glsl"
#include "rt_payload.glsl"

layout(location = 0) rayPayloadEXT RayPayload payload;

bool trace_closest(vec3 origin, vec3 dir, float tmax, uint seed, out HitInfo hit) {
    payload.t = -1.0;
    payload.seed = seed;
    traceRayEXT(tlas, gl_RayFlagsNoneEXT, 0xFF, 0, 0, 0, origin, 0.0, dir, tmax, 0);
    if (payload.t < 0.0) {
        return false;
    }
    hit.t = payload.t;
    hit.instance = payload.instance;
    hit.geometry = payload.geometry;
    hit.primitive = payload.primitive;
    hit.bary = payload.bary;
    return true;
}

bool trace_visible(vec3 origin, vec3 dir, float tmax, uint seed) {
    // The closest-hit shader is skipped; only the miss shader changes t.
    payload.t = 0.0;
    payload.seed = seed;
    traceRayEXT(tlas, gl_RayFlagsTerminateOnFirstHitEXT | gl_RayFlagsSkipClosestHitShaderEXT,
                0xFF, 0, 0, 0, origin, 0.0, dir, tmax, 0);
    return payload.t < 0.0;
}

#endif
