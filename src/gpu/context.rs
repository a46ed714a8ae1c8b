//! Instance, physical-device choice, logical device, queue, allocator and one-shot
//! command submission. Headless: no surface or swapchain extension is ever enabled.

use super::debug::{messenger_create_info, DebugMessenger, ValidationLog};
use super::fault::{FaultInjection, FaultPlan};
use crate::error::{Error, Result, VkResultExt};
use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use std::ffi::{c_char, CStr};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How much validation to turn on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Validation {
    /// No layer.
    #[default]
    Off,
    /// `VK_LAYER_KHRONOS_validation` with a debug messenger.
    On,
    /// As `On`, plus synchronization validation.
    Synchronization,
}

/// How to open a device: which one, with how much validation, how long to wait.
#[derive(Clone, Debug)]
pub struct ContextOptions {
    /// Pick the first device whose name contains this (case-insensitive).
    pub device: Option<String>,
    /// Validation layer setting.
    pub validation: Validation,
    /// How long to wait for the GPU before reporting it hung.
    pub fence_timeout: Duration,
    /// Where validation messages go; a new log when `None`. Sharing a log lets a
    /// caller read the messages of a renderer that failed to be created.
    pub validation_log: Option<Arc<ValidationLog>>,
    /// A failure to inject, for testing error paths (also `LIGHTSUM_FAULT`).
    pub fault: Option<FaultInjection>,
    /// Apply specialization constants to the SPIR-V before the driver sees it
    /// (`crate::gpu::specialize`), which makes a pipeline several times cheaper to
    /// create on lavapipe. Off (also `LIGHTSUM_SPECIALIZE=0`), the driver gets the
    /// whole module and the constants, as Vulkan defines.
    pub specialize_spirv: bool,
}

impl Default for ContextOptions {
    fn default() -> Self {
        Self {
            device: None,
            validation: Validation::Off,
            fence_timeout: Duration::from_secs(300),
            validation_log: None,
            fault: None,
            specialize_spirv: true,
        }
    }
}

impl ContextOptions {
    fn validate(&self) -> Result<()> {
        if self.fence_timeout.is_zero() {
            return Err(Error::invalid(
                "fence_timeout",
                "0 s would report every submission as hung",
            ));
        }
        Ok(())
    }

    /// Defaults overridden by `LIGHTSUM_DEVICE` (a name substring),
    /// `LIGHTSUM_VALIDATION` (`1`/`on`, `sync`, or `0`/`off`), `LIGHTSUM_FAULT`
    /// (see [`FaultInjection::parse`]) and `LIGHTSUM_SPECIALIZE` (`0`/`off`).
    pub fn from_env() -> Result<Self> {
        let mut options = Self::default();
        if let Ok(f) = std::env::var("LIGHTSUM_FAULT") {
            if !f.is_empty() {
                options.fault = Some(FaultInjection::parse(&f)?);
            }
        }
        if let Ok(name) = std::env::var("LIGHTSUM_DEVICE") {
            if !name.is_empty() {
                options.device = Some(name);
            }
        }
        if let Ok(v) = std::env::var("LIGHTSUM_SPECIALIZE") {
            options.specialize_spirv = match v.to_ascii_lowercase().as_str() {
                "0" | "off" | "false" => false,
                "" | "1" | "on" | "true" => true,
                other => {
                    return Err(Error::invalid(
                        "LIGHTSUM_SPECIALIZE",
                        format!("`{other}` is not one of 0, 1"),
                    ))
                }
            };
        }
        if let Ok(v) = std::env::var("LIGHTSUM_VALIDATION") {
            options.validation = match v.to_ascii_lowercase().as_str() {
                "" | "0" | "off" | "false" => Validation::Off,
                "1" | "on" | "true" => Validation::On,
                "sync" | "2" => Validation::Synchronization,
                other => {
                    return Err(Error::invalid(
                        "LIGHTSUM_VALIDATION",
                        format!("`{other}` is not one of 0, 1, sync"),
                    ))
                }
            };
        }
        Ok(options)
    }
}

/// What was chosen, for `lightsum info` and for benchmark reports.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    /// Device name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// Discrete, integrated, CPU…
    pub device_type: String,
    /// Vulkan API version the device supports, as `major.minor.patch`.
    pub api_version: String,
    /// Driver name and info string (from Vulkan 1.2 driver properties).
    pub driver: String,
    /// Vendor and device id.
    pub vendor_id: u32,
    /// PCI device id.
    pub device_id: u32,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period_ns: f32,
    /// Whether the queue can write timestamps.
    pub timestamps: bool,
    /// Limits that matter to lightsum.
    pub max_image_dimension_2d: u32,
    /// Largest storage buffer range in bytes.
    pub max_storage_buffer_range: u32,
    /// Largest texel buffer, in texels.
    pub max_texel_buffer_elements: u32,
    /// Largest compute dispatch per dimension.
    pub max_compute_work_group_count: [u32; 3],
    /// Largest invocations per workgroup.
    pub max_compute_work_group_invocations: u32,
    /// Shared memory per workgroup in bytes.
    pub max_compute_shared_memory_size: u32,
    /// Push constant bytes.
    pub max_push_constants_size: u32,
    /// Invocations per subgroup in compute shaders (a divisor of 64).
    pub subgroup_size: u32,
    /// Total device-local heap size in bytes.
    pub device_local_bytes: u64,
    /// The devices that were not chosen.
    pub other_devices: Vec<String>,
}

impl DeviceInfo {
    /// Whether the device runs on the CPU (lavapipe, SwiftShader).
    pub fn is_cpu(&self) -> bool {
        self.device_type == device_type_name(vk::PhysicalDeviceType::CPU)
    }

    /// Opens the device `options` choose and describes it, without building any
    /// pipeline (for `lightsum info`).
    pub fn query(options: &ContextOptions) -> Result<DeviceInfo> {
        Ok(Context::new(options)?.info.clone())
    }
}

fn version_string(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

/// The one command buffer and fence every submission reuses (each submission is
/// waited for before the next is recorded).
struct Submitter {
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
}

impl Submitter {
    /// A pool with one resettable command buffer, and a fence. On failure destroys
    /// what it made.
    fn new(device: &ash::Device, queue_family: u32) -> Result<Self> {
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        let pool =
            unsafe { device.create_command_pool(&pool_info, None) }.vk("vkCreateCommandPool")?;
        let alloc_info = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        let made = unsafe { device.allocate_command_buffers(&alloc_info) }
            .vk("vkAllocateCommandBuffers")
            .and_then(|cmds| {
                let fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }
                    .vk("vkCreateFence")?;
                Ok((cmds[0], fence))
            });
        match made {
            Ok((cmd, fence)) => Ok(Self { pool, cmd, fence }),
            Err(e) => {
                unsafe { device.destroy_command_pool(pool, None) };
                Err(e)
            }
        }
    }

    fn destroy(&self, device: &ash::Device) {
        unsafe {
            device.destroy_fence(self.fence, None);
            device.destroy_command_pool(self.pool, None);
        }
    }
}

/// A headless Vulkan device with one graphics+compute queue and a memory allocator.
pub struct Context {
    _entry: ash::Entry,
    pub(crate) instance: ash::Instance,
    debug: Option<DebugMessenger>,
    debug_utils: Option<ash::ext::debug_utils::Device>,
    pub(crate) device: ash::Device,
    pub(crate) queue: vk::Queue,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    submitter: Mutex<Submitter>,
    validation_log: Arc<ValidationLog>,
    fence_timeout: Duration,
    info: DeviceInfo,
    pub(crate) faults: FaultPlan,
    /// [`ContextOptions::specialize_spirv`].
    pub(crate) specialize_spirv: bool,
    /// Set once a submission saw the device lost or hung: later work is refused.
    lost: AtomicBool,
    /// Whether the instance and device are ours to destroy (false for interop).
    owned: bool,
}

impl Context {
    /// Opens the Vulkan loader, picks a device and creates the logical device.
    pub fn new(options: &ContextOptions) -> Result<Self> {
        options.validate()?;
        let entry =
            unsafe { ash::Entry::load() }.map_err(|e| Error::NoVulkanLoader(e.to_string()))?;
        let validation_log = options.validation_log.clone().unwrap_or_default();
        let has_debug_utils = check_instance_support(&entry, options.validation)?;
        let instance =
            create_instance(&entry, options.validation, has_debug_utils, &validation_log)?;

        // From here on, destroy the instance if anything fails.
        let debug = if options.validation != Validation::Off {
            match DebugMessenger::new(&entry, &instance, validation_log.clone()) {
                Ok(d) => Some(d),
                Err(result) => {
                    unsafe { instance.destroy_instance(None) };
                    return Err(Error::from_vk("vkCreateDebugUtilsMessengerEXT", result));
                }
            }
        } else {
            None
        };
        let destroy_instance = |mut debug: Option<DebugMessenger>| unsafe {
            if let Some(d) = debug.as_mut() {
                d.destroy();
            }
            instance.destroy_instance(None);
        };

        let picked = match pick_device(&instance, options.device.as_deref()) {
            Ok(p) => p,
            Err(e) => {
                destroy_instance(debug);
                return Err(e);
            }
        };
        let opened = match open_device(&instance, picked.physical, picked.queue_family) {
            Ok(o) => o,
            Err(e) => {
                destroy_instance(debug);
                return Err(e);
            }
        };

        let queue = opened.queue;
        let debug_utils =
            has_debug_utils.then(|| ash::ext::debug_utils::Device::new(&instance, &opened.device));
        let ctx = Self {
            _entry: entry,
            instance,
            debug,
            debug_utils,
            device: opened.device,
            queue,
            allocator: ManuallyDrop::new(Mutex::new(opened.allocator)),
            submitter: Mutex::new(opened.submitter),
            validation_log,
            fence_timeout: options.fence_timeout,
            info: picked.info,
            faults: FaultPlan::new(options.fault),
            specialize_spirv: options.specialize_spirv,
            lost: AtomicBool::new(false),
            owned: true,
        };
        ctx.name_submitter();
        ctx.set_name(queue, "lightsum.queue");
        Ok(ctx)
    }

    /// A context on a device the caller created and keeps ownership of.
    ///
    /// # Safety
    /// See [`crate::interop::VulkanDevice`]: the handles are valid, belong together,
    /// and outlive the context; the caller does not use `queue` while the context
    /// records or submits.
    pub(crate) unsafe fn from_external(
        device: crate::interop::VulkanDevice,
        options: &ContextOptions,
    ) -> Result<Self> {
        options.validate()?;
        let crate::interop::VulkanDevice {
            entry,
            instance,
            physical_device,
            device,
            queue_family_index,
            queue,
            debug_utils,
        } = device;
        let (props, family_props) =
            check_external_device(&instance, physical_device, queue_family_index)?;
        let info = describe(
            &instance,
            physical_device,
            &props,
            &family_props,
            Vec::new(),
        );
        let (allocator, submitter) =
            allocator_and_submitter(&instance, &device, physical_device, queue_family_index)?;
        let debug_utils =
            debug_utils.then(|| ash::ext::debug_utils::Device::new(&instance, &device));
        let ctx = Self {
            _entry: entry,
            instance,
            debug: None,
            debug_utils,
            device,
            queue,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            submitter: Mutex::new(submitter),
            validation_log: options.validation_log.clone().unwrap_or_default(),
            fence_timeout: options.fence_timeout,
            info,
            faults: FaultPlan::new(options.fault),
            specialize_spirv: options.specialize_spirv,
            lost: AtomicBool::new(false),
            owned: false,
        };
        ctx.name_submitter();
        Ok(ctx)
    }

    /// The chosen device.
    pub fn info(&self) -> &DeviceInfo {
        &self.info
    }

    /// The validation messages so far (empty when validation is off). The returned
    /// handle stays valid after the context is dropped.
    pub fn validation_log(&self) -> Arc<ValidationLog> {
        self.validation_log.clone()
    }

    fn name_submitter(&self) {
        let s = self.submitter.lock().unwrap_or_else(|e| e.into_inner());
        self.set_name(s.pool, "lightsum.command_pool");
        self.set_name(s.fence, "lightsum.fence");
    }

    /// Names a Vulkan object for validation messages and debuggers.
    pub(crate) fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(utils) = &self.debug_utils else {
            return;
        };
        let Ok(name) = std::ffi::CString::new(name) else {
            return;
        };
        let info = vk::DebugUtilsObjectNameInfoEXT::default()
            .object_handle(handle)
            .object_name(&name);
        // Naming is a debugging aid; failing to name is not an error.
        let _ = unsafe { utils.set_debug_utils_object_name(&info) };
    }

    pub(crate) fn allocator(&self) -> MutexGuard<'_, Allocator> {
        self.allocator.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Number of live device-memory allocations (0 once everything is freed).
    pub fn live_allocations(&self) -> usize {
        self.allocator().generate_report().allocations.len()
    }

    /// Records a submission with a [`Recorder`] (which derives its barriers), submits
    /// it and waits for it; images keep the layouts it left them in.
    ///
    /// [`Recorder`]: super::recorder::Recorder
    pub(crate) fn record_and_wait<'a, T>(
        &'a self,
        what: &'static str,
        record: impl FnOnce(&mut super::recorder::Recorder<'a>) -> T,
    ) -> Result<T> {
        let mut out = None;
        let mut recorder = None;
        let result = self.submit_and_wait(what, |cmd| {
            let mut r = super::recorder::Recorder::new(self, cmd);
            out = Some(record(&mut r));
            r.flush();
            recorder = Some(r);
        });
        if let Some(r) = recorder {
            r.finish(result.is_ok());
        }
        result.map(|()| out.expect("recorded"))
    }

    /// Records commands with `record`, submits them and waits (bounded by the fence
    /// timeout). `what` names the work in errors.
    pub(crate) fn submit_and_wait(
        &self,
        what: &'static str,
        record: impl FnOnce(vk::CommandBuffer),
    ) -> Result<()> {
        if self.lost.load(Ordering::Relaxed) {
            return Err(Error::DeviceLost(what));
        }
        let submitter = self.submitter.lock().unwrap_or_else(|e| e.into_inner());
        let d = &self.device;
        let (cmd, fence) = (submitter.cmd, submitter.fence);
        self.set_name(cmd, what);
        unsafe { d.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty()) }
            .vk("vkResetCommandBuffer")?;
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        unsafe { d.begin_command_buffer(cmd, &begin) }.vk("vkBeginCommandBuffer")?;
        record(cmd);
        unsafe { d.end_command_buffer(cmd) }.vk("vkEndCommandBuffer")?;
        unsafe { d.reset_fences(&[fence]) }.vk("vkResetFences")?;
        let cmds = [cmd];
        let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
        let result = unsafe { d.queue_submit(self.queue, &submit, fence) }
            .vk("vkQueueSubmit")
            .and_then(|()| {
                let timeout = u64::try_from(self.fence_timeout.as_nanos()).unwrap_or(u64::MAX);
                match unsafe { d.wait_for_fences(&[fence], true, timeout) } {
                    Ok(()) => Ok(()),
                    Err(vk::Result::TIMEOUT) => Err(Error::Timeout {
                        what,
                        seconds: self.fence_timeout.as_secs_f64(),
                    }),
                    Err(r) => Err(r).vk("vkWaitForFences"),
                }
            });
        if result.as_ref().is_err_and(Error::is_device_lost) {
            self.lost.store(true, Ordering::Relaxed);
        }
        // After a real timeout the GPU may still use the command buffer: the lost flag
        // keeps it from being reset or recorded again.
        // An injected fault strikes after the work really finished, so that nothing
        // is left in flight and teardown can be checked for leaks.
        if let (Ok(()), Some(e)) = (&result, self.faults.wait_fault(what, self.fence_timeout)) {
            self.lost.store(true, Ordering::Relaxed);
            return Err(e);
        }
        result
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        unsafe {
            // Every submission was waited for; on a shared device, idling it would
            // also wait for the caller's work.
            if self.owned {
                let _ = self.device.device_wait_idle();
            }
            self.submitter
                .get_mut()
                .unwrap_or_else(|e| e.into_inner())
                .destroy(&self.device);
            ManuallyDrop::drop(&mut self.allocator);
            if !self.owned {
                return;
            }
            self.device.destroy_device(None);
            if let Some(d) = self.debug.as_mut() {
                d.destroy();
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// Whether the loader offers what `validation` needs (the layer, and
/// VK_EXT_debug_utils for its messages); returns whether it offers debug utils.
fn check_instance_support(entry: &ash::Entry, validation: Validation) -> Result<bool> {
    let layers = unsafe { entry.enumerate_instance_layer_properties() }
        .vk("vkEnumerateInstanceLayerProperties")?;
    let has_layer = |name: &CStr| {
        layers
            .iter()
            .any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == name))
    };
    let extensions = unsafe { entry.enumerate_instance_extension_properties(None) }
        .vk("vkEnumerateInstanceExtensionProperties")?;
    let has_debug_utils = extensions.iter().any(|e| {
        e.extension_name_as_c_str()
            .is_ok_and(|n| n == ash::ext::debug_utils::NAME)
    });

    let validate = validation != Validation::Off;
    if validate && !has_layer(VALIDATION_LAYER) {
        return Err(Error::Unsupported(
            "validation was requested but VK_LAYER_KHRONOS_validation is not installed \
             (Debian package `vulkan-validationlayers`)"
                .into(),
        ));
    }
    if validate && !has_debug_utils {
        return Err(Error::Unsupported(
            "validation needs VK_EXT_debug_utils, which the loader does not offer".into(),
        ));
    }
    Ok(has_debug_utils)
}

/// A Vulkan 1.2 instance with the validation layer (and its messenger) as
/// `validation` asks, and debug utils where the loader has them.
fn create_instance(
    entry: &ash::Entry,
    validation: Validation,
    has_debug_utils: bool,
    validation_log: &Arc<ValidationLog>,
) -> Result<ash::Instance> {
    let validate = validation != Validation::Off;
    let app_name = c"lightsum";
    let app_info = vk::ApplicationInfo::default()
        .application_name(app_name)
        .application_version(1)
        .engine_name(app_name)
        .engine_version(1)
        .api_version(vk::API_VERSION_1_2);
    let layer_ptrs: Vec<*const c_char> = if validate {
        vec![VALIDATION_LAYER.as_ptr()]
    } else {
        Vec::new()
    };
    let mut ext_ptrs: Vec<*const c_char> = Vec::new();
    if has_debug_utils {
        ext_ptrs.push(ash::ext::debug_utils::NAME.as_ptr());
    }
    let enabled_features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut validation_features =
        vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_features);
    // Also catches messages from vkCreateInstance/vkDestroyInstance themselves.
    let mut instance_messenger = messenger_create_info(validation_log);
    let mut instance_info = vk::InstanceCreateInfo::default()
        .application_info(&app_info)
        .enabled_layer_names(&layer_ptrs)
        .enabled_extension_names(&ext_ptrs);
    if validate {
        instance_info = instance_info.push_next(&mut instance_messenger);
    }
    if validation == Validation::Synchronization {
        instance_info = instance_info.push_next(&mut validation_features);
    }
    unsafe { entry.create_instance(&instance_info, None) }.map_err(|r| match r {
        vk::Result::ERROR_INCOMPATIBLE_DRIVER => Error::NoDevice {
            required: "1.2".into(),
            detail: " (the loader found no compatible driver)".into(),
        },
        result => Error::from_vk("vkCreateInstance", result),
    })
}

struct Picked {
    physical: vk::PhysicalDevice,
    queue_family: u32,
    info: DeviceInfo,
}

fn device_type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
        vk::PhysicalDeviceType::CPU => "CPU",
        _ => "other",
    }
}

fn type_rank(t: vk::PhysicalDeviceType) -> u32 {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => 0,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 3,
        _ => 4,
    }
}

/// What lightsum needs of subgroups and this device lacks, if anything: vote,
/// shuffle (the shade pass), arithmetic (the tile bounds) and ballot (the far
/// field's block cuts) in compute shaders, and
/// subgroups that tile the shade pass's 64-invocation workgroups exactly (so every
/// subgroup is full).
fn missing_subgroup_support(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
) -> Option<String> {
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut subgroup);
    unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
    let needed = vk::SubgroupFeatureFlags::BASIC
        | vk::SubgroupFeatureFlags::VOTE
        | vk::SubgroupFeatureFlags::SHUFFLE
        | vk::SubgroupFeatureFlags::ARITHMETIC
        | vk::SubgroupFeatureFlags::BALLOT;
    if !subgroup
        .supported_stages
        .contains(vk::ShaderStageFlags::COMPUTE)
    {
        Some("no subgroup operations in compute shaders".into())
    } else if !subgroup.supported_operations.contains(needed) {
        Some(format!(
            "no subgroup {:?} operations",
            needed & !subgroup.supported_operations
        ))
    } else if subgroup.subgroup_size == 0 || 64 % subgroup.subgroup_size != 0 {
        Some(format!(
            "subgroups of {} invocations (lightsum needs a divisor of 64)",
            subgroup.subgroup_size
        ))
    } else {
        None
    }
}

fn pick_device(instance: &ash::Instance, filter: Option<&str>) -> Result<Picked> {
    let physicals =
        unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    let mut candidates = Vec::new();
    let mut rejected = Vec::new();
    for physical in physicals {
        let props = unsafe { instance.get_physical_device_properties(physical) };
        let name = props
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let label = format!("{name} ({})", device_type_name(props.device_type));
        if props.api_version < vk::API_VERSION_1_2 {
            rejected.push(format!(
                "{label}: Vulkan {} < 1.2",
                version_string(props.api_version)
            ));
            continue;
        }
        if let Some(f) = filter {
            if !name.to_lowercase().contains(&f.to_lowercase()) {
                rejected.push(format!("{label}: name does not contain `{f}`"));
                continue;
            }
        }
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
        let Some(family) = families.iter().position(|f| f.queue_flags.contains(wanted)) else {
            rejected.push(format!("{label}: no graphics+compute queue"));
            continue;
        };
        if let Some(why) = missing_subgroup_support(instance, physical) {
            rejected.push(format!("{label}: {why}"));
            continue;
        }
        candidates.push((physical, props, family as u32, families[family], label));
    }
    candidates.sort_by_key(|c| type_rank(c.1.device_type));
    let others: Vec<String> = candidates.iter().skip(1).map(|c| c.4.clone()).collect();
    let Some((physical, props, queue_family, family_props, _)) = candidates.into_iter().next()
    else {
        let required = match filter {
            Some(f) => format!("1.2 graphics+compute (name containing `{f}`)"),
            None => "1.2 graphics+compute".into(),
        };
        let detail = if rejected.is_empty() {
            String::new()
        } else {
            format!(" (seen: {})", rejected.join("; "))
        };
        return Err(Error::NoDevice { required, detail });
    };
    Ok(Picked {
        physical,
        queue_family,
        info: describe(instance, physical, &props, &family_props, others),
    })
}

/// What lightsum reports and checks about a physical device and its queue family.
fn describe(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    props: &vk::PhysicalDeviceProperties,
    family_props: &vk::QueueFamilyProperties,
    others: Vec<String>,
) -> DeviceInfo {
    let mut driver_props = vk::PhysicalDeviceDriverProperties::default();
    let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut driver_props)
        .push_next(&mut subgroup);
    unsafe { instance.get_physical_device_properties2(physical, &mut props2) };
    let driver = format!(
        "{} {}",
        driver_props
            .driver_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        driver_props
            .driver_info_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    )
    .trim()
    .to_string();
    let mem = unsafe { instance.get_physical_device_memory_properties(physical) };
    let device_local_bytes = mem
        .memory_heaps_as_slice()
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .sum();
    let limits = props.limits;
    DeviceInfo {
        name: props
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        device_type: device_type_name(props.device_type).into(),
        api_version: version_string(props.api_version),
        driver,
        vendor_id: props.vendor_id,
        device_id: props.device_id,
        timestamp_period_ns: limits.timestamp_period,
        timestamps: family_props.timestamp_valid_bits > 0
            && (limits.timestamp_compute_and_graphics == vk::TRUE),
        max_image_dimension_2d: limits.max_image_dimension2_d,
        max_storage_buffer_range: limits.max_storage_buffer_range,
        max_texel_buffer_elements: limits.max_texel_buffer_elements,
        max_compute_work_group_count: limits.max_compute_work_group_count,
        max_compute_work_group_invocations: limits.max_compute_work_group_invocations,
        max_compute_shared_memory_size: limits.max_compute_shared_memory_size,
        max_push_constants_size: limits.max_push_constants_size,
        subgroup_size: subgroup.subgroup_size,
        device_local_bytes,
        other_devices: others,
    }
}

/// A logical device of ours, with its queue, allocator and submitter.
struct Opened {
    device: ash::Device,
    queue: vk::Queue,
    allocator: Allocator,
    submitter: Submitter,
}

/// Creates the logical device with one queue of `queue_family`, and what lightsum
/// keeps with it. On failure destroys what it made.
fn open_device(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    queue_family: u32,
) -> Result<Opened> {
    let priorities = [1.0f32];
    let queue_infos = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(queue_family)
        .queue_priorities(&priorities)];
    let device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queue_infos);
    let device = unsafe { instance.create_device(physical, &device_info, None) }
        .map_err(|result| Error::from_vk("vkCreateDevice", result))?;
    let queue = unsafe { device.get_device_queue(queue_family, 0) };
    match allocator_and_submitter(instance, &device, physical, queue_family) {
        Ok((allocator, submitter)) => Ok(Opened {
            device,
            queue,
            allocator,
            submitter,
        }),
        Err(e) => {
            unsafe { device.destroy_device(None) };
            Err(e)
        }
    }
}

/// The memory allocator (which logs leaks when dropped) and the submitter of a
/// device. On failure drops what it made.
fn allocator_and_submitter(
    instance: &ash::Instance,
    device: &ash::Device,
    physical: vk::PhysicalDevice,
    queue_family: u32,
) -> Result<(Allocator, Submitter)> {
    let mut debug_settings = gpu_allocator::AllocatorDebugSettings::default();
    debug_settings.log_leaks_on_shutdown = true;
    let allocator = Allocator::new(&AllocatorCreateDesc {
        instance: instance.clone(),
        device: device.clone(),
        physical_device: physical,
        debug_settings,
        buffer_device_address: false,
        allocation_sizes: Default::default(),
    })
    .map_err(|e| Error::from_allocation("allocator", 0, e))?;
    let submitter = Submitter::new(device, queue_family)?;
    Ok((allocator, submitter))
}

/// Checks that a caller's device does Vulkan 1.2 and what the shade pass needs of
/// subgroups, and that its queue family does graphics and compute; returns the
/// device's and the family's properties.
fn check_external_device(
    instance: &ash::Instance,
    physical_device: vk::PhysicalDevice,
    queue_family_index: u32,
) -> Result<(vk::PhysicalDeviceProperties, vk::QueueFamilyProperties)> {
    let props = unsafe { instance.get_physical_device_properties(physical_device) };
    if props.api_version < vk::API_VERSION_1_2 {
        return Err(Error::Unsupported(format!(
            "the device supports Vulkan {}; lightsum needs 1.2",
            version_string(props.api_version)
        )));
    }
    let families = unsafe { instance.get_physical_device_queue_family_properties(physical_device) };
    let wanted = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
    let Some(family_props) = families.get(queue_family_index as usize).copied() else {
        return Err(Error::invalid(
            "queue_family_index",
            format!(
                "{queue_family_index} is out of range for {} queue families",
                families.len()
            ),
        ));
    };
    if !family_props.queue_flags.contains(wanted) {
        return Err(Error::invalid(
            "queue_family_index",
            format!(
                "family {queue_family_index} ({:?}) lacks graphics and compute",
                family_props.queue_flags
            ),
        ));
    }
    if let Some(why) = missing_subgroup_support(instance, physical_device) {
        return Err(Error::Unsupported(format!("the device has {why}")));
    }
    Ok((props, family_props))
}
