// Base-colour textures: the diffuse reflectance at a hit, texture included.
#ifndef RADIORAY_TEXTURE_GLSL
#define RADIORAY_TEXTURE_GLSL
#include "features.glsl"
#include "scene_buffers.glsl"

vec3 srgb_to_linear(vec3 c) {
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045)));
}

vec3 texel(Texture t, int x, int y) {
    // Repeat wrapping, as glTF's default sampler.
    int w = int(t.width);
    int h = int(t.height);
    x = ((x % w) + w) % w;
    y = ((y % h) + h) % h;
    return srgb_to_linear(unpackUnorm4x8(texels[t.offset + uint(y * w + x)]).rgb);
}

// Bilinear in linear colour; uv (0, 0) is the top-left corner of the texture.
vec3 sample_texture(uint index, vec2 uv) {
    Texture t = textures[index];
    vec2 p = uv * vec2(t.width, t.height) - 0.5;
    vec2 f = fract(p);
    ivec2 i = ivec2(floor(p));
    vec3 top = mix(texel(t, i.x, i.y), texel(t, i.x + 1, i.y), f.x);
    vec3 bottom = mix(texel(t, i.x, i.y + 1), texel(t, i.x + 1, i.y + 1), f.x);
    return mix(top, bottom, f.y);
}

// The diffuse reflectance at point x of a primitive: the material's, times its texture
// at the hit's texture coordinates for a textured triangle.
vec3 diffuse_reflectance(Primitive prim, Material mat, vec3 x) {
    if (!has_textures()) {
        return mat.diffuse.rgb;
    }
    uint texture_index = uint(mat.diffuse.w);
    uint uv_index = floatBitsToUint(prim.p0.w);
    if (texture_index == 0u || uv_index == 0u || prim.kind != PRIM_TRIANGLE) {
        return mat.diffuse.rgb;
    }
    // Barycentrics of x in the triangle (a, a + e1, a + e2).
    vec3 e1 = prim.p1.xyz;
    vec3 e2 = prim.p2.xyz;
    vec3 q = x - prim.p0.xyz;
    float d00 = dot(e1, e1);
    float d01 = dot(e1, e2);
    float d11 = dot(e2, e2);
    float d20 = dot(q, e1);
    float d21 = dot(q, e2);
    float denom = d00 * d11 - d01 * d01;
    float b1 = denom != 0.0 ? (d11 * d20 - d01 * d21) / denom : 0.0;
    float b2 = denom != 0.0 ? (d00 * d21 - d01 * d20) / denom : 0.0;
    TriangleUv t = triangle_uvs[uv_index - 1u];
    vec2 uv = t.ab.xy + b1 * (t.ab.zw - t.ab.xy) + b2 * (t.c.xy - t.ab.xy);
    return mat.diffuse.rgb * sample_texture(texture_index - 1u, uv);
}

#endif
