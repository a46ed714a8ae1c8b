//! A Vulkan instance and device made with `ash` the way an application would make
//! its own, for the interop example and test: lightsum is then handed the handles.

use lightsum::interop::ash::{self, vk};
use lightsum::interop::VulkanDevice;
use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

/// The application's device, with an optional validation messenger that collects
/// warnings and errors.
pub struct AppDevice {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue_family: u32,
    pub queue: vk::Queue,
    pub name: String,
    messenger: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Validation warnings and errors so far.
    pub messages: Arc<Mutex<Vec<String>>>,
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    let wanted = vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR;
    if severity.intersects(wanted) && !data.is_null() && !user.is_null() {
        let text = unsafe { (*data).message_as_c_str() }
            .map(|m| m.to_string_lossy().into_owned())
            .unwrap_or_default();
        let messages = unsafe { &*(user as *const Mutex<Vec<String>>) };
        messages.lock().unwrap().push(text);
    }
    vk::FALSE
}

impl AppDevice {
    /// Vulkan 1.2 with one graphics+compute queue on the first device whose name
    /// contains `filter` (any device when `None`); the validation layer and a
    /// messenger when `validation` is set and the layer is installed.
    pub fn new(filter: Option<&str>, validation: bool) -> Result<Self, String> {
        let entry = unsafe { ash::Entry::load() }.map_err(|e| format!("no Vulkan loader: {e}"))?;
        let layer = c"VK_LAYER_KHRONOS_validation";
        let has_layer = unsafe { entry.enumerate_instance_layer_properties() }
            .map_err(|e| e.to_string())?
            .iter()
            .any(|l| l.layer_name_as_c_str() == Ok(layer));
        let validation = validation && has_layer;
        let app = vk::ApplicationInfo::default()
            .application_name(c"embedding application")
            .api_version(vk::API_VERSION_1_2);
        let layers = if validation {
            vec![layer.as_ptr()]
        } else {
            vec![]
        };
        let extensions = if validation {
            vec![ash::ext::debug_utils::NAME.as_ptr()]
        } else {
            vec![]
        };
        let info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        let instance = unsafe { entry.create_instance(&info, None) }
            .map_err(|e| format!("vkCreateInstance: {e}"))?;
        let messages = Arc::new(Mutex::new(Vec::new()));
        let messenger = validation.then(|| {
            let utils = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(on_message))
                .user_data(Arc::as_ptr(&messages) as *mut c_void);
            let m = unsafe { utils.create_debug_utils_messenger(&info, None) }
                .expect("vkCreateDebugUtilsMessengerEXT");
            (utils, m)
        });
        let destroy_instance = |messenger: Option<(ash::ext::debug_utils::Instance, _)>| unsafe {
            if let Some((utils, m)) = messenger {
                utils.destroy_debug_utils_messenger(m, None);
            }
            instance.destroy_instance(None);
        };
        let mut chosen = None;
        for physical in unsafe { instance.enumerate_physical_devices() }.unwrap_or_default() {
            let props = unsafe { instance.get_physical_device_properties(physical) };
            let name = props
                .device_name_as_c_str()
                .map(CStr::to_string_lossy)
                .unwrap_or_default()
                .into_owned();
            let matches = filter.is_none_or(|f| name.to_lowercase().contains(&f.to_lowercase()));
            let families =
                unsafe { instance.get_physical_device_queue_family_properties(physical) };
            let family = families.iter().position(|f| {
                f.queue_flags
                    .contains(vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE)
            });
            if let (true, true, Some(family)) =
                (matches, props.api_version >= vk::API_VERSION_1_2, family)
            {
                chosen = Some((physical, family as u32, name));
                break;
            }
        }
        let Some((physical, queue_family, name)) = chosen else {
            destroy_instance(messenger);
            return Err(format!("no Vulkan 1.2 device matching {filter:?}"));
        };
        let priorities = [1.0];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queues);
        let device = match unsafe { instance.create_device(physical, &device_info, None) } {
            Ok(d) => d,
            Err(e) => {
                destroy_instance(messenger);
                return Err(format!("vkCreateDevice: {e}"));
            }
        };
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        Ok(Self {
            entry,
            instance,
            physical,
            device,
            queue_family,
            queue,
            name,
            messenger,
            messages,
        })
    }

    /// The handles lightsum needs.
    pub fn handles(&self) -> VulkanDevice {
        VulkanDevice {
            entry: self.entry.clone(),
            instance: self.instance.clone(),
            physical_device: self.physical,
            device: self.device.clone(),
            queue_family_index: self.queue_family,
            queue: self.queue,
            debug_utils: self.messenger.is_some(),
        }
    }
}

impl Drop for AppDevice {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_device(None);
            if let Some((utils, m)) = self.messenger.take() {
                utils.destroy_debug_utils_messenger(m, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}
