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

// The estimator on `count` stratified points (an m x count/m pattern p) of source s.
// Returns (F, unblocked rays, rays above both horizons); `unoccluded` is the same estimate
// with every ray taken as unblocked (a control variate: no more rays).
vec3 estimate_form_factor(vec3 x, vec3 n_x, Source s, uint count, uint m, uint pattern, inout uint rays, out float unoccluded) {
    vec3 n_s = s.normal_area.xyz;
    float patch_area = s.normal_area.w / float(count);
    vec3 origin = offset_ray_origin(x, n_x);
    float sum = 0.0;
    float sum_unoccluded = 0.0;
    uint considered = 0u;
    uint unblocked = 0u;
    for (uint k = 0u; k < count; ++k) {
        vec3 y = sample_source(s, cmj_sample(k, m, count / m, pattern));
        vec3 w = y - x;
        float r2 = dot(w, w);
        w *= inversesqrt(r2);
        float cos_x = dot(n_x, w);
        float cos_y = -dot(n_s, w);
        if (cos_x <= 0.0 || cos_y <= 0.0) {
            continue;
        }
        considered++;
        float kernel = form_factor_mode() == FORM_FACTOR_DISC ? cos_x * cos_y / (PI * r2 + patch_area) : cos_x * cos_y / (PI * r2);
        sum_unoccluded += kernel;
        rays++;
        // End the shadow ray just off the source, on the receiver's side.
        if (trace_any(origin, offset_ray_origin(y, n_s))) {
            continue;
        }
        unblocked++;
        sum += kernel;
    }
    float f;
    if (form_factor_mode() == FORM_FACTOR_ANALYTIC) {
        float exact = lambert_form_factor(x, n_x, s);
        f = unblocked > 0u ? exact * float(unblocked) / float(considered) : 0.0;
        unoccluded = considered > 0u ? exact : 0.0;
    } else {
        f = sum * patch_area;
        unoccluded = sum_unoccluded * patch_area;
    }
    return vec3(f, float(unblocked), float(considered));
}

// --shadow-rays auto: how often a point whose 4 probe rays agree (all lit, all dark) is
// checked with the full count anyway. The check is what keeps the estimate unbiased where
// the probes missed a penumbra; where they did not, it adds nothing (see form_factor).
#define AUTO_CHECK_PROBABILITY 0.125

// Estimates F(x -> s) with frame.shadow_rays shadow rays to stratified points of s.
// Returns (F, unblocked fraction); `rays` counts the shadow rays traced.
//
// --shadow-rays auto: 4 probe rays first. Where they disagree (a penumbra) the full count
// (fewer for a source under 0.01 sr). Where they agree, the answer g is the exact
// unoccluded form factor (all lit) or 0 (all dark); and with probability P the full
// estimate f is made as well and the answer is g + (f - g) / P: the expectation is then
// the full estimator's whatever the probes saw (a Russian-roulette correction), so the
// penumbra edges the probes miss are not biased. Where the probes were right f = g
// exactly (in the lit case f is the control-variate form: the exact unoccluded value
// plus the estimate's blocked part), so the check adds no noise there.
vec2 form_factor(vec3 x, vec3 n_x, uint source_index, uint pattern, inout uint rays) {
    Source s = sources[source_index];
    // One-sided emitter: a receiver behind (or on) the source's plane gets nothing.
    if (dot(x - s.vertices[0].xyz, s.normal_area.xyz) <= 0.0) {
        return vec2(0.0);
    }
    uint count = frame.shadow_rays;
    uint m = frame.shadow_grid_m;
    float unoccluded;
    if (!adaptive_shadow_rays() || count <= 4u) {
        vec3 e = estimate_form_factor(x, n_x, s, count, m, pattern, rays, unoccluded);
        return vec2(e.x, e.z > 0.0 ? e.y / e.z : 0.0);
    }
    vec3 probe = estimate_form_factor(x, n_x, s, 4u, 2u, hash_combine(pattern, 0x4u), rays, unoccluded);
    bool lit = probe.z > 0.0 && probe.y == probe.z;
    bool dark = probe.y == 0.0;
    // The full count by the source's solid angle, all of it from 0.01 sr up.
    vec3 centre = vec3(0.0);
    for (uint i = 0u; i < s.vertex_count; ++i) {
        centre += s.vertices[i].xyz;
    }
    vec3 to = centre / float(s.vertex_count) - x;
    float solid_angle = s.normal_area.w * max(-dot(s.normal_area.xyz, normalize(to)), 0.0) / dot(to, to);
    count = clamp(uint(ceil(float(count) * min(solid_angle / 0.01, 1.0))), 4u, count);
    m = grid_columns(count);
    if (!lit && !dark) {
        vec3 e = estimate_form_factor(x, n_x, s, count, m, pattern, rays, unoccluded);
        return vec2(e.x, e.z > 0.0 ? e.y / e.z : 0.0);
    }
    float g = lit ? lambert_form_factor(x, n_x, s) : 0.0;
    vec2 answer = vec2(g, lit ? 1.0 : 0.0);
    float u = float(hash_combine(pattern, 0x5u) >> 8) * (1.0 / 16777216.0);
    if (u >= AUTO_CHECK_PROBABILITY) {
        return answer;
    }
    vec3 e = estimate_form_factor(x, n_x, s, count, m, pattern, rays, unoccluded);
    float f = lit && form_factor_mode() != FORM_FACTOR_ANALYTIC ? g + (e.x - unoccluded) : e.x;
    return vec2(g + (f - g) / AUTO_CHECK_PROBABILITY, e.z > 0.0 ? e.y / e.z : 0.0);
}

#endif
