// The patch grids of the indirect term (src/radiosity/patches.rs): where on its face's
// grid a point lies. The photons bin by it; pass 2 blends the cells around the point.
#ifndef RADIORAY_PATCHES_GLSL
#define RADIORAY_PATCHES_GLSL
#include "layout.glsl"

layout(std430, set = 0, binding = BINDING_FACE_PATCHES) readonly buffer FacePatchBuffer { FacePatches face_patches[]; };

// x in cell units of the grid: cell (i, j) spans [i, i + 1) x [j, j + 1).
vec2 patch_coordinates(FacePatches g, vec3 x) {
    vec3 d = x - g.origin;
    return vec2(dot(d, g.axis_u) * float(g.cells_u), dot(d, g.axis_v) * float(g.cells_v));
}

// The patch of `face` that holds x, clamped to the grid (a point on the border, or off it
// by rounding, still lands in one of the face's own cells; NaN too).
uint patch_at(uint face, vec3 x) {
    FacePatches g = face_patches[face];
    vec2 c = patch_coordinates(g, x);
    uint i = min(uint(max(floor(c.x), 0.0)), g.cells_u - 1u);
    uint j = min(uint(max(floor(c.y), 0.0)), g.cells_v - 1u);
    return g.first_patch + j * g.cells_u + i;
}

#endif
