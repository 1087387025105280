// Tracing with ray queries (VK_KHR_ray_query): alpha-tested candidates are
// confirmed in the traversal loop.
#ifndef TRACE_QUERY_GLSL
#define TRACE_QUERY_GLSL

#include "scene.glsl"

// Runs the traversal, confirming non-opaque candidates that pass the alpha test.
void traverse_alpha_tested(rayQueryEXT q, uint seed) {
    while (rayQueryProceedEXT(q)) {
        if (rayQueryGetIntersectionTypeEXT(q, false) == gl_RayQueryCandidateIntersectionTriangleEXT) {
            if (alpha_test(rayQueryGetIntersectionInstanceCustomIndexEXT(q, false),
                           rayQueryGetIntersectionGeometryIndexEXT(q, false),
                           rayQueryGetIntersectionPrimitiveIndexEXT(q, false),
                           rayQueryGetIntersectionBarycentricsEXT(q, false), seed)) {
                rayQueryConfirmIntersectionEXT(q);
            }
        }
    }
}

bool trace_closest(vec3 origin, vec3 dir, float tmax, uint seed, out HitInfo hit) {
    rayQueryEXT q;
    rayQueryInitializeEXT(q, tlas, gl_RayFlagsNoneEXT, 0xFF, origin, 0.0, dir, tmax);
    traverse_alpha_tested(q, seed);
    if (rayQueryGetIntersectionTypeEXT(q, true) != gl_RayQueryCommittedIntersectionTriangleEXT) {
        return false;
    }
    hit.t = rayQueryGetIntersectionTEXT(q, true);
    hit.instance = rayQueryGetIntersectionInstanceCustomIndexEXT(q, true);
    hit.geometry = rayQueryGetIntersectionGeometryIndexEXT(q, true);
    hit.primitive = rayQueryGetIntersectionPrimitiveIndexEXT(q, true);
    hit.bary = rayQueryGetIntersectionBarycentricsEXT(q, true);
    return true;
}

bool trace_visible(vec3 origin, vec3 dir, float tmax, uint seed) {
    rayQueryEXT q;
    rayQueryInitializeEXT(q, tlas, gl_RayFlagsTerminateOnFirstHitEXT, 0xFF, origin, 0.0, dir, tmax);
    traverse_alpha_tested(q, seed);
    return rayQueryGetIntersectionTypeEXT(q, true) == gl_RayQueryCommittedIntersectionNoneEXT;
}

#endif
