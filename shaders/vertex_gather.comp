#version 460
// The `vertex` indirect variant's camera-independent part: at every pass-1 sample point
// and side, the first-bounce irradiance G(p) from the other surfaces' unshot radiosity,
// gathered with frame.gather_rays cosine rays (index 2 point + side, side 0 the front).
layout(local_size_x = 64) in;

#define INDIRECT_GATHERS_VERTICES
#include "common/features.glsl"
#include "common/scene_buffers.glsl"
#include "common/indirect.glsl"

layout(std430, set = 0, binding = BINDING_OUTPUT) buffer GatheredBuffer { vec4 gathered[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(samples.length())) {
        return;
    }
    vec3 x = samples[i].position.xyz;
    vec3 n = samples[i].normal.xyz;
    uint count = max(frame.gather_rays, 1u);
    uint pattern = hash_combine(seed_stream(frame.seed, STREAM_VERTEX_GATHER), i);
    uint rays = 0u;
    gathered[2u * i] = vec4(gather_unshot(x, n, count, hash_combine(pattern, 1u), rays), 0.0);
    gathered[2u * i + 1u] = vec4(gather_unshot(x, -n, count, hash_combine(pattern, 2u), rays), 0.0);
}
