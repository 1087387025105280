//! The validation counter that every Vulkan test asserts on really counts:
//! a deliberately invalid call is reported.
use ash::vk;
use vk_denoise::gpu::{ContextDesc, GpuContext};

#[test]
fn an_invalid_call_is_counted() {
    let ctx = GpuContext::new(&ContextDesc::default()).expect("Vulkan device");
    if !ctx.validation_enabled() {
        eprintln!("skipped: Khronos validation layer not installed");
        return;
    }
    assert_eq!(ctx.validation_errors(), 0);
    // A zero-sized buffer violates VUID-VkBufferCreateInfo-size-00912.
    let info = vk::BufferCreateInfo::default()
        .size(0)
        .usage(vk::BufferUsageFlags::STORAGE_BUFFER);
    let buffer = unsafe { ctx.device.create_buffer(&info, None) };
    if let Ok(b) = buffer {
        unsafe { ctx.device.destroy_buffer(b, None) };
    }
    assert!(
        ctx.validation_errors() >= 1,
        "the invalid call was not reported"
    );
}
