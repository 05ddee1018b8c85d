// Ray-traced point-to-polygon form factors F(x -> s) (Wallace, Elmquist & Haines 1989),
// shared by pass 1 and pass 2. The estimator is the FORM_FACTOR specialization constant.
// Receiver x with unit normal n_x; source s with unit normal n_s, area A_s, emitting
// from its front side only.
#ifndef RADIORAY_FORM_FACTOR_GLSL
#define RADIORAY_FORM_FACTOR_GLSL
#include "features.glsl"
#include "sampling.glsl"
#include "bvh.glsl"

// Lambert's contour formula for the unoccluded form factor of a polygon, clipped first
// to the receiver's upper hemisphere:  F = 1/(2 pi) * sum_i gamma_i (n_x . u_i).
float lambert_form_factor(vec3 x, vec3 n_x, Source s) {
    vec3 clipped[MAX_SOURCE_VERTICES + 1];
    uint count = 0u;
    uint n = s.vertex_count;
    // Sutherland-Hodgman against the plane through x with normal n_x.
    for (uint i = 0u; i < n; ++i) {
        vec3 a = s.vertices[i].xyz - x;
        vec3 b = s.vertices[(i + 1u) % n].xyz - x;
        float da = dot(a, n_x);
        float db = dot(b, n_x);
        if (da > 0.0) {
            clipped[count++] = a;
        }
        if ((da > 0.0) != (db > 0.0)) {
            float t = da / (da - db);
            clipped[count++] = a + t * (b - a);
        }
    }
    float sum = 0.0;
    for (uint i = 0u; i < count; ++i) {
        vec3 r0 = clipped[i];
        vec3 r1 = clipped[(i + 1u) % count];
        vec3 c = cross(r0, r1);
        float len = length(c);
        if (len > 0.0) {
            // atan2(|r0 x r1|, r0 . r1) is the angle between them, accurate for short edges.
            sum += atan(len, dot(r0, r1)) * dot(n_x, c) / len;
        }
    }
    return abs(sum) / (2.0 * PI);
}

// The point of sample k of the source's stratified pattern p.
vec3 source_sample_point(Source s, uint k, uint p) {
    return sample_source(s, cmj_sample(k, frame.shadow_grid_m, frame.shadow_grid_n, p));
}

// Estimates F(x -> s) with frame.shadow_rays shadow rays to stratified points of s.
// Returns (F, unblocked fraction); `rays` counts the shadow rays traced.
vec2 form_factor(vec3 x, vec3 n_x, uint source_index, uint pattern, inout uint rays) {
    Source s = sources[source_index];
    vec3 n_s = s.normal_area.xyz;
    float area = s.normal_area.w;
    // One-sided emitter: a receiver behind (or on) the source's plane gets nothing.
    if (dot(x - s.vertices[0].xyz, n_s) <= 0.0) {
        return vec2(0.0);
    }
    uint count = frame.shadow_rays;
    float patch_area = area / float(count);
    vec3 origin = offset_ray_origin(x, n_x);
    float sum = 0.0;
    uint considered = 0u;
    uint unblocked = 0u;
    for (uint k = 0u; k < count; ++k) {
        vec3 y = source_sample_point(s, k, pattern);
        vec3 w = y - x;
        float r2 = dot(w, w);
        w *= inversesqrt(r2);
        float cos_x = dot(n_x, w);
        float cos_y = -dot(n_s, w);
        if (cos_x <= 0.0 || cos_y <= 0.0) {
            continue;
        }
        considered++;
        rays++;
        // End the shadow ray just off the source, on the receiver's side.
        if (trace_any(origin, offset_ray_origin(y, n_s))) {
            continue;
        }
        unblocked++;
        if (form_factor_mode() == FORM_FACTOR_AREA) {
            sum += cos_x * cos_y / (PI * r2);
        } else if (form_factor_mode() == FORM_FACTOR_DISC) {
            sum += cos_x * cos_y / (PI * r2 + patch_area);
        }
    }
    float visible = considered > 0u ? float(unblocked) / float(considered) : 0.0;
    float f;
    if (form_factor_mode() == FORM_FACTOR_ANALYTIC) {
        f = unblocked > 0u ? lambert_form_factor(x, n_x, s) * visible : 0.0;
    } else {
        f = sum * patch_area;
    }
    return vec2(f, visible);
}

#endif
