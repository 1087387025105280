#version 460
// Applies every display transform to a buffer of inputs (tests/tonemap.rs).
layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

#include "include/tonemap.glsl"

layout(set = 0, binding = 2, std430) readonly buffer Inputs { vec4 inputs[]; };
layout(set = 0, binding = 3, std430) writeonly buffer Outputs { vec4 outputs[]; };
layout(push_constant) uniform Push { uint count; uint op; } pc;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    outputs[i] = vec4(tonemap(inputs[i].rgb, pc.op), 0.0);
}
