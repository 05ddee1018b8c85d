#version 460
// The traversal benchmark (`radioray bench --part rays`): one ray per invocation through
// the same trace_closest / trace_any every kernel uses, nothing else, so its time is the
// traversal's. The query kind is a specialization constant (one pipeline per kind).
layout(local_size_x = 64) in;

#include "common/features.glsl"
#include "common/scene_buffers.glsl"
#include "common/bvh.glsl"

layout(std430, set = 0, binding = BINDING_PROBE) readonly buffer RayBuffer { BenchRay rays[]; };
// Closest: (t bits, primitive) or (0xffffffff, BVH_NO_HIT); any: (1 if blocked, 0).
layout(std430, set = 0, binding = BINDING_OUTPUT) buffer ResultBuffer { uvec2 results[]; };
layout(push_constant) uniform RayBenchConstants { RayBenchParams params; };

// 0 = closest hit (rays of tmax origin.w), 1 = any hit (segments of length direction.w).
layout(constant_id = SPEC_BENCH_KIND) const uint BENCH_KIND = 0u;
uint bench_kind() { uint v = BENCH_KIND; return v; }

void main() {
    uint i = gl_WorkGroupID.y * params.row + gl_GlobalInvocationID.x;
    if (i >= params.count) {
        return;
    }
    BenchRay r = rays[i];
    if (bench_kind() == 0u) {
        Hit hit;
        bool found = trace_closest(r.origin.xyz, r.direction.xyz, r.origin.w, hit);
        results[i] = found ? uvec2(floatBitsToUint(hit.t), hit.prim) : uvec2(0xffffffffu, BVH_NO_HIT);
    } else {
        bool blocked = trace_any(r.origin.xyz, r.origin.xyz + r.direction.w * r.direction.xyz);
        results[i] = uvec2(blocked ? 1u : 0u, 0u);
    }
}
