// --indirect adaptive: pass 1's photons as a model of the light leaving every patch,
// corrected where it is wrong (../shared/DESIGN.md §6, src/radiosity/model.rs).
//
// From a visible diffuse point x, cosine-weighted gather paths. At each diffuse hit y the
// path adds the model's radiosity M = rho(y) (E_model(y) [+ caustic map]), no new rays; then,
// with probability p (the patch's, from pass 1), it goes on to the unbiased estimate F of
// what y reflects, adding (F - M) / p: F's direct light by one shadow ray per source and
// point light, and F's indirect light the same way one hit further on. Its expectation is
// F's whatever the model: frames and samples average to the true image.
//
// What pass 2 counts already is taken off where the path finds it: at the lit side of a
// source face, the radiosity B_s its form factors gave the vertex before (straight on), or
// that the caustic map gave it (through mirrors and glass). So the sources' light keeps its
// low-noise form factors, and a B_s that pass 1 got wrong is corrected, not counted twice.
// The caustic map is read only where the scene has point lights, whose light through glass
// no path finds; it is not corrected, the one part that stays pass 1's. Without point
// lights the paths find the caustics themselves, and the estimate is unbiased throughout.
#ifndef RADIORAY_ADAPTIVE_GLSL
#define RADIORAY_ADAPTIVE_GLSL
#include "direct_light.glsl"
#include "materials.glsl"
#include "texture.glsl"
#include "patches.glsl"

layout(std430, set = 0, binding = BINDING_PATCH_MODEL) readonly buffer PatchModelBuffer { PatchModel patch_model[]; };

// Hits a gather path may take, and corrections (F in place of M) it may make. Past the
// latter the model ends the path: p^8 of the paths, under 10^-4 of them where p < 0.3.
#define ADAPTIVE_MAX_SEGMENTS 24u
#define ADAPTIVE_MAX_CORRECTIONS 8u

const vec3 ADAPTIVE_LUMINANCE = vec3(0.2126, 0.7152, 0.0722);

// F's direct light at a gather hit y: one shadow ray per source (model.rs's F_SHADOW_RAYS),
// the own face skipped as pass 2 skips it. With area sampling, the exact unoccluded form
// factor (Lambert's) plus the ray's blocked part: unbiased, and exact where the ray is not
// blocked, so a point near a bright source gets no 1/r^2 spike from one sample.
vec3 gather_hit_direct(vec3 y, vec3 n, uint own_face, uint pattern, inout uint rays) {
    vec3 sum = point_light_irradiance(y, n, rays);
    if (!has_area_lights()) {
        return sum;
    }
    for (uint s = 0u; s < frame.source_count; ++s) {
        if (sources[s].face == own_face || dot(y - sources[s].vertices[0].xyz, sources[s].normal_area.xyz) <= 0.0) {
            continue;
        }
        float unoccluded;
        Source source = sources[s];
        vec3 f = estimate_form_factor(y, n, source, 1u, 1u, hash_combine(pattern, s + 1u), rays, unoccluded);
        float value = form_factor_mode() == FORM_FACTOR_AREA ? lambert_form_factor(y, n, source) + f.x - unoccluded : f.x;
        sum += source.radiosity.rgb * value;
    }
    return sum;
}

// The irradiance at x (normal n) from all but the sources' direct light: the caustic map
// at x, and `count` gather paths (the first directions stratified by `pattern`).
vec3 adaptive_irradiance(vec3 x, vec3 n, uint count, uint pattern, inout uint rays) {
    uint m = grid_columns(count);
    vec3 total = vec3(0.0);
    for (uint k = 0u; k < count; ++k) {
        uint rng = hash_combine(pattern, k + 0x27d4eb2fu);
        vec3 origin = offset_ray_origin(x, n);
        vec3 d = sample_cosine_hemisphere(n, cmj_sample(k, m, count / m, pattern));
        vec3 w = vec3(1.0);
        uint corrections = 0u;
        // Whether the segment leaves a diffuse vertex (whose form factors counted B_s).
        bool straight = true;
        for (uint segment = 0u; segment < ADAPTIVE_MAX_SEGMENTS; ++segment) {
            rays++;
            Hit hit;
            if (!trace_closest(origin, d, 3.0e38, hit)) {
                break;
            }
            Primitive prim = primitives[hit.prim];
            Material mat = materials[prim.material];
            vec3 y = origin + hit.t * d;
            vec3 n_geo = primitive_normal(prim, y);
            bool front = dot(n_geo, d) < 0.0;
            vec3 n_y = front ? n_geo : -n_geo;
            PatchModel model = patch_model[2u * patch_at(prim, y) + (front ? 0u : 1u)];
            vec3 kd = diffuse_reflectance(prim, mat, y);
            vec3 emitted = front ? PI * mat.emission.rgb : vec3(0.0);
            vec3 counted = straight || has_point_lights() ? model.shot.rgb : vec3(0.0);
            vec3 caustic = has_point_lights() ? caustic_irradiance(y, n_y) : vec3(0.0);
            total += w * (emitted - counted + kd * (model.irradiance.rgb + caustic));

            // One lobe goes on, chosen by its share of the reflectance (luminance).
            vec3 ks = has_mirrors() ? mat.mirror.rgb : vec3(0.0);
            vec3 kt = has_refraction() ? mat.transmission.rgb : vec3(0.0);
            float pd = dot(kd, ADAPTIVE_LUMINANCE);
            float ps = dot(ks, ADAPTIVE_LUMINANCE);
            float pt = dot(kt, ADAPTIVE_LUMINANCE);
            float lobes = pd + ps + pt;
            if (!(lobes > 0.0)) {
                break;
            }
            float pick = random_float(rng) * lobes;
            if (pick < pd) {
                // The correction: with probability p, F - M in place of nothing. M's
                // caustic part is also F's, so only the rest differs.
                float p = corrections < ADAPTIVE_MAX_CORRECTIONS ? model.irradiance.w : 0.0;
                if (!(random_float(rng) < p)) {
                    break;
                }
                corrections++;
                w *= kd * (lobes / (pd * p));
                vec3 direct = gather_hit_direct(y, n_y, prim.face, hash_combine(rng, segment + 0x9e3779b9u), rays);
                total += w * (direct - model.irradiance.rgb);
                origin = offset_ray_origin(y, n_y);
                d = sample_cosine_hemisphere(n_y, vec2(random_float(rng), random_float(rng)));
                straight = true;
            } else if (pick < pd + ps) {
                straight = false;
                w *= ks * (lobes / ps);
                d = reflect(d, n_y);
                origin = offset_ray_origin(y, n_y);
            } else {
                straight = false;
                w *= kt * (lobes / pt);
                float eta = front ? 1.0 / mat.transmission.w : mat.transmission.w;
                bool reflected = dielectric_scatter(d, n_y, eta, random_float(rng));
                origin = offset_ray_origin(y, reflected ? n_y : -n_y);
                if (!reflected) {
                    // Radiance into another medium scales by eta^2, as pass 2's camera rays.
                    w *= eta * eta;
                }
            }
        }
    }
    return (has_point_lights() ? caustic_irradiance(x, n) : vec3(0.0)) + total / float(count);
}

#endif
