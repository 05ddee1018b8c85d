//! The BVH: binned SAH build on the CPU, flattened depth-first for the GPU.
