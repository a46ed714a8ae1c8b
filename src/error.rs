//! The library's error type.

use ash::vk;

/// Everything that can go wrong in lightsum.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// No Vulkan loader (libvulkan.so.1) could be opened.
    #[error(
        "no Vulkan loader found ({0}); on Debian install `libvulkan1` and a driver such as \
         `mesa-vulkan-drivers` (lavapipe, a CPU implementation), e.g. ./scripts/install-deps.sh"
    )]
    NoVulkanLoader(String),
    /// The loader works but reports no usable device.
    #[error(
        "no Vulkan {required} device found{detail}; on Debian `mesa-vulkan-drivers` provides \
         lavapipe (a CPU device), e.g. ./scripts/install-deps.sh"
    )]
    NoDevice {
        /// What was required (API version, queue, name filter).
        required: String,
        /// The devices that were seen and why each was rejected.
        detail: String,
    },
    /// The device lacks something lightsum needs (a format, a limit, a layer).
    #[error("unsupported: {0}")]
    Unsupported(String),
    /// A pass's resources do not match the bindings its shaders declare (a bug in
    /// lightsum, found when the pass's pipeline is made).
    #[error("pass {pass}: binding {binding}: {reason}")]
    Binding {
        /// The pass.
        pass: String,
        /// The binding's GLSL name, or the field's.
        binding: String,
        /// What was expected.
        reason: String,
    },
    /// A Vulkan call failed.
    #[error("Vulkan {call} failed: {}", vk_result_name(*code))]
    Vulkan {
        /// The Vulkan function that failed.
        call: &'static str,
        /// Its `VkResult` code (negative for errors).
        code: i32,
    },
    /// The device was lost (driver crash, reset, hang). The renderer that saw it
    /// refuses further work; drop it and create a new one.
    #[error("the Vulkan device was lost during {0}")]
    DeviceLost(&'static str),
    /// Device or host memory ran out, or a request would not fit in the device's memory.
    #[error("out of memory: {0}")]
    OutOfMemory(String),
    /// The memory allocator failed for another reason.
    #[error("GPU memory allocation for {name} ({bytes} bytes) failed: {reason}")]
    Allocation {
        /// The resource's name.
        name: String,
        /// Requested size.
        bytes: u64,
        /// The allocator's reason.
        reason: String,
    },
    /// The GPU did not finish in time.
    #[error("the GPU did not finish {what} within {seconds} s (hung or too slow device?)")]
    Timeout {
        /// What was being waited for.
        what: &'static str,
        /// The timeout.
        seconds: f64,
    },
    /// A scene, setting or argument is invalid.
    #[error("invalid {field}: {reason}")]
    InvalidInput {
        /// The field, e.g. `lights[3].intensity`.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Writing an output file failed.
    #[error("cannot write {path}: {reason}")]
    Output {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

/// `Result` with [`Error`] as its default error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::InvalidInput`] for `field`.
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidInput {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// True when the error comes from the caller's input rather than the runtime.
    pub fn is_input_error(&self) -> bool {
        matches!(self, Error::InvalidInput { .. })
    }

    /// True when the device is unusable: lost, or hung past the fence timeout.
    pub fn is_device_lost(&self) -> bool {
        matches!(self, Error::DeviceLost(_) | Error::Timeout { .. })
    }
}

/// Attaches the name of the Vulkan call to a `vk::Result`.
pub(crate) trait VkResultExt<T> {
    fn vk(self, call: &'static str) -> Result<T>;
}

impl<T> VkResultExt<T> for std::result::Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T> {
        self.map_err(|result| Error::from_vk(call, result))
    }
}

impl Error {
    /// The error for `result` returned by `call`.
    pub(crate) fn from_vk(call: &'static str, result: vk::Result) -> Self {
        match result {
            vk::Result::ERROR_DEVICE_LOST => Error::DeviceLost(call),
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY | vk::Result::ERROR_OUT_OF_HOST_MEMORY => {
                Error::OutOfMemory(format!("{call} returned {result:?}"))
            }
            result => Error::Vulkan {
                call,
                code: result.as_raw(),
            },
        }
    }

    /// The error for a failed allocation of `bytes` for `name`.
    pub(crate) fn from_allocation(
        name: &str,
        bytes: u64,
        e: gpu_allocator::AllocationError,
    ) -> Self {
        match e {
            gpu_allocator::AllocationError::OutOfMemory => {
                Error::OutOfMemory(format!("no device memory left for {name} ({bytes} bytes)"))
            }
            e => Error::Allocation {
                name: name.into(),
                bytes,
                reason: e.to_string(),
            },
        }
    }
}

/// `VK_ERROR_…`-style name of a raw `VkResult`.
fn vk_result_name(code: i32) -> String {
    format!("{:?} ({code})", vk::Result::from_raw(code))
}
