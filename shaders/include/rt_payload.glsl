#ifndef RT_PAYLOAD_GLSL
#define RT_PAYLOAD_GLSL
// Payload of every ray in the pipeline backend. t < 0 means "missed".
struct RayPayload {
    float t;
    uint instance;
    uint geometry;
    uint primitive;
    vec2 bary;
    uint seed;
};
#endif
