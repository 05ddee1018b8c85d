//! The Vulkan instance, the chosen device, its compute queue and the memory allocator.
//! The loader is loaded at run time, so a machine without Vulkan gets a clear message
//! (exit code 2) instead of a link error.

use std::ffi::{c_void, CStr};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use ash::{ext::debug_utils, vk};
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use super::accel::{Accel, AccelKind};
use crate::error::{Error, Result, VkContext};

const INSTALL_HINT: &str = "install a Vulkan driver: Mesa's lavapipe (`ci/setup.sh`, Debian \
packages libvulkan1 mesa-vulkan-drivers) or your GPU vendor's driver";
/// One submission never legitimately runs this long; past it the device is hung or lost.
const FENCE_TIMEOUT_NS: u64 = 600_000_000_000;

/// The longest one submission may run: FENCE_TIMEOUT_NS, or RADIORAY_FENCE_TIMEOUT_MS (a
/// watchdog for a farm's jobs, and how the tests reach the timed-out path, exit code 3).
/// A value that is not a whole number of milliseconds above 0 is refused when the device
/// is created ([`check_fence_timeout`]), so this never guesses.
fn fence_timeout_ns() -> u64 {
    parse_fence_timeout().ok().flatten().map_or(FENCE_TIMEOUT_NS, |ms| ms.saturating_mul(1_000_000))
}

fn parse_fence_timeout() -> std::result::Result<Option<u64>, String> {
    match std::env::var("RADIORAY_FENCE_TIMEOUT_MS") {
        Err(std::env::VarError::NotPresent) => Ok(None),
        Ok(v) => match v.trim().parse::<u64>() {
            Ok(ms) if ms > 0 => Ok(Some(ms)),
            _ => Err(v),
        },
        Err(std::env::VarError::NotUnicode(v)) => Err(v.to_string_lossy().into_owned()),
    }
}

/// RADIORAY_FENCE_TIMEOUT_MS set to something unusable is an input error, not a silent
/// fall-back to the 10-minute default a farm's watchdog was meant to shorten.
fn check_fence_timeout() -> Result<()> {
    parse_fence_timeout().map(|_| ()).map_err(|v| {
        Error::Input(format!(
            "RADIORAY_FENCE_TIMEOUT_MS is {v:?}: give a whole number of milliseconds above 0, or unset it for the \
             {} s default",
            FENCE_TIMEOUT_NS / 1_000_000_000
        ))
    })
}
const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Set once any context in this process abandoned its device (see [`any_device_abandoned`]).
static ANY_ABANDONED: AtomicBool = AtomicBool::new(false);

/// Whether a device in this process was abandoned: a submission of it never finished, so
/// the driver's threads may still be running it. Such a process must end with
/// `_exit` (as `main` does): the C library's exit handlers tear down the driver under them.
pub fn any_device_abandoned() -> bool {
    ANY_ABANDONED.load(Ordering::SeqCst)
}

/// Validation messages (warnings and errors) seen by any context in this process.
static VALIDATION_MESSAGES: AtomicUsize = AtomicUsize::new(0);

/// How many validation warnings and errors any context's debug messenger has reported in
/// this process. A check of one renderer uses [`GpuContext::validation_messages`], which
/// counts only that context's (a message is never blamed on another context's work).
pub fn validation_message_count() -> usize {
    VALIDATION_MESSAGES.load(Ordering::SeqCst)
}

/// What the user asked for when choosing a device.
#[derive(Clone, Debug, Default)]
pub struct DeviceRequest {
    /// `INDEX` or a case-insensitive substring of the device name; falls back to
    /// `RADIORAY_DEVICE`, then to the best device (discrete GPU first).
    pub device: Option<String>,
    /// Enable VK_LAYER_KHRONOS_validation (also on when `RADIORAY_VALIDATION=1`).
    pub validation: bool,
    /// Which traversal traces rays (`--accel`); None: `RADIORAY_ACCEL`, else `auto`.
    pub accel: Option<Accel>,
    /// A window to present to (`radioray view`): the instance gets the surface extensions
    /// of its display, the device VK_KHR_swapchain and a queue family that both computes
    /// and presents to it; only devices that can are chosen.
    pub window: Option<WindowHandles>,
}

/// The raw handles of a window (from winit), for its Vulkan surface.
#[derive(Clone, Copy, Debug)]
pub struct WindowHandles {
    pub display: raw_window_handle::RawDisplayHandle,
    pub window: raw_window_handle::RawWindowHandle,
}

/// The properties of a physical device that matter to radioray.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub device_type: vk::PhysicalDeviceType,
    pub api_version: u32,
    pub driver_name: String,
    pub driver_info: String,
    pub max_storage_buffer_range: u32,
    pub max_compute_work_group_count: [u32; 3],
    pub max_compute_work_group_size: [u32; 3],
    pub max_compute_work_group_invocations: u32,
    pub subgroup_size: u32,
    pub max_push_constants_size: u32,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period: f32,
    /// Compute queue family, if the device has one.
    pub compute_queue_family: Option<u32>,
    /// Valid bits of the compute queue's timestamps (0: no timestamps).
    pub timestamp_valid_bits: u32,
    /// What `--accel rayquery` lacks on this device (extensions, features), or None if it has
    /// everything: VK_KHR_ray_query, VK_KHR_acceleration_structure (and its
    /// VK_KHR_deferred_host_operations), bufferDeviceAddress.
    pub ray_query_missing: Option<String>,
    /// Whether the device has the bufferDeviceAddress feature: the kernels then read the
    /// arrays that grow with the scene through device addresses, beyond
    /// maxStorageBufferRange (src/gpu/shaders.rs, `_da` variants).
    pub buffer_device_address: bool,
    /// The largest buffer the device creates (Vulkan 1.3's maxBufferSize; None before 1.3).
    pub max_buffer_size: Option<u64>,
    /// The size of the largest device-local memory heap, in bytes.
    pub device_local_bytes: u64,
}

impl DeviceInfo {
    pub fn type_name(&self) -> &'static str {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
            vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
            vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
            vk::PhysicalDeviceType::CPU => "CPU",
            _ => "other",
        }
    }

    fn preference(&self) -> u32 {
        match self.device_type {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        }
    }

    pub fn api_version_string(&self) -> String {
        let v = self.api_version;
        format!("{}.{}.{}", vk::api_version_major(v), vk::api_version_minor(v), vk::api_version_patch(v))
    }
}

/// Objects shared by every GPU resource; destroyed when the last owner goes.
pub(crate) struct Shared {
    _entry: ash::Entry,
    pub instance: ash::Instance,
    debug: Option<(debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    pub debug_device: Option<debug_utils::Device>,
    pub device: ash::Device,
    pub physical: vk::PhysicalDevice,
    pub allocator: ManuallyDrop<Mutex<Allocator>>,
    pub queue: vk::Queue,
    pub command_pool: vk::CommandPool,
    pub pipeline_cache: vk::PipelineCache,
    pub pipeline_cache_path: Option<std::path::PathBuf>,
    /// VK_KHR_acceleration_structure's functions, where the device was created with ray queries.
    pub accel_loader: Option<ash::khr::acceleration_structure::Device>,
    /// The window's surface, with `DeviceRequest::window`; `queue` can present to it.
    pub surface: Option<(ash::khr::surface::Instance, vk::SurfaceKHR)>,
    /// This context's validation messages: the messenger's user data points here, and the
    /// messenger is destroyed (in Drop) before this field is.
    pub validation_messages: Arc<AtomicUsize>,
    /// Set when a submission timed out or the device was lost: its command buffer may still
    /// be in use, so it was leaked, and Drop leaks the device too (waiting could hang).
    pub abandoned: AtomicBool,
}

impl Shared {
    /// Whether a submission never finished: then nothing it may still use is destroyed
    /// (every Drop of a GPU object leaks instead), since the driver may still read it.
    pub fn is_abandoned(&self) -> bool {
        self.abandoned.load(Ordering::SeqCst)
    }

    /// Gives a Vulkan object a debug-utils name (shown by validation layers and tools).
    pub fn name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(debug) = &self.debug_device {
            let Ok(name) = std::ffi::CString::new(name) else { return };
            let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&name);
            // Naming is a debugging aid: a failure here must not stop a render.
            unsafe {
                let _ = debug.set_debug_utils_object_name(&info);
            }
        }
    }
}

impl Drop for Shared {
    fn drop(&mut self) {
        if self.abandoned.load(Ordering::SeqCst) {
            // A submission never finished: waiting for the device could block forever and
            // destroying what it may still use is undefined. Leak it all (the process is
            // about to report the error and exit).
            eprintln!("radioray: the GPU did not finish a submission; its device and objects are left to the OS");
            // The fields drop after this returns: keep the loader loaded (the driver's
            // threads may still run) and the messenger's counter alive (it may still call).
            std::mem::forget(self._entry.clone());
            std::mem::forget(self.validation_messages.clone());
            return;
        }
        unsafe {
            let _ = self.device.device_wait_idle();
            super::pipeline::save_pipeline_cache(self);
            self.device.destroy_pipeline_cache(self.pipeline_cache, None);
            self.device.destroy_command_pool(self.command_pool, None);
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            if let Some((loader, surface)) = self.surface.take() {
                loader.destroy_surface(surface, None);
            }
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// The device radioray renders on. Cheap to share by reference; every GPU object keeps
/// the underlying device alive until it is dropped.
pub struct GpuContext {
    pub(crate) shared: Arc<Shared>,
    pub info: DeviceInfo,
    pub validation: bool,
    /// The traversal kernels use: `--accel` resolved against the device (see
    /// [`GpuContext::set_accel`]).
    pub(crate) accel: AccelKind,
    /// Whether the kernels read the arrays that grow with the scene through device addresses (see
    /// [`GpuContext::scene_addresses`]); chosen per scene as it is prepared.
    scene_addresses: std::sync::atomic::AtomicBool,
    /// [`GpuContext::force_scene_addresses`]: 0 none, 1 bound, 2 addressed.
    scene_addresses_forced: std::sync::atomic::AtomicU8,
    /// Whether the device was created with bufferDeviceAddress (for addresses or ray queries).
    pub(crate) buffer_device_address: bool,
}

/// `RADIORAY_SCENE_ADDRESSES=1` reads the scene's arrays through device addresses whatever
/// their size, `0` never (the tests and benchmarks of both paths); unset, they are read so
/// only where one exceeds maxStorageBufferRange.
fn scene_addresses_forced() -> Option<bool> {
    match std::env::var("RADIORAY_SCENE_ADDRESSES").as_deref() {
        Ok("1") => Some(true),
        Ok("0") => Some(false),
        _ => None,
    }
}

fn forced_code(forced: Option<bool>) -> u8 {
    match forced {
        None => 0,
        Some(false) => 1,
        Some(true) => 2,
    }
}

fn load_entry() -> Result<ash::Entry> {
    unsafe { ash::Entry::load() }.map_err(|e| Error::NoDevice(format!("no Vulkan loader found ({e}): {INSTALL_HINT}")))
}

fn validation_wanted(request: &DeviceRequest) -> bool {
    request.validation || std::env::var("RADIORAY_VALIDATION").is_ok_and(|v| v == "1")
}

fn create_instance(entry: &ash::Entry, validation: bool, window: Option<&WindowHandles>) -> Result<ash::Instance> {
    let version = unsafe { entry.try_enumerate_instance_version() }.vk("vkEnumerateInstanceVersion")?;
    let version = version.unwrap_or(vk::API_VERSION_1_0);
    if version < vk::API_VERSION_1_2 {
        return Err(Error::NoDevice(format!(
            "the Vulkan loader supports only {}.{}; radioray needs Vulkan 1.2: {INSTALL_HINT}",
            vk::api_version_major(version),
            vk::api_version_minor(version)
        )));
    }
    let app = vk::ApplicationInfo::default()
        .application_name(c"radioray")
        .engine_name(c"radioray")
        .api_version(vk::API_VERSION_1_2);
    let mut layers = Vec::new();
    if validation {
        let available =
            unsafe { entry.enumerate_instance_layer_properties() }.vk("vkEnumerateInstanceLayerProperties")?;
        let found = available.iter().any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
        if !found {
            return Err(Error::NoDevice(
                "validation requested but VK_LAYER_KHRONOS_validation is not installed: run `ci/setup.sh` \
                 (Debian package vulkan-validationlayers)"
                    .into(),
            ));
        }
        layers.push(VALIDATION_LAYER.as_ptr());
    }
    let extensions =
        unsafe { entry.enumerate_instance_extension_properties(None) }.vk("vkEnumerateInstanceExtensionProperties")?;
    let has_debug_utils = extensions.iter().any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == debug_utils::NAME));
    let mut names = Vec::new();
    if has_debug_utils {
        names.push(debug_utils::NAME.as_ptr());
    }
    if let Some(w) = window {
        let surface = ash_window::enumerate_required_extensions(w.display).map_err(|e| {
            Error::NoDevice(format!(
                "this display has no Vulkan surface extension ({e}); render to a file with `radioray render`"
            ))
        })?;
        names.extend_from_slice(surface);
    }
    let info = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&names);
    unsafe { entry.create_instance(&info, None) }
        .map_err(|e| Error::NoDevice(format!("vkCreateInstance failed ({e}): {INSTALL_HINT}")))
}

fn has_debug_utils(entry: &ash::Entry) -> bool {
    unsafe { entry.enumerate_instance_extension_properties(None) }
        .map(|exts| exts.iter().any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == debug_utils::NAME)))
        .unwrap_or(false)
}

unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    let message = if data.is_null() {
        "(no message)".to_string()
    } else {
        unsafe { (*data).message_as_c_str() }.map(|m| m.to_string_lossy().into_owned()).unwrap_or_default()
    };
    VALIDATION_MESSAGES.fetch_add(1, Ordering::SeqCst);
    if !user.is_null() {
        // SAFETY: the user data is the context's counter, alive as long as the messenger.
        unsafe { (*(user as *const AtomicUsize)).fetch_add(1, Ordering::SeqCst) };
    }
    eprintln!("vulkan validation [{severity:?}]: {message}");
    vk::FALSE
}

fn query_devices(instance: &ash::Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>> {
    let physical = unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    let mut out = Vec::new();
    for (index, &pd) in physical.iter().enumerate() {
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver).push_next(&mut subgroup);
        unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
        let props = props2.properties;
        let limits = props.limits;
        let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
        // Prefer a compute-only queue family (async compute on desktop GPUs), else any with compute.
        let compute = families
            .iter()
            .enumerate()
            .filter(|(_, f)| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .min_by_key(|(_, f)| f.queue_flags.contains(vk::QueueFlags::GRAPHICS))
            .map(|(i, f)| (i as u32, f.timestamp_valid_bits));
        let text = |s: std::result::Result<&CStr, ()>| s.map(|c| c.to_string_lossy().into_owned()).unwrap_or_default();
        let ray_query_missing = ray_query_missing(instance, pd, props.api_version);
        let (buffer_device_address, max_buffer_size) = address_support(instance, pd, props.api_version);
        let memory = unsafe { instance.get_physical_device_memory_properties(pd) };
        let device_local_bytes = memory.memory_heaps[..memory.memory_heap_count as usize]
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .max()
            .unwrap_or(0);
        out.push((
            pd,
            DeviceInfo {
                index,
                name: text(props.device_name_as_c_str().map_err(|_| ())),
                device_type: props.device_type,
                api_version: props.api_version,
                driver_name: text(driver.driver_name_as_c_str().map_err(|_| ())),
                driver_info: text(driver.driver_info_as_c_str().map_err(|_| ())),
                max_storage_buffer_range: limits.max_storage_buffer_range,
                max_compute_work_group_count: limits.max_compute_work_group_count,
                max_compute_work_group_size: limits.max_compute_work_group_size,
                max_compute_work_group_invocations: limits.max_compute_work_group_invocations,
                subgroup_size: subgroup.subgroup_size,
                max_push_constants_size: limits.max_push_constants_size,
                timestamp_period: limits.timestamp_period,
                compute_queue_family: compute.map(|c| c.0),
                timestamp_valid_bits: compute.map(|c| c.1).unwrap_or(0),
                ray_query_missing,
                buffer_device_address,
                max_buffer_size,
                device_local_bytes,
            },
        ));
    }
    Ok(out)
}

/// The device extensions `--accel rayquery` enables.
const RAY_QUERY_EXTENSIONS: [&CStr; 3] =
    [ash::khr::ray_query::NAME, ash::khr::acceleration_structure::NAME, ash::khr::deferred_host_operations::NAME];

/// Whether the device has bufferDeviceAddress (an optional feature of Vulkan 1.2), and its
/// maxBufferSize where it reports one (Vulkan 1.3).
fn address_support(instance: &ash::Instance, pd: vk::PhysicalDevice, api_version: u32) -> (bool, Option<u64>) {
    if api_version < vk::API_VERSION_1_2 {
        return (false, None);
    }
    let mut v12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut features = vk::PhysicalDeviceFeatures2::default().push_next(&mut v12);
    unsafe { instance.get_physical_device_features2(pd, &mut features) };
    let max_buffer_size = (api_version >= vk::API_VERSION_1_3).then(|| {
        let mut m4 = vk::PhysicalDeviceMaintenance4Properties::default();
        let mut props = vk::PhysicalDeviceProperties2::default().push_next(&mut m4);
        unsafe { instance.get_physical_device_properties2(pd, &mut props) };
        m4.max_buffer_size
    });
    (v12.buffer_device_address == vk::TRUE, max_buffer_size)
}

/// What the device lacks for ray queries, in words, or None if it has it all.
fn ray_query_missing(instance: &ash::Instance, pd: vk::PhysicalDevice, api_version: u32) -> Option<String> {
    if api_version < vk::API_VERSION_1_2 {
        return Some("Vulkan 1.2".into());
    }
    let extensions = unsafe { instance.enumerate_device_extension_properties(pd) }.unwrap_or_default();
    let mut missing: Vec<String> = RAY_QUERY_EXTENSIONS
        .iter()
        .filter(|name| !extensions.iter().any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == **name)))
        .map(|name| name.to_string_lossy().into_owned())
        .collect();
    if missing.is_empty() {
        let mut accel = vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default();
        let mut query = vk::PhysicalDeviceRayQueryFeaturesKHR::default();
        let mut v12 = vk::PhysicalDeviceVulkan12Features::default();
        let mut features =
            vk::PhysicalDeviceFeatures2::default().push_next(&mut accel).push_next(&mut query).push_next(&mut v12);
        unsafe { instance.get_physical_device_features2(pd, &mut features) };
        for (have, name) in [
            (accel.acceleration_structure, "the accelerationStructure feature"),
            (query.ray_query, "the rayQuery feature"),
            (v12.buffer_device_address, "the bufferDeviceAddress feature"),
        ] {
            if have == vk::FALSE {
                missing.push(name.into());
            }
        }
    }
    (!missing.is_empty()).then(|| missing.join(", "))
}

/// Every Vulkan device the loader reports, for `radioray info`.
pub fn enumerate_devices() -> Result<Vec<DeviceInfo>> {
    let entry = load_entry()?;
    let instance = create_instance(&entry, false, None)?;
    let devices = query_devices(&instance);
    unsafe { instance.destroy_instance(None) };
    Ok(devices?.into_iter().map(|(_, info)| info).collect())
}

/// Picks the device: an explicit index or name substring, else the most capable type.
fn choose_device(
    devices: &[(vk::PhysicalDevice, DeviceInfo)],
    request: Option<&str>,
) -> Result<(vk::PhysicalDevice, DeviceInfo)> {
    let usable = |d: &DeviceInfo| d.compute_queue_family.is_some() && d.api_version >= vk::API_VERSION_1_2;
    let listing = || {
        devices
            .iter()
            .map(|(_, d)| format!("{}: {} ({})", d.index, d.name, d.type_name()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let chosen = match request {
        Some(req) => {
            let found = match req.trim().parse::<usize>() {
                Ok(index) => devices.iter().find(|(_, d)| d.index == index),
                Err(_) => {
                    let needle = req.to_lowercase();
                    devices.iter().find(|(_, d)| d.name.to_lowercase().contains(&needle))
                }
            };
            let found = found.ok_or_else(|| {
                Error::Input(format!("no Vulkan device matches '{req}'; the devices are: {}", listing()))
            })?;
            if !usable(&found.1) {
                return Err(Error::NoDevice(format!(
                    "device '{}' has no compute queue or no Vulkan 1.2; the devices are: {}",
                    found.1.name,
                    listing()
                )));
            }
            found
        }
        None => devices.iter().filter(|(_, d)| usable(d)).min_by_key(|(_, d)| (d.preference(), d.index)).ok_or_else(
            || {
                Error::NoDevice(if devices.is_empty() {
                    format!("no Vulkan device found: {INSTALL_HINT}")
                } else {
                    format!("no Vulkan 1.2 device with a compute queue (found: {}): {INSTALL_HINT}", listing())
                })
            },
        )?,
    };
    Ok(chosen.clone())
}

/// The window's surface; destroyed by `Shared` (or by `GpuContext::new` if it fails).
fn create_surface(
    entry: &ash::Entry,
    instance: &ash::Instance,
    w: &WindowHandles,
) -> Result<(ash::khr::surface::Instance, vk::SurfaceKHR)> {
    let surface = unsafe { ash_window::create_surface(entry, instance, w.display, w.window, None) }.map_err(|e| {
        Error::NoDevice(format!(
            "creating the window's Vulkan surface failed ({e}); render to a file with `radioray render`"
        ))
    })?;
    Ok((ash::khr::surface::Instance::new(entry, instance), surface))
}

/// The queue family (and its timestamp bits) that computes and presents to `surface`, if
/// the device has VK_KHR_swapchain and one.
fn present_family(
    instance: &ash::Instance,
    loader: &ash::khr::surface::Instance,
    surface: vk::SurfaceKHR,
    pd: vk::PhysicalDevice,
) -> Option<(u32, u32)> {
    let extensions = unsafe { instance.enumerate_device_extension_properties(pd) }.ok()?;
    if !extensions.iter().any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == ash::khr::swapchain::NAME)) {
        return None;
    }
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    families.iter().enumerate().find_map(|(i, f)| {
        let presents = unsafe { loader.get_physical_device_surface_support(pd, i as u32, surface) }.unwrap_or(false);
        (f.queue_flags.contains(vk::QueueFlags::COMPUTE) && presents).then_some((i as u32, f.timestamp_valid_bits))
    })
}

impl GpuContext {
    pub fn new(request: &DeviceRequest) -> Result<GpuContext> {
        check_fence_timeout()?;
        let validation = validation_wanted(request);
        let entry = load_entry()?;
        let instance = create_instance(&entry, validation, request.window.as_ref())?;
        // From here on, errors must destroy the instance, while the loader (`entry`) is
        // still loaded: calling into an unloaded loader crashes.
        let surface = match request.window.map(|w| create_surface(&entry, &instance, &w)).transpose() {
            Ok(s) => s,
            Err(e) => {
                unsafe { instance.destroy_instance(None) };
                return Err(e);
            }
        };
        match Self::with_instance(&entry, instance.clone(), request, validation, surface.clone()) {
            Ok(ctx) => Ok(ctx),
            Err(e) => {
                if let Some((loader, surface)) = surface {
                    unsafe { loader.destroy_surface(surface, None) };
                }
                unsafe { instance.destroy_instance(None) };
                Err(e)
            }
        }
    }

    fn with_instance(
        entry: &ash::Entry,
        instance: ash::Instance,
        request: &DeviceRequest,
        validation: bool,
        surface: Option<(ash::khr::surface::Instance, vk::SurfaceKHR)>,
    ) -> Result<GpuContext> {
        let env_device = std::env::var("RADIORAY_DEVICE").ok().filter(|s| !s.is_empty());
        let wanted = request.device.clone().or(env_device);
        let mut devices = query_devices(&instance)?;
        if let Some((loader, surface)) = &surface {
            for (pd, info) in devices.iter_mut() {
                let family = present_family(&instance, loader, *surface, *pd);
                info.compute_queue_family = family.map(|f| f.0);
                info.timestamp_valid_bits = family.map_or(0, |f| f.1);
            }
        }
        let (physical, info) = choose_device(&devices, wanted.as_deref()).map_err(|e| match (&surface, e) {
            (Some(_), Error::NoDevice(why)) => Error::NoDevice(format!(
                "no Vulkan device can present to the window ({why}); render to a file with `radioray render`"
            )),
            (_, e) => e,
        })?;
        let family = info.compute_queue_family.ok_or_else(|| Error::NoDevice("no compute queue".into()))?;

        let debug_utils_available = has_debug_utils(entry);
        let counter = Arc::new(AtomicUsize::new(0));
        // What exists so far, destroyed in reverse order if a later step fails (the caller
        // then destroys the instance).
        let mut partial = Partial { debug: None, device: None, allocator: None, command_pool: vk::CommandPool::null() };
        partial.debug = if debug_utils_available && validation {
            let loader = debug_utils::Instance::new(entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(debug_callback))
                .user_data(Arc::as_ptr(&counter) as *mut c_void);
            let messenger =
                unsafe { loader.create_debug_utils_messenger(&info, None) }.vk("vkCreateDebugUtilsMessengerEXT")?;
            Some((loader, messenger))
        } else {
            None
        };

        let accel = super::accel::resolve(request.accel, &info)?;
        // Ray queries are enabled wherever the device has them and `bvh` was not asked for
        // (so `auto` on a CPU device can still switch to them: the rays bench does).
        let ray_query = super::accel::enable_ray_query(request.accel, &info);
        let priorities = [1.0f32];
        let queue_info =
            [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&priorities)];
        // Ray queries' extensions and features are enabled only where they may be used, so
        // `--accel bvh` creates the device it always did; a window adds VK_KHR_swapchain.
        let mut extension_names: Vec<*const std::ffi::c_char> =
            if ray_query { RAY_QUERY_EXTENSIONS.iter().map(|n| n.as_ptr()).collect() } else { Vec::new() };
        if surface.is_some() {
            extension_names.push(ash::khr::swapchain::NAME.as_ptr());
        }
        let mut accel_features =
            vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default().acceleration_structure(true);
        let mut query_features = vk::PhysicalDeviceRayQueryFeaturesKHR::default().ray_query(true);
        // Enabled wherever the device has it: a scene past maxStorageBufferRange needs it,
        // and that is known only once a scene is prepared.
        let buffer_device_address = info.buffer_device_address;
        let mut v12_features = vk::PhysicalDeviceVulkan12Features::default().buffer_device_address(true);
        let mut device_info =
            vk::DeviceCreateInfo::default().queue_create_infos(&queue_info).enabled_extension_names(&extension_names);
        if ray_query {
            device_info = device_info.push_next(&mut accel_features).push_next(&mut query_features);
        }
        if buffer_device_address {
            device_info = device_info.push_next(&mut v12_features);
        }
        let device = unsafe { instance.create_device(physical, &device_info, None) }.vk("vkCreateDevice")?;
        partial.device = Some(device.clone());
        let queue = unsafe { device.get_device_queue(family, 0) };
        partial.allocator = Some(
            Allocator::new(&AllocatorCreateDesc {
                instance: instance.clone(),
                device: device.clone(),
                physical_device: physical,
                debug_settings: Default::default(),
                // The scene's growing arrays, and acceleration-structure inputs and storage,
                // are addressed by device address.
                buffer_device_address,
                allocation_sizes: Default::default(),
            })
            .map_err(|e| Error::Gpu(format!("creating the memory allocator failed: {e}")))?,
        );
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        partial.command_pool = unsafe { device.create_command_pool(&pool_info, None) }.vk("vkCreateCommandPool")?;
        let (pipeline_cache, pipeline_cache_path) = super::pipeline::load_pipeline_cache(&device, &info);
        let debug_device = debug_utils_available.then(|| debug_utils::Device::new(&instance, &device));
        let accel_loader = ray_query.then(|| ash::khr::acceleration_structure::Device::new(&instance, &device));

        // Nothing below fails: the objects move from `partial` into `Shared`, whose Drop
        // destroys them from now on.
        let (debug, allocator, command_pool) = (partial.debug.take(), partial.allocator.take(), partial.command_pool);
        partial.device = None;
        let shared = Arc::new(Shared {
            _entry: entry.clone(),
            instance,
            debug,
            debug_device,
            device,
            physical,
            allocator: ManuallyDrop::new(Mutex::new(allocator.expect("created above"))),
            queue,
            command_pool,
            pipeline_cache,
            pipeline_cache_path,
            accel_loader,
            surface,
            validation_messages: counter,
            abandoned: AtomicBool::new(false),
        });
        shared.name(shared.queue, "radioray compute queue");
        shared.name(shared.command_pool, "radioray command pool");
        shared.name(shared.pipeline_cache, "radioray pipeline cache");
        let scene_addresses = std::sync::atomic::AtomicBool::new(false);
        let scene_addresses_forced = std::sync::atomic::AtomicU8::new(forced_code(scene_addresses_forced()));
        Ok(GpuContext {
            shared,
            info,
            validation,
            accel,
            scene_addresses,
            scene_addresses_forced,
            buffer_device_address,
        })
    }

    /// Whether the kernels read the arrays that grow with the scene (nodes, primitives,
    /// texture coordinates, texels, mesh-cluster nodes) through buffer device addresses, so
    /// that device memory, not maxStorageBufferRange, bounds a scene (the `_da` and `_rq`
    /// kernels of src/gpu/shaders.rs). Ray queries always do; the compute traversal does for
    /// the scene [`GpuContext::choose_scene_addresses`] chose it for.
    pub fn scene_addresses(&self) -> bool {
        self.accel == AccelKind::RayQuery || self.scene_addresses.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Chooses how the kernels read the next scene, whose largest growing array has
    /// `largest` bytes: bound as storage buffers where it fits maxStorageBufferRange (on
    /// lavapipe bound reads trace 25-30 % more rays per second than addressed ones), through
    /// device addresses where it does not and the device has bufferDeviceAddress.
    /// `RADIORAY_SCENE_ADDRESSES` = 1 or 0 forces either.
    pub fn choose_scene_addresses(&self, largest: u64) -> Result<()> {
        let forced = match self.scene_addresses_forced.load(std::sync::atomic::Ordering::Relaxed) {
            1 => Some(false),
            2 => Some(true),
            _ => None,
        };
        let wanted = match forced {
            Some(true) if !self.buffer_device_address => {
                return Err(Error::Input(format!(
                    "device addresses were asked for (RADIORAY_SCENE_ADDRESSES=1), but {} has no \
                     bufferDeviceAddress feature; unset it",
                    self.info.name
                )))
            }
            Some(forced) => forced,
            None => self.buffer_device_address && largest > self.info.max_storage_buffer_range as u64,
        };
        self.scene_addresses.store(wanted, std::sync::atomic::Ordering::Relaxed);
        Ok(())
    }

    /// Forces how the scenes prepared from now on are read (Some(true): through device
    /// addresses, Some(false): bound), or lets their size choose (None); as
    /// `RADIORAY_SCENE_ADDRESSES`, which sets it at creation.
    pub fn force_scene_addresses(&self, forced: Option<bool>) {
        self.scene_addresses_forced.store(forced_code(forced), std::sync::atomic::Ordering::Relaxed);
    }

    /// Whether the device was created with ray queries (so `set_accel(RayQuery)` works).
    pub fn ray_query_enabled(&self) -> bool {
        self.shared.accel_loader.is_some()
    }

    /// The traversal the kernels use now.
    pub fn accel(&self) -> AccelKind {
        self.accel
    }

    /// Switches the traversal: `bvh` always; `rayquery` only on a context created with it
    /// (ray queries' extensions are enabled at device creation). Scenes prepared before
    /// keep the acceleration structures they were built with.
    pub fn set_accel(&mut self, kind: AccelKind) -> Result<()> {
        if kind == AccelKind::RayQuery && self.shared.accel_loader.is_none() {
            return Err(Error::Input(format!(
                "{}: this context was created without ray queries ({}); create it with --accel rayquery or auto on a device that has them",
                self.info.name,
                self.info.ray_query_missing.as_deref().unwrap_or("--accel bvh was given")
            )));
        }
        self.accel = kind;
        Ok(())
    }

    pub(crate) fn device(&self) -> &ash::Device {
        &self.shared.device
    }

    fn check_not_abandoned(&self) -> Result<()> {
        if self.shared.abandoned.load(Ordering::SeqCst) {
            return Err(Error::Gpu("an earlier GPU submission never finished; the device is abandoned".into()));
        }
        Ok(())
    }

    /// Validation warnings and errors reported for this context (its own messenger), so a
    /// check after a render blames only that render's context.
    pub fn validation_messages(&self) -> usize {
        self.shared.validation_messages.load(Ordering::SeqCst)
    }

    /// The counter behind [`validation_messages`](Self::validation_messages), for a test
    /// harness that checks it after every test.
    pub fn validation_counter(&self) -> Arc<AtomicUsize> {
        self.shared.validation_messages.clone()
    }

    /// Records commands into a one-time command buffer and submits it without waiting: the
    /// returned [`Submission`] waits (and frees the buffer) when asked or dropped. Several in
    /// flight keep the device busy between them; the queue runs them in submission order.
    pub fn submit_nowait<F>(&self, name: &str, record: F) -> Result<Submission>
    where
        F: FnOnce(&ash::Device, vk::CommandBuffer),
    {
        self.check_not_abandoned()?;
        let device = self.device();
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.shared.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let cmd = unsafe { device.allocate_command_buffers(&alloc) }.vk("vkAllocateCommandBuffers")?[0];
        self.shared.name(cmd, name);
        let mut pending = Submission { shared: self.shared.clone(), cmd, fence: vk::Fence::null(), submitted: false };
        let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        unsafe { device.begin_command_buffer(cmd, &begin) }.vk("vkBeginCommandBuffer")?;
        record(device, cmd);
        unsafe { device.end_command_buffer(cmd) }.vk("vkEndCommandBuffer")?;
        pending.fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }.vk("vkCreateFence")?;
        self.shared.name(pending.fence, name);
        let cmds = [cmd];
        let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
        unsafe { device.queue_submit(self.shared.queue, &submit, pending.fence) }.vk("vkQueueSubmit")?;
        pending.submitted = true;
        Ok(pending)
    }

    /// Records commands into a one-time command buffer, submits it and waits for it.
    /// Every submission is short (a tile, an upload), so a desktop watchdog never fires.
    pub fn submit<F>(&self, name: &str, record: F) -> Result<()>
    where
        F: FnOnce(&ash::Device, vk::CommandBuffer),
    {
        self.check_not_abandoned()?;
        let device = self.device();
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(self.shared.command_pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let cmd = unsafe { device.allocate_command_buffers(&alloc) }.vk("vkAllocateCommandBuffers")?[0];
        self.shared.name(cmd, name);
        let mut in_flight = false;
        let result = (|| {
            let begin = vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
            unsafe { device.begin_command_buffer(cmd, &begin) }.vk("vkBeginCommandBuffer")?;
            record(device, cmd);
            unsafe { device.end_command_buffer(cmd) }.vk("vkEndCommandBuffer")?;
            let fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }.vk("vkCreateFence")?;
            self.shared.name(fence, name);
            let cmds = [cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            if let Err(e) = unsafe { device.queue_submit(self.shared.queue, &submit, fence) } {
                unsafe { device.destroy_fence(fence, None) };
                return Err(e).vk("vkQueueSubmit");
            }
            match unsafe { device.wait_for_fences(&[fence], true, fence_timeout_ns()) } {
                Ok(()) => {
                    unsafe { device.destroy_fence(fence, None) };
                    Ok(())
                }
                Err(e) => {
                    // The commands may still run: the fence and the command buffer stay.
                    in_flight = true;
                    Err(abandon(&self.shared, name, e))
                }
            }
        })();
        if !in_flight {
            unsafe { device.free_command_buffers(self.shared.command_pool, &[cmd]) };
        }
        result
    }
}

/// A wait that timed out or found the device lost: the device is marked abandoned (Drop
/// will neither wait for it nor destroy what it may still use) and the error says so.
fn abandon(shared: &Shared, name: &str, e: vk::Result) -> Error {
    shared.abandoned.store(true, Ordering::SeqCst);
    ANY_ABANDONED.store(true, Ordering::SeqCst);
    let what = if e == vk::Result::TIMEOUT {
        format!(
            "did not finish within {} ms (a hung device, or a shader that never ends; RADIORAY_FENCE_TIMEOUT_MS sets \
             the limit)",
            fence_timeout_ns() / 1_000_000
        )
    } else {
        format!("failed while waiting: {e}")
    };
    Error::Gpu(format!("GPU submission '{name}' {what}; the device is abandoned and no further work is submitted"))
}

/// The objects `with_instance` has created so far; on an early return they are destroyed
/// in reverse order, so a failed start leaks no device and no messenger.
struct Partial {
    debug: Option<(debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    device: Option<ash::Device>,
    allocator: Option<Allocator>,
    command_pool: vk::CommandPool,
}

impl Drop for Partial {
    fn drop(&mut self) {
        unsafe {
            if let Some(device) = self.device.take() {
                if self.command_pool != vk::CommandPool::null() {
                    device.destroy_command_pool(self.command_pool, None);
                }
                // The allocator frees its memory blocks, which needs the device.
                drop(self.allocator.take());
                device.destroy_device(None);
            }
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
        }
    }
}

/// A command buffer submitted by [`GpuContext::submit_nowait`]; waited for and freed by
/// [`wait`](Submission::wait) or on drop.
pub struct Submission {
    shared: Arc<Shared>,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    submitted: bool,
}

impl Submission {
    /// Waits until the device has run the commands.
    pub fn wait(mut self) -> Result<()> {
        self.finish()
    }

    fn finish(&mut self) -> Result<()> {
        let device = &self.shared.device;
        if self.submitted {
            self.submitted = false;
            if let Err(e) = unsafe { device.wait_for_fences(&[self.fence], true, fence_timeout_ns()) } {
                // Still possibly running: leak the fence and the command buffer.
                self.fence = vk::Fence::null();
                self.cmd = vk::CommandBuffer::null();
                return Err(abandon(&self.shared, "a submission", e));
            }
        }
        if self.fence != vk::Fence::null() {
            unsafe { device.destroy_fence(self.fence, None) };
            self.fence = vk::Fence::null();
        }
        if self.cmd != vk::CommandBuffer::null() {
            unsafe { device.free_command_buffers(self.shared.command_pool, &[self.cmd]) };
            self.cmd = vk::CommandBuffer::null();
        }
        Ok(())
    }
}

impl Drop for Submission {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}
