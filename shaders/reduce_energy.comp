#version 460
// The energy-reduction kernel: three sums over every face, sum rho_i A_i, sum A_i and
// sum X_i A_i (X = the unshot radiosity U from the pass-1 sample points, or one step's
// irradiance), then the indirect component I_i = rho_i * ambient. Deterministic: a
// fixed-shape tree in shared memory per workgroup, then further dispatches over the
// partials until one is left; never float atomics, so the bits do not depend on scheduling.
layout(local_size_x = 256) in;

#include "common/layout.glsl"

layout(std430, set = 0, binding = BINDING_INDIRECT) buffer IndirectBuffer { vec4 indirect_component[]; };
layout(std430, set = 0, binding = BINDING_SAMPLE_RADIOSITY) readonly buffer SampleRadiosity { vec4 sample_radiosity[]; };
layout(std430, set = 0, binding = BINDING_STEP_IRRADIANCE) readonly buffer StepIrradiance { vec4 step_irradiance[]; };
layout(std430, set = 0, binding = BINDING_FACES) readonly buffer FaceBuffer { Face faces[]; };
layout(std430, set = 0, binding = BINDING_PARTIALS) buffer PartialBuffer { EnergySums partials[]; };
layout(push_constant) uniform ReduceConstants { ReduceParams params; };

shared vec4 tree_rho_area[REDUCE_WORKGROUP];
shared vec4 tree_value_area[REDUCE_WORKGROUP];
shared vec4 tree_rho_value_area[REDUCE_WORKGROUP];

// The face's value: the mean of its sample points, less what it already shot.
vec3 face_value(Face f) {
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < f.sample_count; ++k) {
        uint s = f.first_sample + k;
        sum += params.field == FIELD_UNSHOT ? sample_radiosity[s].rgb : step_irradiance[s].rgb;
    }
    vec3 mean = f.sample_count > 0u ? sum / float(f.sample_count) : vec3(0.0);
    return params.field == FIELD_UNSHOT ? mean - f.shot.rgb : mean;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint l = gl_LocalInvocationID.x;
    if (params.mode == REDUCE_INDIRECT) {
        if (i < params.count) {
            indirect_component[i] = vec4(faces[i].rho_area.rgb * params.ambient.rgb, 0.0);
        }
        return;
    }
    vec4 rho_area = vec4(0.0);
    vec4 value_area = vec4(0.0);
    vec4 rho_value_area = vec4(0.0);
    if (i < params.count) {
        if (params.mode == REDUCE_FACES) {
            Face f = faces[i];
            float area = f.rho_area.w;
            vec3 x = face_value(f);
            rho_area = vec4(f.rho_area.rgb * area, area);
            value_area = vec4(x * area, 0.0);
            rho_value_area = vec4(f.rho_area.rgb * x * area, 0.0);
        } else {
            EnergySums e = partials[params.in_offset + i];
            rho_area = e.rho_area;
            value_area = e.value_area;
            rho_value_area = e.rho_value_area;
        }
    }
    tree_rho_area[l] = rho_area;
    tree_value_area[l] = value_area;
    tree_rho_value_area[l] = rho_value_area;
    barrier();
    for (uint stride = REDUCE_WORKGROUP / 2; stride > 0u; stride >>= 1) {
        if (l < stride) {
            tree_rho_area[l] += tree_rho_area[l + stride];
            tree_value_area[l] += tree_value_area[l + stride];
            tree_rho_value_area[l] += tree_rho_value_area[l + stride];
        }
        barrier();
    }
    if (l == 0u) {
        partials[params.out_offset + gl_WorkGroupID.x] =
            EnergySums(tree_rho_area[0], tree_value_area[0], tree_rho_value_area[0]);
    }
}
