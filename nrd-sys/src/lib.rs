//! FFI declarations for NVIDIA's NRD (filled in by the denoiser work).
//! Without a user-supplied NRD build this crate compiles to nothing but [`AVAILABLE`].

/// Whether this build links a user-supplied NRD library.
pub const AVAILABLE: bool = cfg!(nrd_linked);
