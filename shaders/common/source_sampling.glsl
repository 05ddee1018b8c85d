// Uniform points of the scene's source polygons, read where they lie in the sources buffer.
#ifndef RADIORAY_SOURCE_SAMPLING_GLSL
#define RADIORAY_SOURCE_SAMPLING_GLSL
#include "scene_buffers.glsl"
#include "sampling.glsl"

// sample_source (sampling.glsl) reading the source's vertices where they are: a copy of the
// 176-byte record per bounce is what llvmpipe would otherwise make (its vertices are indexed).
vec3 sample_source_at(uint s, vec2 u) {
    uint n = sources[s].vertex_count;
    vec3 v0 = sources[s].vertices[0].xyz;
    float total = 0.0;
    for (uint i = 1u; i + 1u < n; ++i) {
        total += length(cross(sources[s].vertices[i].xyz - v0, sources[s].vertices[i + 1u].xyz - v0));
    }
    float target = u.x * total;
    float acc = 0.0;
    for (uint i = 1u; i + 1u < n; ++i) {
        vec3 b = sources[s].vertices[i].xyz;
        vec3 c = sources[s].vertices[i + 1u].xyz;
        float area = length(cross(b - v0, c - v0));
        if (target < acc + area || i + 2u == n) {
            float local = clamp((target - acc) / max(area, 1e-30), 0.0, 1.0);
            return sample_triangle(v0, b, c, vec2(local, u.y));
        }
        acc += area;
    }
    return v0;
}

#endif
