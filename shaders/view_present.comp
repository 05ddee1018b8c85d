#version 460
// The viewer's accumulation and display (src/view): adds one progressive frame of pass 2
// or the path tracer to the running sum, and writes the mean, exposed and sRGB-encoded as
// in a PNG of `radioray render`, as the bytes of the swapchain image (copied to it, so the
// tracing itself stays in compute and knows nothing of the window).
layout(local_size_x = 8, local_size_y = 8) in;

#include "common/layout.glsl"

layout(std430, set = 0, binding = PRESENT_BINDING_FRAME) readonly buffer FrameBuffer { vec4 frame_radiance[]; };
// rgb = sum of the frames' radiance, w unused.
layout(std430, set = 0, binding = PRESENT_BINDING_SUM) buffer SumBuffer { vec4 radiance_sum[]; };
layout(std430, set = 0, binding = PRESENT_BINDING_DISPLAY) buffer DisplayBuffer { uint display[]; };
layout(push_constant) uniform Constants { ViewPresent params; };

// image_io::srgb_encode: the sRGB transfer function of a value clamped to [0, 1], 8 bits.
uint srgb8(float linear) {
    float c = clamp(linear, 0.0, 1.0);
    float e = c <= 0.0031308 ? 12.92 * c : 1.055 * pow(c, 1.0 / 2.4) - 0.055;
    return uint(e * 255.0 + 0.5);
}

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= params.width || p.y >= params.height) {
        return;
    }
    uint i = p.y * params.width + p.x;
    vec3 v = frame_radiance[i].rgb * params.frame_scale;
    vec3 sum = params.restart != 0u ? v : radiance_sum[i].rgb + v;
    radiance_sum[i] = vec4(sum, 0.0);
    vec3 c = sum * params.display_scale;
    uvec3 b = uvec3(srgb8(c.r), srgb8(c.g), srgb8(c.b));
    display[i] = params.bgra != 0u ? (b.b | (b.g << 8) | (b.r << 16) | (255u << 24))
                                   : (b.r | (b.g << 8) | (b.b << 16) | (255u << 24));
}
