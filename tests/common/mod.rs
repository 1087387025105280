//! Helpers shared by the integration tests.
#![allow(dead_code)]
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};
use vk_denoise::gpu::{ContextDesc, GpuContext};

/// One Vulkan context per test binary (lavapipe start-up is not free); tests
/// that use it run one at a time so their validation counts are their own.
pub fn gpu() -> (std::sync::MutexGuard<'static, ()>, Arc<GpuContext>) {
    static LOCK: Mutex<()> = Mutex::new(());
    static CTX: OnceLock<Arc<GpuContext>> = OnceLock::new();
    let guard = LOCK.lock().unwrap_or_else(|p| p.into_inner());
    let ctx = CTX
        .get_or_init(|| {
            let ctx = GpuContext::new(&ContextDesc::default()).expect("a Vulkan device with ray tracing (lavapipe: mesa-vulkan-drivers from bookworm-backports)");
            if !ctx.validation_enabled() {
                eprintln!("note: Khronos validation layer not installed; validation checks are skipped");
            }
            Arc::new(ctx)
        })
        .clone();
    (guard, ctx)
}

/// Fails the test when the validation layer reported any error so far.
pub fn assert_no_validation_errors(ctx: &GpuContext) {
    assert_eq!(ctx.validation_errors(), 0, "Vulkan validation errors were reported (see stderr)");
}

/// `../shared` beside the checkout, if present.
pub fn shared_dir() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("skipped: ../shared is absent");
        None
    }
}

pub fn assets_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets")
}
