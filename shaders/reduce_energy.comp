#version 460
// The energy-reduction kernel, in two forms.
// PHOTON_INDIRECT (`face`, the default): every face's indirect irradiance per side from the
//   photons' bins: what landed after the direct light (first bounce + later flights), plus
//   the power-iteration tail q / (1 - q) times the last flight's arrivals, over the area.
//   `beyond_first` leaves out the first bounce, which `gather` and `vertex` trace.
// FACES / PARTIALS / INDIRECT (`paper`, the seed paper's literal formula): three sums over
//   every face, sum rho_i A_i, sum A_i and sum U_i A_i (U the unshot radiosity of both
//   sides), as a fixed-shape tree in shared memory per workgroup, then further dispatches
//   over the partials until one is left; then ambient = R sum U A / sum A on both sides.
// Deterministic: never float atomics, so the bits do not depend on scheduling.
layout(local_size_x = 256) in;

#include "common/layout.glsl"

layout(std430, set = 0, binding = BINDING_INDIRECT) buffer IndirectBuffer { FaceIndirect face_indirect[]; };
layout(std430, set = 0, binding = BINDING_SAMPLE_RADIOSITY) readonly buffer SampleRadiosity { vec4 sample_radiosity[]; };
layout(std430, set = 0, binding = BINDING_FACES) readonly buffer FaceBuffer { Face faces[]; };
layout(std430, set = 0, binding = BINDING_PARTIALS) buffer PartialBuffer { EnergySums partials[]; };
layout(std430, set = 0, binding = BINDING_PHOTON_BINS) readonly buffer PhotonBins { uint bins[]; };
layout(push_constant) uniform ReduceConstants { ReduceParams params; };

shared vec4 tree_rho_area[REDUCE_WORKGROUP];
shared vec4 tree_value_area[REDUCE_WORKGROUP];
shared vec4 tree_rho_value_area[REDUCE_WORKGROUP];

// The face's unshot radiosity, both sides: the mean of its sample points, less what it shot.
vec3 face_unshot(Face f) {
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < f.sample_count; ++k) {
        uint s = f.first_sample + k;
        sum += sample_radiosity[2u * s].rgb + sample_radiosity[2u * s + 1u].rgb;
    }
    vec3 mean = f.sample_count > 0u ? sum / float(f.sample_count) : vec3(0.0);
    return mean - f.shot.rgb;
}

// A (face, side, class) bin as W (rgb), from its three 64-bit fixed-point sums.
vec3 bin_power(uint face, uint side, uint cls) {
    uint w = ((face * 2u + side) * PHOTON_CLASSES + cls) * 6u;
    vec3 units = vec3(float(bins[w]) + float(bins[w + 1u]) * 4294967296.0,
                      float(bins[w + 2u]) + float(bins[w + 3u]) * 4294967296.0,
                      float(bins[w + 4u]) + float(bins[w + 5u]) * 4294967296.0);
    return units * params.photon_unit.rgb;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint l = gl_LocalInvocationID.x;
    if (params.mode == REDUCE_PHOTON_INDIRECT) {
        if (i < params.count) {
            float area = faces[i].rho_area.w;
            float inv_area = area > 0.0 ? 1.0 / area : 0.0;
            FaceIndirect result;
            for (uint side = 0u; side < 2u; ++side) {
                vec3 first = bin_power(i, side, PHOTON_FIRST_BOUNCE);
                vec3 beyond = bin_power(i, side, PHOTON_LATER) + params.ambient.rgb * bin_power(i, side, PHOTON_LAST_FLIGHT);
                result.total[side] = vec4((first + beyond) * inv_area, 0.0);
                result.beyond_first[side] = vec4(beyond * inv_area, 0.0);
            }
            face_indirect[i] = result;
        }
        return;
    }
    if (params.mode == REDUCE_INDIRECT) {
        if (i < params.count) {
            vec4 a = vec4(params.ambient.rgb, 0.0);
            face_indirect[i] = FaceIndirect(vec4[2](a, a), vec4[2](a, a));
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
            vec3 x = face_unshot(f);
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
