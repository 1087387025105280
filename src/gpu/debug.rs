//! Debug messenger: forwards validation messages to stderr and counts errors,
//! so tests can assert that a run produced none.
use ash::vk;
use std::ffi::CStr;
use std::sync::atomic::{AtomicU32, Ordering};

#[derive(Default)]
pub(crate) struct ValidationStats {
    pub errors: AtomicU32,
    pub warnings: AtomicU32,
    /// Whether the layer was asked for synchronization validation (hazards
    /// between passes), which the frame graph's derived barriers are checked by.
    pub synchronization: bool,
}

pub(crate) unsafe extern "system" fn messenger_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut std::ffi::c_void,
) -> vk::Bool32 {
    let stats = &*(user as *const ValidationStats);
    let message = if data.is_null() || (*data).p_message.is_null() {
        std::borrow::Cow::Borrowed("<no message>")
    } else {
        CStr::from_ptr((*data).p_message).to_string_lossy()
    };
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        stats.errors.fetch_add(1, Ordering::SeqCst);
        eprintln!("[vulkan validation error] {message}");
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        stats.warnings.fetch_add(1, Ordering::SeqCst);
        eprintln!("[vulkan validation warning] {message}");
    }
    vk::FALSE
}
