//! The window's swapchain: each frame's display bytes (written by view_present.comp into a
//! storage buffer) are copied into the acquired image, which is then presented. No
//! graphics pipeline: a transfer on the compute queue that can present (context.rs).
//!
//! One frame in flight: the copy of frame n is waited for before frame n + 1 writes the
//! display buffer again. A "rendered" semaphore per image, so a semaphore is never reused
//! while a present of its image may still wait on it.

use std::sync::Arc;

use ash::vk;

use crate::error::{Error, Result, VkContext};
use crate::gpu::context::Shared;
use crate::gpu::{Buffer, GpuContext};

/// One acquire or present never legitimately waits this long.
const TIMEOUT_NS: u64 = 10_000_000_000;

/// What presenting a frame found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Presented {
    Shown,
    /// Shown, or not, but the swapchain no longer matches the window: make a new one.
    Recreate,
}

pub struct Swapchain {
    shared: Arc<Shared>,
    loader: ash::khr::swapchain::Device,
    handle: vk::SwapchainKHR,
    images: Vec<vk::Image>,
    pub extent: vk::Extent2D,
    pub format: vk::Format,
    /// The image's bytes are B, G, R, A.
    pub bgra: bool,
    acquired: vk::Semaphore,
    rendered: Vec<vk::Semaphore>,
    fence: vk::Fence,
    cmd: vk::CommandBuffer,
}

/// The formats the display bytes can be copied into as they are (sRGB-encoded by the
/// shader: an _SRGB format shows them the same way, its encoding is the bytes').
fn pick_format(formats: &[vk::SurfaceFormatKHR]) -> Option<(vk::SurfaceFormatKHR, bool)> {
    let wanted = [
        (vk::Format::B8G8R8A8_UNORM, true),
        (vk::Format::R8G8B8A8_UNORM, false),
        (vk::Format::B8G8R8A8_SRGB, true),
        (vk::Format::R8G8B8A8_SRGB, false),
    ];
    wanted.iter().find_map(|&(format, bgra)| formats.iter().find(|f| f.format == format).map(|f| (*f, bgra)))
}

impl Swapchain {
    /// A swapchain for the window's surface at `width` × `height` (the surface's own
    /// extent where it has one). None while the window is minimised (zero extent).
    pub fn new(ctx: &GpuContext, width: u32, height: u32) -> Result<Option<Swapchain>> {
        let shared = ctx.shared.clone();
        let (surface_loader, surface) = shared
            .surface
            .as_ref()
            .ok_or_else(|| Error::Gpu("the device was created without a window surface".into()))?;
        let pd = shared.physical;
        let caps = unsafe { surface_loader.get_physical_device_surface_capabilities(pd, *surface) }
            .vk("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: width.clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: height.clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        if extent.width == 0 || extent.height == 0 {
            return Ok(None);
        }
        if !caps.supported_usage_flags.contains(vk::ImageUsageFlags::TRANSFER_DST) {
            return Err(Error::NoDevice(format!(
                "{}: its swapchain images cannot be copied to (no TRANSFER_DST usage); render to a file with `radioray render`",
                ctx.info.name
            )));
        }
        let formats = unsafe { surface_loader.get_physical_device_surface_formats(pd, *surface) }
            .vk("vkGetPhysicalDeviceSurfaceFormatsKHR")?;
        let (format, bgra) = pick_format(&formats).ok_or_else(|| {
            Error::NoDevice(format!(
                "the window offers no 8-bit RGBA or BGRA format (it offers {:?}); render to a file with `radioray render`",
                formats.iter().map(|f| f.format).collect::<Vec<_>>()
            ))
        })?;
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let alpha = [
            vk::CompositeAlphaFlagsKHR::OPAQUE,
            vk::CompositeAlphaFlagsKHR::INHERIT,
            vk::CompositeAlphaFlagsKHR::PRE_MULTIPLIED,
            vk::CompositeAlphaFlagsKHR::POST_MULTIPLIED,
        ]
        .into_iter()
        .find(|a| caps.supported_composite_alpha.contains(*a))
        .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE);
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(*surface)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(vk::ImageUsageFlags::TRANSFER_DST)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(alpha)
            // FIFO: the one mode every driver has; frames on lavapipe take far longer than a refresh.
            .present_mode(vk::PresentModeKHR::FIFO)
            .clipped(true);
        let loader = ash::khr::swapchain::Device::new(&shared.instance, &shared.device);
        let device = &shared.device;
        let mut chain = Swapchain {
            shared: shared.clone(),
            loader,
            handle: vk::SwapchainKHR::null(),
            images: Vec::new(),
            extent,
            format: format.format,
            bgra,
            acquired: vk::Semaphore::null(),
            rendered: Vec::new(),
            fence: vk::Fence::null(),
            cmd: vk::CommandBuffer::null(),
        };
        // Drop of `chain` destroys what was made if a later step fails.
        chain.handle = unsafe { chain.loader.create_swapchain(&info, None) }.vk("vkCreateSwapchainKHR")?;
        chain.images = unsafe { chain.loader.get_swapchain_images(chain.handle) }.vk("vkGetSwapchainImagesKHR")?;
        let semaphore =
            || unsafe { device.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }.vk("vkCreateSemaphore");
        chain.acquired = semaphore()?;
        for _ in 0..chain.images.len() {
            let s = semaphore()?;
            chain.rendered.push(s);
        }
        chain.fence =
            unsafe { device.create_fence(&vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED), None) }
                .vk("vkCreateFence")?;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(shared.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        chain.cmd = unsafe { device.allocate_command_buffers(&alloc) }.vk("vkAllocateCommandBuffers")?[0];
        shared.name(chain.handle, "radioray view swapchain");
        shared.name(chain.cmd, "radioray view present");
        Ok(Some(chain))
    }

    /// Waits until the last frame's copy has read the display buffer.
    pub fn wait(&self) -> Result<()> {
        unsafe { self.shared.device.wait_for_fences(&[self.fence], true, TIMEOUT_NS) }
            .vk("waiting for the last present")
    }

    /// Copies `display` (one packed 8-bit pixel per u32, the swapchain's extent) into the
    /// next image and presents it.
    pub fn present(&mut self, display: &Buffer) -> Result<Presented> {
        let device = &self.shared.device;
        self.wait()?;
        let (index, suboptimal) = match unsafe {
            self.loader.acquire_next_image(self.handle, TIMEOUT_NS, self.acquired, vk::Fence::null())
        } {
            Ok(r) => r,
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => return Ok(Presented::Recreate),
            Err(e) => return Err(Error::Gpu(format!("vkAcquireNextImageKHR failed: {e}"))),
        };
        let image = self.images[index as usize];
        let range =
            vk::ImageSubresourceRange::default().aspect_mask(vk::ImageAspectFlags::COLOR).level_count(1).layer_count(1);
        unsafe {
            device.reset_fences(&[self.fence]).vk("vkResetFences")?;
            device.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty()).vk("vkResetCommandBuffer")?;
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            device.begin_command_buffer(self.cmd, &begin).vk("vkBeginCommandBuffer")?;
            let (transfer, write) = (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE);
            // Nothing to wait for before the copy writes the image (its old contents are dropped).
            let layouts = (vk::ImageLayout::UNDEFINED, vk::ImageLayout::TRANSFER_DST_OPTIMAL);
            layout_barrier(
                device,
                self.cmd,
                image,
                range,
                layouts,
                (vk::AccessFlags::empty(), write),
                (transfer, transfer),
            );
            let region = vk::BufferImageCopy::default()
                .image_subresource(
                    vk::ImageSubresourceLayers::default().aspect_mask(vk::ImageAspectFlags::COLOR).layer_count(1),
                )
                .image_extent(vk::Extent3D { width: self.extent.width, height: self.extent.height, depth: 1 });
            device.cmd_copy_buffer_to_image(
                self.cmd,
                display.raw,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            );
            // The copy's writes made available before the image is presented.
            let layouts = (vk::ImageLayout::TRANSFER_DST_OPTIMAL, vk::ImageLayout::PRESENT_SRC_KHR);
            let stages = (transfer, vk::PipelineStageFlags::BOTTOM_OF_PIPE);
            layout_barrier(device, self.cmd, image, range, layouts, (write, vk::AccessFlags::empty()), stages);
            device.end_command_buffer(self.cmd).vk("vkEndCommandBuffer")?;
            let waits = [self.acquired];
            let stages = [vk::PipelineStageFlags::TRANSFER];
            let signals = [self.rendered[index as usize]];
            let cmds = [self.cmd];
            let submit = [vk::SubmitInfo::default()
                .wait_semaphores(&waits)
                .wait_dst_stage_mask(&stages)
                .command_buffers(&cmds)
                .signal_semaphores(&signals)];
            device.queue_submit(self.shared.queue, &submit, self.fence).vk("vkQueueSubmit (present copy)")?;
            let chains = [self.handle];
            let indices = [index];
            let present =
                vk::PresentInfoKHR::default().wait_semaphores(&signals).swapchains(&chains).image_indices(&indices);
            match self.loader.queue_present(self.shared.queue, &present) {
                Ok(false) if !suboptimal => Ok(Presented::Shown),
                Ok(_) | Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Presented::Recreate),
                Err(e) => Err(Error::Gpu(format!("vkQueuePresentKHR failed: {e}"))),
            }
        }
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        let device = &self.shared.device;
        unsafe {
            // Presents hold the semaphores until the queue has finished with them.
            let _ = device.queue_wait_idle(self.shared.queue);
            if self.cmd != vk::CommandBuffer::null() {
                device.free_command_buffers(self.shared.command_pool, &[self.cmd]);
            }
            device.destroy_fence(self.fence, None);
            for &s in &self.rendered {
                device.destroy_semaphore(s, None);
            }
            device.destroy_semaphore(self.acquired, None);
            self.loader.destroy_swapchain(self.handle, None);
        }
    }
}

/// Moves `image` from layout `layouts.0` to `layouts.1`, making `access.0` in `stages.0`
/// available to `access.1` in `stages.1`.
fn layout_barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    layouts: (vk::ImageLayout, vk::ImageLayout),
    access: (vk::AccessFlags, vk::AccessFlags),
    stages: (vk::PipelineStageFlags, vk::PipelineStageFlags),
) {
    let barrier = vk::ImageMemoryBarrier::default()
        .src_access_mask(access.0)
        .dst_access_mask(access.1)
        .old_layout(layouts.0)
        .new_layout(layouts.1)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(range);
    // SAFETY: `cmd` is recording (the caller began it) and `image` is a swapchain image of this device.
    unsafe { device.cmd_pipeline_barrier(cmd, stages.0, stages.1, vk::DependencyFlags::empty(), &[], &[], &[barrier]) };
}
