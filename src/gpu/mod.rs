//! Vulkan through ash: context, buffers, pipelines, timestamps, and the host/shader layout.

pub mod layout;
