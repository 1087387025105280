//! The validation counters that every Vulkan test asserts on really count:
//! a deliberately invalid call and a deliberately missing barrier are both
//! reported, and in CI a missing layer is a failure rather than a skip.
use crate::common;

use ash::vk;
use vk_denoise::gpu::{Buffer, ContextDesc, GpuContext};

/// A context of this test's own, so its counts start at zero.
fn fresh_context() -> Option<GpuContext> {
    let ctx = GpuContext::new(&ContextDesc {
        validation: true,
        ..Default::default()
    })
    .expect("Vulkan device");
    if !ctx.validation_enabled() {
        assert!(
            !common::ci(),
            "CI=true but the Khronos validation layer is not installed (vulkan-validationlayers)"
        );
        eprintln!("skipped: Khronos validation layer not installed");
        return None;
    }
    Some(ctx)
}

#[test]
fn an_invalid_call_is_counted() {
    let Some(ctx) = fresh_context() else { return };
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

#[test]
fn a_missing_barrier_is_counted_by_synchronization_validation() {
    let Some(ctx) = fresh_context() else { return };
    assert!(
        ctx.synchronization_validation_enabled(),
        "the validation layer offers no VK_EXT_validation_features: synchronization validation is off"
    );
    let buffer = Buffer::new(
        &ctx,
        "hazard",
        256,
        vk::BufferUsageFlags::TRANSFER_DST,
        gpu_allocator::MemoryLocation::GpuOnly,
    )
    .expect("buffer");
    // Two transfer writes to the same range with no barrier between them:
    // SYNC-HAZARD-WRITE-AFTER-WRITE. Correct code (and the frame graph) puts a
    // barrier here; without it the second fill may land before the first.
    ctx.submit_and_wait(|cmd| unsafe {
        ctx.device.cmd_fill_buffer(cmd, buffer.raw, 0, 256, 1);
        ctx.device.cmd_fill_buffer(cmd, buffer.raw, 0, 256, 2);
        Ok(())
    })
    .expect("submit");
    drop(buffer);
    assert!(
        ctx.validation_errors() >= 1,
        "the write-after-write hazard was not reported"
    );
}

#[test]
fn a_barrier_between_the_writes_is_clean() {
    let Some(ctx) = fresh_context() else { return };
    let buffer = Buffer::new(
        &ctx,
        "no hazard",
        256,
        vk::BufferUsageFlags::TRANSFER_DST,
        gpu_allocator::MemoryLocation::GpuOnly,
    )
    .expect("buffer");
    ctx.submit_and_wait(|cmd| unsafe {
        ctx.device.cmd_fill_buffer(cmd, buffer.raw, 0, 256, 1);
        let barrier = vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(vk::AccessFlags::TRANSFER_WRITE);
        ctx.device.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &[barrier],
            &[],
            &[],
        );
        ctx.device.cmd_fill_buffer(cmd, buffer.raw, 0, 256, 2);
        Ok(())
    })
    .expect("submit");
    drop(buffer);
    assert_eq!(ctx.validation_errors(), 0);
    assert_eq!(ctx.validation_warnings(), 0);
}
