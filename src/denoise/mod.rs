//! Denoisers. NRD describes itself as data (pipelines with resource ranges,
//! permanent and transient texture pools, per-frame dispatch lists naming
//! resources); [`executor::Executor`] turns such a description into Vulkan
//! objects and runs its dispatches with barriers derived by the frame graph.
//! The NRD backend and our own denoisers are both meant to feed it.

pub mod executor;
pub mod relax;
