// The caustic map (src/radiosity/caustics.rs): photons that reached a diffuse surface
// straight from a mirror or glass, kept as points. Pass 1 writes one record per such
// photon; the host gives each a kernel radius from its neighbours and files them in a
// hash grid; pass 2 sums, at a visible diffuse point, the kernels of the photons on the
// same side of a surface that cover it. Each photon's kernel integrates to its power, so
// the map moves no watt, it only keeps a caustic where it landed.
#ifndef RADIORAY_CAUSTICS_GLSL
#define RADIORAY_CAUSTICS_GLSL
#include "layout.glsl"

// A unit vector in 32 bits (octahedral, 16-bit snorm each); caustics.rs unpacks it.
uint pack_unit_normal(vec3 n) {
    vec2 p = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    if (n.z < 0.0) {
        p = (1.0 - abs(p.yx)) * vec2(p.x >= 0.0 ? 1.0 : -1.0, p.y >= 0.0 ? 1.0 : -1.0);
    }
    return packSnorm2x16(p);
}

vec3 unpack_unit_normal(uint bits) {
    vec2 p = unpackSnorm2x16(bits);
    vec3 n = vec3(p, 1.0 - abs(p.x) - abs(p.y));
    float t = max(-n.z, 0.0);
    n.xy += vec2(n.x >= 0.0 ? -t : t, n.y >= 0.0 ? -t : t);
    return normalize(n);
}

#ifdef CAUSTIC_MAP_READER
#include "sampling.glsl"
layout(std430, set = 0, binding = BINDING_CAUSTIC_CELLS) readonly buffer CausticCellBuffer {
    CausticGrid caustic_grid;
    CausticCell caustic_cells[];
};
layout(std430, set = 0, binding = BINDING_CAUSTIC_PHOTONS) readonly buffer CausticPhotonBuffer { CausticPhoton caustic_photons[]; };

// A photon counts at x only on a surface side whose normal is within ~26 degrees of its own
// (a floor's photons never light the wall it meets, nor a sheet's other side).
const float CAUSTIC_NORMAL_COS = 0.9;

uint caustic_hash(ivec3 c) {
    return uint(c.x) * 73856093u ^ uint(c.y) * 19349663u ^ uint(c.z) * 83492791u;
}

// The caustic irradiance (W m^-2) at x, normal n on the side the viewer sees: every
// photon of x's cell (each is filed in every cell its kernel reaches) whose kernel covers
// x, K(t) = 2 / (pi r^2) (1 - t^2), t = distance / r, which integrates to 1 over the disc.
vec3 caustic_irradiance(vec3 x, vec3 n) {
    CausticGrid g = caustic_grid;
    if (g.photons == 0u) {
        return vec3(0.0);
    }
    ivec3 c = ivec3(floor(x / g.cell));
    uint slot = caustic_hash(c) & g.mask;
    // Linear probing: the table is at most half full, so an absent cell ends at an empty
    // entry within a few steps; the bound only guards against a malformed table.
    for (uint probe = 0u; probe <= g.mask; ++probe) {
        CausticCell cell = caustic_cells[slot];
        if (cell.count == 0u) {
            return vec3(0.0);
        }
        if (all(equal(cell.key.xyz, c))) {
            vec3 sum = vec3(0.0);
            for (uint i = cell.first; i < cell.first + cell.count; ++i) {
                CausticPhoton p = caustic_photons[i];
                vec3 d = x - p.position_radius.xyz;
                float r2 = p.position_radius.w * p.position_radius.w;
                float t2 = dot(d, d) / r2;
                if (t2 < 1.0 && dot(unpack_unit_normal(floatBitsToUint(p.power_normal.w)), n) > CAUSTIC_NORMAL_COS) {
                    sum += p.power_normal.rgb * ((2.0 / PI) * (1.0 - t2) / r2);
                }
            }
            return sum;
        }
        slot = (slot + 1u) & g.mask;
    }
    return vec3(0.0);
}
#endif

#endif
