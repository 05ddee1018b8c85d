// The patch grids of the indirect term (src/radiosity/patches.rs): where on its face's
// grid a point lies. The photons bin by it; pass 2 blends the cells around the point.
#ifndef RADIORAY_PATCHES_GLSL
#define RADIORAY_PATCHES_GLSL
#include "layout.glsl"

layout(std430, set = 0, binding = BINDING_FACE_PATCHES) readonly buffer FacePatchBuffer { FacePatches face_patches[]; };

// A planar face's grid: x in cell units, cell (i, j) spans [i, i + 1) x [j, j + 1).
vec2 patch_coordinates(FacePatches g, vec3 x) {
    vec3 d = x - g.origin;
    return vec2(dot(d, g.axis_u) * float(g.cells_u), dot(d, g.axis_v) * float(g.cells_v));
}

// Whether the face is a sphere, cylinder side or disc cut on its own map (the host leaves
// such a grid's axes zero): u, the angle around the axis, wraps around.
bool curved_grid(FacePatches g, Primitive prim) {
    return g.axis_u == vec3(0.0) && g.cells_u * g.cells_v > 1u
        && (prim.kind == PRIM_SPHERE || prim.kind == PRIM_CYLINDER || prim.kind == PRIM_DISC);
}

// Where x lies on a curved face's equal-area map, in [0, 1]^2: u the angle around the
// axis (a sphere's is world y; from the axis' perpendicular below), v the height on the
// sphere, the fraction along a cylinder, the squared radius over the disc's. Cells of a
// uniform grid in (u, v) have one area on all three.
vec2 curved_coordinates(Primitive prim, vec3 x) {
    const float TURN = 6.28318530717959;
    vec3 d = x - prim.p0.xyz;
    if (prim.kind == PRIM_SPHERE) {
        vec3 n = d / prim.p0.w;
        return vec2(atan(n.z, n.x) / TURN + 0.5, 0.5 * (clamp(n.y, -1.0, 1.0) + 1.0));
    }
    vec3 a = normalize(prim.p1.xyz);
    vec3 e1 = normalize(cross(a, abs(a.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0)));
    vec3 e2 = cross(a, e1);
    float u = atan(dot(d, e2), dot(d, e1)) / TURN + 0.5;
    vec3 radial = d - a * dot(d, a);
    float v = prim.kind == PRIM_CYLINDER ? dot(d, prim.p1.xyz) / dot(prim.p1.xyz, prim.p1.xyz)
                                         : dot(radial, radial) / (prim.p0.w * prim.p0.w);
    return vec2(u, v);
}

// x in cell units of its face's grid, planar or curved.
vec2 grid_coordinates(FacePatches g, Primitive prim, vec3 x) {
    return curved_grid(g, prim) ? curved_coordinates(prim, x) * vec2(g.cells_u, g.cells_v) : patch_coordinates(g, x);
}

// The patch of the face of `prim` that holds x (on it), clamped to the grid (a point on
// the border, or off it by rounding, still lands in one of the face's own cells; NaN too).
uint patch_at(Primitive prim, vec3 x) {
    FacePatches g = face_patches[prim.face];
    vec2 c = grid_coordinates(g, prim, x);
    uint i = min(uint(max(floor(c.x), 0.0)), g.cells_u - 1u);
    uint j = min(uint(max(floor(c.y), 0.0)), g.cells_v - 1u);
    return g.first_patch + j * g.cells_u + i;
}

#endif
