//! The validation layer's debug messenger, and naming of Vulkan objects.

use ash::vk;
use std::ffi::CStr;
use std::sync::{Arc, Mutex};

/// Where validation messages land. Shared with callers so a test can check it after
/// the context (and so the device) is gone: destroying a device with live objects is
/// itself a validation message.
#[derive(Debug, Default)]
pub struct ValidationLog {
    messages: Mutex<Vec<String>>,
}

impl ValidationLog {
    /// Every warning and error the validation layer or the driver reported so far
    /// (the loader's general warnings about host manifests aside).
    pub fn messages(&self) -> Vec<String> {
        self.messages
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    fn push(&self, message: String) {
        self.messages
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(message);
    }
}

pub(crate) struct DebugMessenger {
    loader: ash::ext::debug_utils::Instance,
    messenger: vk::DebugUtilsMessengerEXT,
    // Keeps the callback's user data alive for the messenger's lifetime.
    _log: Arc<ValidationLog>,
}

pub(crate) fn messenger_create_info(
    log: &Arc<ValidationLog>,
) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE
                | vk::DebugUtilsMessageTypeFlagsEXT::GENERAL,
        )
        .pfn_user_callback(Some(callback))
        .user_data(Arc::as_ptr(log) as *mut std::ffi::c_void)
}

impl DebugMessenger {
    pub(crate) fn new(
        entry: &ash::Entry,
        instance: &ash::Instance,
        log: Arc<ValidationLog>,
    ) -> Result<Self, vk::Result> {
        let loader = ash::ext::debug_utils::Instance::new(entry, instance);
        let info = messenger_create_info(&log);
        let messenger = unsafe { loader.create_debug_utils_messenger(&info, None)? };
        Ok(Self {
            loader,
            messenger,
            _log: log,
        })
    }

    pub(crate) fn destroy(&mut self) {
        unsafe {
            self.loader
                .destroy_debug_utils_messenger(self.messenger, None)
        };
    }
}

unsafe extern "system" fn callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    ty: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user_data: *mut std::ffi::c_void,
) -> vk::Bool32 {
    if data.is_null() || user_data.is_null() {
        return vk::FALSE;
    }
    let data = &*data;
    let text = if data.p_message.is_null() {
        String::from("(no message)")
    } else {
        CStr::from_ptr(data.p_message)
            .to_string_lossy()
            .into_owned()
    };
    // The loader's general warnings are about manifests on the host, not our API use;
    // a driver's (a shader it finds fault with, say) are kept.
    let from_loader = !data.p_message_id_name.is_null()
        && CStr::from_ptr(data.p_message_id_name).to_bytes() == b"Loader Message";
    if ty == vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
        && severity != vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
        && from_loader
    {
        return vk::FALSE;
    }
    let message = format!("[{severity:?} {ty:?}] {text}");
    eprintln!("lightsum: validation: {message}");
    let log = &*(user_data as *const ValidationLog);
    log.push(message);
    vk::FALSE
}
