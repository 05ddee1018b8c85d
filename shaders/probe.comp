#version 460
// Placeholder until the probe kernel lands.
layout(local_size_x = 64) in;
#include "common/layout.glsl"
void main() {}
