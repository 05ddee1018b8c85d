// Random numbers and sample patterns. Every random number is a hash of
// (pixel, sample, seed, purpose), never a shared counter: the same settings give the
// same bits on any device and any thread schedule.
#ifndef RADIORAY_SAMPLING_GLSL
#define RADIORAY_SAMPLING_GLSL
#include "layout.glsl"

const float PI = 3.14159265358979;

// PCG-style integer hash (Jarzynski & Olano 2020, "Hash Functions for GPU Rendering").
uint hash_u32(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

uint hash_combine(uint a, uint b) {
    return hash_u32(a ^ (b + 0x9e3779b9u + (a << 6) + (a >> 2)));
}

// The seed's stream for one purpose: the seed is hashed (with the purpose) before it meets
// a pixel or point index. hash_combine(seed, index) alone gives seeds s and s + 1 nearly
// the same keys at shifted indices (measured: the path tracer's 1-spp noise of seeds 1 and
// 2 correlated at 0.20 five pixels apart), so two seeds were not two independent renders.
uint seed_stream(uint seed, uint purpose) {
    return hash_u32(hash_u32(seed) ^ purpose);
}

// The purposes (any distinct constants: each names one kernel's use of the seed).
const uint STREAM_PASS2_PIXELS = 0x85a308d3u;
const uint STREAM_PATH_PIXELS = 0x1b873593u;
const uint STREAM_PASS1_POINTS = 0xa54ff53au;
const uint STREAM_PHOTONS = 0x3c6ef372u;
const uint STREAM_VERTEX_GATHER = 0x27d4eb2fu;
const uint STREAM_PROBE = 0x510e527fu;

// The next uniform number in [0, 1) of a stream seeded by a hash: 24 bits, so every value
// is exact in f32 and 1.0 is never returned. The path tracer, the photons and the probe's
// sampling tests draw from it.
float random_float(inout uint state) {
    state = hash_u32(state);
    return float(state >> 8) * (1.0 / 16777216.0);
}

// Kensler 2013, "Correlated Multi-Jittered Sampling": a random permutation of 0..l-1
// selected by p, by cycle-walking a hash on the next power of two.
uint cmj_permute(uint i, uint l, uint p) {
    uint w = l - 1u;
    w |= w >> 1; w |= w >> 2; w |= w >> 4; w |= w >> 8; w |= w >> 16;
    do {
        i ^= p; i *= 0xe170893du;
        i ^= p >> 16;
        i ^= (i & w) >> 4;
        i ^= p >> 8; i *= 0x0929eb3fu;
        i ^= p >> 23;
        i ^= (i & w) >> 1; i *= 1u | p >> 27;
        i *= 0x6935fa69u;
        i ^= (i & w) >> 11; i *= 0x74dcb303u;
        i ^= (i & w) >> 2; i *= 0x9e501cc3u;
        i ^= (i & w) >> 2; i *= 0xc860a3dfu;
        i &= w;
        i ^= i >> 5;
    } while (i >= l);
    return (i + p) % l;
}

float cmj_randfloat(uint i, uint p) {
    i ^= p; i ^= i >> 17; i ^= i >> 10; i *= 0xb36534e5u; i ^= i >> 12;
    i ^= i >> 21; i *= 0x93fc4795u; i ^= 0xdf6e307fu; i ^= i >> 17; i *= 1u | p >> 18;
    return min(float(i) * (1.0 / 4294967808.0), 0.99999994);
}

// Sample s of an m x n correlated multi-jittered pattern p: stratified on the m x n grid
// (sample s in cell (s mod m, s / m)) and in both 1-D projections, and uniform within its
// cell over patterns, so the average over the whole pattern is an unbiased estimate (a
// prefix of the pattern is not: it covers only the first rows). m * n must equal the
// number of samples (at most 2^24).
//
// Each coordinate is (fine stratum + jitter) / (m n), one sum and one division, with the
// jitter kept off the stratum's edges by more than their rounding (a few ulps of the
// result, m n 2^-22 of a stratum): (sy + 0.99999994) / n rounded up onto the next stratum
// before (measured: 1 pattern in 2000 of 7 x 7 lost a stratum). The sliver left out of
// each stratum is below 4e-6 of it for up to 16 samples, 1/64 at 2^16 photons.
vec2 cmj_sample(uint s, uint m, uint n, uint p) {
    uint sx = cmj_permute(s % m, m, p * 0xa511e9b3u);
    uint sy = cmj_permute(s / m, n, p * 0x63d83595u);
    float margin = min(float(m * n) * (1.0 / 4194304.0), 0.5);
    float jx = margin + (1.0 - 2.0 * margin) * cmj_randfloat(s, p * 0xa399d265u);
    float jy = margin + (1.0 - 2.0 * margin) * cmj_randfloat(s, p * 0x711ad6a5u);
    float strata = float(m * n);
    return vec2((float((s % m) * n + sy) + jx) / strata, (float((s / m) * m + sx) + jy) / strata);
}

// The largest m <= sqrt(n) dividing n: an m x (n / m) stratification grid.
uint grid_columns(uint n) {
    uint m = uint(sqrt(float(n)));
    while (m > 1u && n % m != 0u) {
        m--;
    }
    return max(m, 1u);
}

// Uniform point of triangle (a, b, c) from u in [0,1)^2; area-preserving and continuous,
// so a stratified u stays stratified on the triangle.
vec3 sample_triangle(vec3 a, vec3 b, vec3 c, vec2 u) {
    float su = sqrt(u.x);
    return (1.0 - su) * a + su * (1.0 - u.y) * b + su * u.y * c;
}

// Uniform point of a convex source polygon: u.x picks a fan triangle by area and is
// rescaled inside it, so the whole map is area-preserving.
vec3 sample_source(Source s, vec2 u) {
    uint n = s.vertex_count;
    vec3 v0 = s.vertices[0].xyz;
    float total = 0.0;
    for (uint i = 1u; i + 1u < n; ++i) {
        total += length(cross(s.vertices[i].xyz - v0, s.vertices[i + 1u].xyz - v0));
    }
    float target = u.x * total;
    float acc = 0.0;
    for (uint i = 1u; i + 1u < n; ++i) {
        vec3 b = s.vertices[i].xyz;
        vec3 c = s.vertices[i + 1u].xyz;
        float area = length(cross(b - v0, c - v0));
        if (target < acc + area || i + 2u == n) {
            float local = clamp((target - acc) / max(area, 1e-30), 0.0, 1.0);
            return sample_triangle(v0, b, c, vec2(local, u.y));
        }
        acc += area;
    }
    return v0;
}

// An orthonormal basis around unit n (Duff et al. 2017, "Building an Orthonormal Basis, Revisited").
void orthonormal_basis(vec3 n, out vec3 t, out vec3 b) {
    float sign_z = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (sign_z + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + sign_z * n.x * n.x * a, sign_z * c, -sign_z * n.x);
    b = vec3(c, sign_z + n.y * n.y * a, -n.y);
}

// Cosine-weighted direction about unit n from u in [0,1)^2 (Malley's method).
vec3 sample_cosine_hemisphere(vec3 n, vec2 u) {
    float r = sqrt(u.x);
    float phi = 2.0 * PI * u.y;
    vec3 t, b;
    orthonormal_basis(n, t, b);
    return normalize(r * cos(phi) * t + r * sin(phi) * b + sqrt(max(0.0, 1.0 - u.x)) * n);
}

// Uniform direction on the unit sphere from u in [0,1)^2.
vec3 sample_sphere(vec2 u) {
    float z = 1.0 - 2.0 * u.x;
    float r = sqrt(max(0.0, 1.0 - z * z));
    float phi = 2.0 * PI * u.y;
    return vec3(r * cos(phi), r * sin(phi), z);
}

#endif
