//! Vulkan through ash: context, buffers, pipelines, timestamps, and the host/shader layout.

pub mod accel;
pub mod buffer;
pub mod constants;
pub mod context;
pub mod layout;
pub mod pipeline;
pub mod shaders;
pub mod timestamps;

pub use accel::{Accel, AccelKind, AccelStructure};
pub use buffer::Buffer;
pub use context::{
    any_device_abandoned, enumerate_devices, validation_message_count, DeviceInfo, DeviceRequest, GpuContext,
    Submission, WindowHandles,
};
pub use pipeline::ComputeKernel;
pub use timestamps::Timestamps;
