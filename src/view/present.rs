//! The viewer's present kernel (shaders/view_present.comp): adds the frame that pass 2 or
//! the path tracer just wrote to the running sum, and writes the mean, exposed, as the
//! swapchain's bytes; tracing stays in its own kernels, this only accumulates and converts.

use crate::error::Result;
use crate::gpu::constants::present_binding as binding;
use crate::gpu::layout::GpuViewPresent;
use crate::gpu::{shaders, Buffer, GpuContext};
use crate::resident::Renderer;

/// The accumulation buffers of one image size.
pub struct Images {
    pub width: u32,
    pub height: u32,
    /// The frame pass 2 or the path tracer wrote (vec4 per pixel).
    pub frame: Buffer,
    /// The running sum of the frames' radiance (vec4 per pixel).
    pub sum: Buffer,
    /// The mean as the swapchain's bytes (u32 per pixel).
    pub display: Buffer,
}

impl Images {
    pub fn new(ctx: &GpuContext, width: u32, height: u32) -> Result<Images> {
        let pixels = width as u64 * height as u64;
        Ok(Images {
            width,
            height,
            frame: Buffer::storage(ctx, "view frame", pixels * 16)?,
            sum: Buffer::storage(ctx, "view radiance sum", pixels * 16)?,
            display: Buffer::storage(ctx, "view display", pixels * 4)?,
        })
    }
}

/// The kernel's bindings, in the order of its set.
pub const BINDINGS: [u32; 3] = [binding::FRAME, binding::SUM, binding::DISPLAY];

/// Adds `images.frame` to the sum (restarting it when `params.restart`) and writes the display bytes.
pub fn accumulate(renderer: &mut Renderer, images: &Images, params: &GpuViewPresent) -> Result<()> {
    let ctx = &renderer.ctx;
    let push = std::mem::size_of::<GpuViewPresent>() as u32;
    let kernel = renderer.kernels.get(ctx, "view_present", shaders::VIEW_PRESENT, &BINDINGS, push, &[])?;
    kernel.bind(
        ctx,
        &[(binding::FRAME, &images.frame), (binding::SUM, &images.sum), (binding::DISPLAY, &images.display)],
    )?;
    let (w, h) = (images.width, images.height);
    ctx.submit("view present", |device, cmd| {
        kernel.record_dispatch(device, cmd, [w.div_ceil(8), h.div_ceil(8), 1], bytemuck::bytes_of(params));
        crate::gpu::pipeline::record_compute_barrier(device, cmd);
    })?;
    Ok(())
}
