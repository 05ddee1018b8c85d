#version 460
// Pass 1's photons: the energy of the indirect component. A shooter's power leaves in
// params.photon_count photons (stratified points of the source, cosine directions; a point
// light's uniform directions) that follow the light through the scene: flight 1 is the
// light's own, each diffuse bounce (cosine on the side it landed on, power times rho) starts
// the next flight, mirrors and glass carry a photon on within its flight (reflect, refract
// with Fresnel). After PHOTON_FLIGHTS flights a photon goes on by Russian roulette; after
// PHOTON_MAX_FLIGHTS what is still travelling is counted IN_FLIGHT and the reduction closes
// it with a power-iteration tail. Every arrival is binned per (face, side, class). Every
// watt is accounted for: emitted = absorbed + escaped + passed + in flight + capped +
// roulette lost - roulette gained, measured, not forced (the lobe choice is random, so with
// mixed materials the balance holds in expectation; with single-lobe materials exactly).
//
// The kill rule: a photon that lands straight from its shooter on the front (shooting
// side) of a source surface that shoots at a later step does not go on diffusely: that
// source shoots the light it reflects itself (pass 1's vertex radiosity gives it).
//
// Deterministic: the bins are 64-bit fixed-point sums added with integer atomics, exact
// whatever the order the photons arrive in. Every arrival after the direct light is also
// binned per patch and side (common/patches.glsl), after the specials, except a photon
// that lands on a diffuse surface straight from a mirror or glass in the light's own
// flight: that caustic photon is written as a point to its slot of the caustic records
// (common/caustics.glsl; one slot per photon, so the records do not depend on the order
// either), and the host files it in the caustic map. The direct light is binned per patch
// as well, apart (PATCH_DIRECT), for the model `--indirect adaptive` corrects.
layout(local_size_x = 64) in;

#include "common/features.glsl"
#include "common/scene_buffers.glsl"
#include "common/bvh.glsl"
#include "common/sampling.glsl"
#include "common/materials.glsl"
#include "common/patches.glsl"
#include "common/caustics.glsl"

layout(std430, set = 0, binding = BINDING_FACES) readonly buffer FaceBuffer { Face faces[]; };
layout(std430, set = 0, binding = BINDING_PHOTON_BINS) buffer PhotonBins { uint bins[]; };
layout(std430, set = 0, binding = BINDING_CAUSTIC_RECORDS) buffer CausticRecords { CausticRecord caustic_records[]; };
layout(push_constant) uniform PhotonConstants { PhotonParams params; };

const vec3 LUMINANCE = vec3(0.2126, 0.7152, 0.0722);

// Adds v >= 0 fixed-point units (< 2^52) to the 64-bit sum at bins[word], bins[word + 1].
// The low word's wrap carries into the high word; both are integer additions, so the
// final pair is the exact sum in any order.
void add_fixed(uint word, float v) {
    if (!(v >= 1.0)) {
        return;  // zero, below one unit, or NaN
    }
    float high_part = floor(v * (1.0 / 4294967296.0));
    uint high = uint(high_part);
    // Exact: v has 24 significant bits and v - high * 2^32 is a multiple of its ulp.
    uint low = uint(v - high_part * 4294967296.0);
    uint old = atomicAdd(bins[word], low);
    uint carry = old + low < old ? 1u : 0u;
    if (high + carry != 0u) {
        atomicAdd(bins[word + 1u], high + carry);
    }
}

void deposit(uint word, vec3 power) {
    vec3 v = power * params.fixed_scale.rgb;
    add_fixed(word, v.r);
    add_fixed(word + 2u, v.g);
    add_fixed(word + 4u, v.b);
}

// The second moment of the deposits (PATCH_SQUARES): each deposit's fixed-point value
// squared, times PATCH_SQUARE_SCALE (2^-48) so a sum of 2^20 deposits of 2^32 units stays
// far below 2^64. Pass 1's predicted error of each patch comes from it (--stats).
void deposit_square(uint word, vec3 power) {
    vec3 v = power * params.fixed_scale.rgb;
    vec3 s = v * v * PATCH_SQUARE_SCALE;
    add_fixed(word, s.r);
    add_fixed(word + 2u, s.g);
    add_fixed(word + 4u, s.b);
}

uint bin_word(uint face, uint side, uint cls) {
    return ((face * 2u + side) * PHOTON_CLASSES + cls) * 6u;
}

uint special_word(uint special) {
    return (uint(faces.length()) * 2u * PHOTON_CLASSES + special) * 6u;
}

uint patch_word(uint p, uint side, uint cls) {
    return special_word(PHOTON_SPECIALS) + ((p * 2u + side) * PATCH_CLASSES + cls) * 6u;
}

// The photon's own totals (EMITTED, ESCAPED, ...), summed in registers and added to the
// bins once when it ends: every photon adds to the same few totals, and an atomic per
// arrival on them is what the lanes would queue on.
vec3 totals[PHOTON_SPECIALS];

void main() {
    uint k = params.first_photon + gl_GlobalInvocationID.x;
    if (k >= params.photon_count) {
        return;
    }
    for (uint i = 0u; i < PHOTON_SPECIALS; ++i) {
        totals[i] = vec3(0.0);
    }
    uint base = hash_combine(seed_stream(params.seed, STREAM_PHOTONS), params.step + 1u);
    uint m = grid_columns(params.photon_count);
    uint n = params.photon_count / m;
    vec2 u_dir = cmj_sample(k, m, n, hash_combine(base, 2u));
    vec3 origin;
    vec3 direction;
    vec3 power;
    if ((params.shooter & POINT_LIGHT_BIT) != 0u) {
        PointLight light = point_lights[params.shooter & ~POINT_LIGHT_BIT];
        origin = light.position.xyz;
        direction = sample_sphere(u_dir);
        power = light.intensity.rgb * (4.0 * PI / float(params.photon_count));
    } else {
        Source s = sources[params.shooter];
        vec3 n_s = s.normal_area.xyz;
        // Positions are walked in another order than directions, so their strata are not paired.
        uint k_pos = cmj_permute(k, params.photon_count, hash_combine(base, 3u));
        vec3 y = sample_source(s, cmj_sample(k_pos, m, n, hash_combine(base, 1u)));
        origin = offset_ray_origin(y, n_s);
        direction = sample_cosine_hemisphere(n_s, u_dir);
        power = s.radiosity.rgb * (s.normal_area.w / float(params.photon_count));
    }
    totals[PHOTON_EMITTED] = power;
    bool lost = (params.flags & PHOTON_FLAG_DROP_ONE) != 0u && k == 0u;  // fault injection (tests)
    uint rng = hash_combine(base, k + 0x9e3779b9u);
    uint flight = 1u;
    bool specular = false;
    // This photon's caustic slot, until a caustic landing fills it (one per photon).
    uint caustic_slot = params.caustic_first + k;
    bool caustic_free = caustic_slot < params.caustic_slots;
    uint end = PHOTON_CAPPED;  // how the photon's travel ends; the cap unless it ends earlier
    for (uint segment = 0u; segment < PHOTON_MAX_SEGMENTS && !lost; ++segment) {
        Hit hit;
        if (!trace_closest(origin, direction, 3.0e38, hit)) {
            end = PHOTON_ESCAPED;
            break;
        }
        Primitive prim = primitives[hit.prim];
        Material mat = materials[prim.material];
        vec3 x = origin + hit.t * direction;
        vec3 n_geo = primitive_normal(prim, x);
        bool front = dot(n_geo, direction) < 0.0;
        uint side = front ? 0u : 1u;
        vec3 n = front ? n_geo : -n_geo;
        uint face = prim.face;

        bool direct = flight == 1u && !specular;
        bool first_bounce = flight == 2u && !specular && (params.flags & PHOTON_FLAG_VERTEX_STEP) != 0u;
        deposit(bin_word(face, side, direct ? PHOTON_DIRECT : (first_bounce ? PHOTON_FIRST_BOUNCE : PHOTON_LATER)), power);
        uint cell = patch_at(prim, x);
        bool caustic = caustic_free && flight == 1u && specular && any(greaterThan(mat.diffuse.rgb, vec3(0.0)));
        if (caustic) {
            caustic_records[caustic_slot] = CausticRecord(vec4(x, uintBitsToFloat(pack_unit_normal(n))),
                                                          vec4(power, uintBitsToFloat(2u * cell + side)));
            caustic_free = false;
        } else if (!direct) {
            deposit(patch_word(cell, side, PATCH_INDIRECT), power);
            deposit_square(patch_word(cell, side, PATCH_SQUARES), power);
        } else {
            // The direct light per patch: only `--indirect adaptive`'s model reads it.
            deposit(patch_word(cell, side, PATCH_DIRECT), power);
            deposit_square(patch_word(cell, side, PATCH_DIRECT_SQUARES), power);
        }
        if (flight == PHOTON_MAX_FLIGHTS) {
            deposit(bin_word(face, side, PHOTON_LAST_FLIGHT), power);
            deposit(patch_word(cell, side, PATCH_LAST_FLIGHT), power);
            deposit_square(patch_word(cell, side, PATCH_LAST_SQUARES), power);
        }
        // The tail's q from the last flights every photon travels (no roulette noise).
        if (flight == PHOTON_FLIGHTS) {
            totals[PHOTON_FLIGHT_LAST] += power;
        } else if (flight + 1u == PHOTON_FLIGHTS) {
            totals[PHOTON_FLIGHT_BEFORE_LAST] += power;
        }

        vec3 kd = mat.albedo.rgb;
        vec3 ks = has_mirrors() ? mat.mirror.rgb : vec3(0.0);
        vec3 kt = has_refraction() ? mat.transmission.rgb : vec3(0.0);
        totals[PHOTON_ABSORBED] += power * max(vec3(1.0) - kd - ks - kt, vec3(0.0));
        float pd = dot(kd, LUMINANCE);
        float ps = dot(ks, LUMINANCE);
        float pt = dot(kt, LUMINANCE);
        float total = pd + ps + pt;
        if (!(total > 0.0)) {
            end = PHOTON_ABSORBED;  // all absorbed (counted above)
            power = vec3(0.0);
            break;
        }
        float pick = random_float(rng) * total;
        if (pick < pd) {
            vec3 carried = power * kd * (total / pd);
            Face f = faces[face];
            if (direct && f.shoot_step != NEVER_SHOT && f.shoot_step > params.step && side == f.shoot_side) {
                end = PHOTON_PASSED;
                power = carried;
                break;
            }
            if (flight == PHOTON_MAX_FLIGHTS) {
                end = PHOTON_IN_FLIGHT;
                power = carried;
                break;
            }
            if (flight >= PHOTON_FLIGHTS) {
                // Russian roulette: survive with the reflected share of the strongest
                // channel, carrying the power it had (unbiased; both sides measured).
                float survive = clamp(max(carried.r, max(carried.g, carried.b)) / max(power.r, max(power.g, power.b)), 0.0, 1.0);
                if (!(random_float(rng) < survive)) {
                    end = PHOTON_ROULETTE_LOST;
                    power = carried;
                    break;
                }
                vec3 boosted = carried / survive;
                totals[PHOTON_ROULETTE_GAINED] += boosted - carried;
                carried = boosted;
            }
            direction = sample_cosine_hemisphere(n, vec2(random_float(rng), random_float(rng)));
            origin = offset_ray_origin(x, n);
            power = carried;
            flight++;
        } else if (pick < pd + ps) {
            direction = reflect(direction, n);
            origin = offset_ray_origin(x, n);
            power *= ks * (total / ps);
            specular = true;
        } else {
            float eta = front ? 1.0 / mat.transmission.w : mat.transmission.w;
            // Power, not radiance: no eta^2 here.
            bool reflected = dielectric_scatter(direction, n, eta, random_float(rng));
            origin = offset_ray_origin(x, reflected ? n : -n);
            power *= kt * (total / pt);
            specular = true;
        }
    }
    if (lost) {
        // The lost photon's power was shot but lands nowhere: only EMITTED records it.
        deposit(special_word(PHOTON_EMITTED), totals[PHOTON_EMITTED]);
        return;
    }
    totals[end] += power;
    for (uint i = 0u; i < PHOTON_SPECIALS; ++i) {
        deposit(special_word(i), totals[i]);
    }
}
