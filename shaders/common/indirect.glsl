// The indirect component of pass 2 in its variants (INDIRECT_MODE), all per side: the
// side of a face a ray sees is its own surface (a wall lit on one side is dark on the other).
// face   - constant per face and side (the paper's idea), from pass 1's photons: the
//          irradiance that lands after the direct light, tail included (`paper` and
//          `none` are this code with another buffer: the global ambient, or zero);
// gather - rho(x) * (G(x) + beyond_first), G(x) the first bounce traced from x with N
//          cosine rays into pass 1's interpolated unshot radiosity of the side each ray
//          hits, beyond_first the photons' later bounces of x's face and side;
// vertex - the same with G gathered once at every pass-1 sample point and side
//          (camera-independent) and interpolated over each face from its sample points;
// patch  - what `face` holds, per patch of the face's grid (src/radiosity/patches.rs),
//          blended bilinearly between the cells around x; on a mesh cluster's triangle
//          (src/resident/clusters.rs), the clusters' term at its three nodes, blended
//          barycentrically (continuous across the clusters of one mesh); plus the caustic
//          map's photons that cover x (caustics.glsl), which the patches do not hold;
// adaptive - gather paths that add `patch`'s model (direct light too) at every hit and
//          correct it there with the patch's probability (adaptive.glsl): unbiased.
// A face's own unshot radiosity is never added at x: it is the light the face reflects
// directly, which pass 2 computes exactly through the form factors.
#ifndef RADIORAY_INDIRECT_GLSL
#define RADIORAY_INDIRECT_GLSL
#include "features.glsl"
#include "scene_buffers.glsl"
#include "bvh.glsl"
#include "sampling.glsl"

// Pass 1's results, bound for the vertex and gather variants.
layout(std430, set = 0, binding = BINDING_SAMPLES) readonly buffer SampleBuffer { SamplePoint samples[]; };
// The unshot radiosity of each sample point and side (index 2 point + side).
layout(std430, set = 0, binding = BINDING_SAMPLE_RADIOSITY) readonly buffer SampleUnshot { vec4 sample_unshot[]; };
#ifndef INDIRECT_GATHERS_VERTICES
// The first-bounce irradiance G gathered at each sample point and side (the vertex variant).
layout(std430, set = 0, binding = BINDING_SAMPLE_GATHERED) readonly buffer SampleGathered { vec4 sample_gathered[]; };
#endif
layout(std430, set = 0, binding = BINDING_FACES) readonly buffer FaceBuffer { Face faces[]; };

vec3 sample_value(uint s, uint side, bool gathered) {
#ifdef INDIRECT_GATHERS_VERTICES
    return sample_unshot[2u * s + side].rgb;
#else
    return gathered ? sample_gathered[2u * s + side].rgb : sample_unshot[2u * s + side].rgb;
#endif
}

// Shepard (inverse squared distance) interpolation of one side of a face's sample points
// at x: smooth, equal to a sample's value at the sample, and the same rule for polygons,
// triangles and the 8 points of a sphere.
vec3 interpolate_samples(uint face, uint side, vec3 x, bool gathered) {
    Face f = faces[face];
    vec3 sum = vec3(0.0);
    float weight = 0.0;
    for (uint k = 0u; k < f.sample_count; ++k) {
        uint s = f.first_sample + k;
        vec3 d = samples[s].position.xyz - x;
        float d2 = dot(d, d);
        if (d2 == 0.0) {
            return sample_value(s, side, gathered);
        }
        sum += sample_value(s, side, gathered) / d2;
        weight += 1.0 / d2;
    }
    return weight > 0.0 ? sum / weight : vec3(0.0);
}

// G(x): the irradiance at x (normal n) from the unshot radiosity of what its cosine rays
// hit, on the side they hit. Cosine-weighted rays make it the mean of the U they find.
vec3 gather_unshot(vec3 x, vec3 n, uint count, uint pattern, inout uint rays) {
    uint m = grid_columns(count);
    vec3 origin = offset_ray_origin(x, n);
    vec3 gathered = vec3(0.0);
    for (uint k = 0u; k < count; ++k) {
        vec3 d = sample_cosine_hemisphere(n, cmj_sample(k, m, count / m, pattern));
        rays++;
        Hit hit;
        if (trace_closest(origin, d, 3.0e38, hit)) {
            Primitive prim = primitives[hit.prim];
            vec3 y = origin + hit.t * d;
            uint side = dot(primitive_normal(prim, y), d) < 0.0 ? 0u : 1u;
            gathered += interpolate_samples(prim.face, side, y, false);
        }
    }
    return gathered / float(count);
}

#ifndef INDIRECT_GATHERS_VERTICES
#include "patches.glsl"
#define CAUSTIC_MAP_READER
#include "caustics.glsl"
#include "adaptive.glsl"
layout(std430, set = 0, binding = BINDING_PATCH_INDIRECT) readonly buffer PatchIndirectBuffer { PatchIndirect patch_indirect[]; };

// The indirect irradiance at x on `side` of the face of `prim` from its patches: the
// bilinear blend of the 2 x 2 cells whose centres surround x, powers over areas (a cell
// the face only grazes weighs by the little area it has; at the border the edge cells
// carry on). In a cell with a cut link (something stands on the face in it or beside it),
// only the cells whose lifted centroid x sees from as high above the surface: no light
// through a wall. On a sphere, cylinder or disc the grid is its equal-area map
// (patches.glsl), closed around the axis.
vec3 patch_irradiance(Primitive prim, uint side, vec3 x, inout uint rays) {
    FacePatches g = face_patches[prim.face];
    bool curved = curved_grid(g, prim);
    vec2 c = grid_coordinates(g, prim, x) - 0.5;
    vec2 base = floor(c);
    vec2 f = clamp(c - base, 0.0, 1.0);
    ivec2 top = ivec2(int(g.cells_u), int(g.cells_v)) - 1;
    ivec2 b = clamp(ivec2(base), ivec2(-1), top);
    ivec2 own = clamp(ivec2(floor(c + 0.5)), ivec2(0), top);
    PatchIndirect home = patch_indirect[2u * (g.first_patch + uint(own.y) * g.cells_u + uint(own.x)) + side];
    bool cut = (home.links & PATCH_ALL_LINKS) != PATCH_ALL_LINKS;
    vec3 lifted = x;
    if (cut) {
        // As high as the host lifted the centroids: their distance from the face's plane.
        vec3 n = normalize(cross(g.axis_u, g.axis_v));
        lifted = x + n * dot(home.centre - g.origin, n);
    }
    vec4 sum = vec4(0.0);
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
            ivec2 cell = clamp(b + ivec2(i, j), ivec2(0), top);
            if (curved) {
                // Around the axis the map closes on itself: column -1 is the last.
                int nu = int(g.cells_u);
                cell.x = ((b.x + i) % nu + nu) % nu;
            }
            uint index = g.first_patch + uint(cell.y) * g.cells_u + uint(cell.x);
            PatchIndirect p = patch_indirect[2u * index + side];
            float w = (i == 0 ? 1.0 - f.x : f.x) * (j == 0 ? 1.0 - f.y : f.y);
            if (cut && w > 0.0 && (p.links & PATCH_NO_CENTROID) == 0u) {
                rays++;
                if (trace_any(lifted, p.centre)) {
                    w = 0.0;
                }
            }
            sum += w * p.power_area;
        }
    }
    return sum.w > 0.0 ? sum.rgb / sum.w : vec3(0.0);
}

// Each cluster triangle's nodes (xyz), found through p1.w (index + 1 as bits).
// The term per node and side (index 2 node + side): rgb irradiance. Both grow with the
// mesh (scene_buffers.glsl's SCENE_ARRAY).
SCENE_ARRAY(uvec4, triangle_nodes, BINDING_TRIANGLE_NODES, 16)
SCENE_ARRAY(vec4, node_indirect, BINDING_NODE_INDIRECT, 16)
#ifdef SCENE_ADDRESSES
#define triangle_nodes SCENE_ARRAY_AT(uvec4, triangle_nodes)
#define node_indirect SCENE_ARRAY_AT(vec4, node_indirect)
#endif

// Index + 1 of the primitive's node record; 0 where it has none (not a cluster triangle).
uint node_record(Primitive prim) {
    return prim.kind == PRIM_TRIANGLE ? floatBitsToUint(prim.p1.w) : 0u;
}

// The nodes' term at x on a cluster triangle, by x's barycentric coordinates (clamped to
// the triangle, so a point off it by rounding reads its nearest edge).
vec3 node_irradiance(Primitive prim, uint record, uint side, vec3 x) {
    uvec4 corners = triangle_nodes[record - 1u];
    vec3 e1 = prim.p1.xyz, e2 = prim.p2.xyz, d = x - prim.p0.xyz;
    float d00 = dot(e1, e1), d01 = dot(e1, e2), d11 = dot(e2, e2);
    float d20 = dot(d, e1), d21 = dot(d, e2);
    float denom = d00 * d11 - d01 * d01;
    vec2 uv = denom > 0.0 ? vec2(d11 * d20 - d01 * d21, d00 * d21 - d01 * d20) / denom : vec2(1.0 / 3.0);
    uv = clamp(uv, 0.0, 1.0);
    float w0 = 1.0 - uv.x - uv.y;
    if (w0 < 0.0) {
        uv /= uv.x + uv.y;
        w0 = 0.0;
    }
    return w0 * node_indirect[2u * corners.x + side].rgb + uv.x * node_indirect[2u * corners.y + side].rgb
         + uv.y * node_indirect[2u * corners.z + side].rgb;
}

// The indirect radiosity at diffuse point x (normal n, facing the viewer) on `side` of
// primitive `prim`'s face, for reflectance rho (the texel's).
vec3 indirect_at(Primitive prim, uint side, vec3 x, vec3 n, vec3 rho, uint pattern, inout uint rays) {
    uint face = prim.face;
    if (indirect_mode() == INDIRECT_VERTEX) {
        return rho * (interpolate_samples(face, side, x, true) + face_indirect[face].beyond_first[side].rgb);
    }
    if (indirect_mode() == INDIRECT_PATCH) {
        uint record = node_record(prim);
        vec3 patches = record != 0u ? node_irradiance(prim, record, side, x) : patch_irradiance(prim, side, x, rays);
        return rho * (patches + caustic_irradiance(x, n));
    }
    if (indirect_mode() == INDIRECT_ADAPTIVE) {
        return rho * adaptive_irradiance(x, n, max(frame.gather_rays, 1u), pattern, rays);
    }
    if (indirect_mode() == INDIRECT_GATHER) {
        return rho * (gather_unshot(x, n, max(frame.gather_rays, 1u), pattern, rays) + face_indirect[face].beyond_first[side].rgb);
    }
    return rho * face_indirect[face].total[side].rgb;
}
#endif

#endif
