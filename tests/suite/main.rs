//! The in-process test suite, one test binary: every test here runs on
//! Vulkan contexts of this process (or on the CPU alone).
//!
//! One binary instead of one per file, because a context keeps the
//! path-tracing kernels it compiled (`GpuContext`'s shared store, see
//! `TraceKernel::shared`): on lavapipe a kernel costs seconds to compile, and
//! with a binary per file every file compiled the same Cornell box kernels
//! again. Tests still take a context of their own from the pool
//! (`common::gpu`), so each one's validation counts are its own; libtest runs
//! them side by side, one per core. The tests that spawn the CLI, the viewer
//! or the examples, the loader fuzzer (its 2 s hang guard wants a quiet
//! machine) and the NRD stand-in test (built against another link of the
//! crate) stay binaries of their own.
//!
//! Run one module's tests with `cargo test --release --test suite stability::`.
#[path = "../common/mod.rs"]
mod common;

mod backends;
mod default_sky;
mod denoiser_convergence;
mod denoiser_robustness;
mod denoiser_temporal;
mod denoisers;
mod determinism;
mod encodings;
mod executor;
mod flip_metric;
mod furnace;
mod golden;
mod golden_realtime;
mod malformed_inputs;
mod material_extensions;
mod mis;
mod mitsuba_reference;
mod nan_watch;
mod normal_maps;
mod punctual_lights;
mod realtime_signals;
mod realtime_split;
mod sampling;
mod shared_scenes;
mod specialization;
mod stability;
mod stability_corners;
mod taa;
mod taa_energy;
mod tonemap;
mod validation;
