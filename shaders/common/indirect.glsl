// The indirect component of pass 2 in its three variants (INDIRECT_MODE):
// face   - the paper's I_i = rho_i * R * sum U_j A_j / sum A_j, constant per face;
// gather - rho(x) * (G(x) + (R - 1) * sum U_j A_j / sum A_j), G(x) the irradiance from the
//          other surfaces' unshot radiosity, gathered with N cosine rays from x into pass 1's
//          interpolated U: the first indirect bounce traced, the rest from the energy factor;
// vertex - the same with G gathered once at every pass-1 sample point (camera-independent)
//          and interpolated over each face from its sample points.
// The face's own unshot radiosity is never added at x: it is the light the face reflects
// directly, which pass 2 computes exactly through the form factors.
#ifndef RADIORAY_INDIRECT_GLSL
#define RADIORAY_INDIRECT_GLSL
#include "features.glsl"
#include "scene_buffers.glsl"
#include "bvh.glsl"
#include "sampling.glsl"

// Pass 1's results, bound for the vertex and gather variants.
layout(std430, set = 0, binding = BINDING_SAMPLES) readonly buffer SampleBuffer { SamplePoint samples[]; };
// The unshot radiosity of each sample point (what it received, less what its face shot).
layout(std430, set = 0, binding = BINDING_SAMPLE_RADIOSITY) readonly buffer SampleUnshot { vec4 sample_unshot[]; };
#ifndef INDIRECT_GATHERS_VERTICES
// The first-bounce irradiance G gathered at each sample point (the vertex variant).
layout(std430, set = 0, binding = BINDING_STEP_IRRADIANCE) readonly buffer SampleGathered { vec4 sample_gathered[]; };
#endif
layout(std430, set = 0, binding = BINDING_FACES) readonly buffer FaceBuffer { Face faces[]; };

vec3 sample_value(uint s, bool gathered) {
#ifdef INDIRECT_GATHERS_VERTICES
    return sample_unshot[s].rgb;
#else
    return gathered ? sample_gathered[s].rgb : sample_unshot[s].rgb;
#endif
}

// Shepard (inverse squared distance) interpolation of a face's sample points at x: smooth,
// equal to a sample's value at the sample, and the same rule for polygons, triangles and
// the 8 points of a sphere.
vec3 interpolate_samples(uint face, vec3 x, bool gathered) {
    Face f = faces[face];
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (uint k = 0u; k < f.sample_count; ++k) {
        uint s = f.first_sample + k;
        vec3 d = samples[s].position.xyz - x;
        float d2 = dot(d, d);
        if (d2 == 0.0) {
            return sample_value(s, gathered);
        }
        sum += sample_value(s, gathered) / d2;
        weight += 1.0 / d2;
    }
    return weight > 0.0 ? sum / weight : vec3(0.0);
}

vec3 interpolated_unshot(uint face, vec3 x) {
    return interpolate_samples(face, x, false);
}

// G(x): the irradiance at x (normal n) from the unshot radiosity of what its cosine rays
// hit. Cosine-weighted rays make it the mean of the U they find.
vec3 gather_unshot(vec3 x, vec3 n, uint count, uint pattern, inout uint rays) {
    uint m = uint(sqrt(float(count)));
    while (m > 1u && count % m != 0u) {
        m--;
    }
    vec3 origin = offset_ray_origin(x, n);
    vec3 gathered = vec3(0.0);
    for (uint k = 0u; k < count; ++k) {
        vec3 d = sample_cosine_hemisphere(n, cmj_sample(k, m, count / m, pattern));
        rays++;
        Hit hit;
        if (trace_closest(origin, d, 3.0e38, hit)) {
            gathered += interpolated_unshot(primitives[hit.prim].face, origin + hit.t * d);
        }
    }
    return gathered / float(count);
}

#ifndef INDIRECT_GATHERS_VERTICES
// The indirect component at diffuse point x (normal n) of face `face`, for reflectance rho
// (the texel's) on a face of mean reflectance albedo.
vec3 indirect_at(uint face, vec3 x, vec3 n, vec3 rho, vec3 albedo, uint pattern, inout uint rays) {
    if (indirect_mode() == INDIRECT_VERTEX) {
        return rho * (interpolate_samples(face, x, true) + frame.indirect_scale.rgb);
    }
    if (indirect_mode() == INDIRECT_GATHER) {
        return rho * (gather_unshot(x, n, max(frame.gather_rays, 1u), pattern, rays) + frame.indirect_scale.rgb);
    }
    // The per-face component was computed with the face's mean reflectance.
    return indirect_component[face].rgb * rho / max(albedo, vec3(1e-6));
}
#endif

#endif
