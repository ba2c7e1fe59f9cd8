//! The errors of the GPU renderer, grouped by who is at fault: the machine (no adapter, a
//! missing feature, a limit), the caller (a frame that cannot be rendered at all), or the GPU
//! at run time (validation, out of memory, device lost, timeout).
//!
//! Every GPU failure becomes a [`GpuError`]: the renderer wraps its work in error scopes and
//! waits with a timeout, so a failure is an error, never a panic or a hang.

use mipfit_render::render::RenderError;

/// Why the GPU renderer cannot start or cannot render a frame.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter with what the renderer needs (Vulkan or GL with 32-bit float filtering).
    #[error("no GPU adapter found (install mesa-vulkan-drivers for lavapipe)")]
    NoAdapter,
    /// The adapter lacks a feature one mode needs (e.g. `FLOAT32_BLENDABLE` for `reference`).
    #[error("the GPU adapter does not support {0}")]
    Unsupported(String),
    /// A texture, target or buffer exceeds a device limit; `what` names it and the limit.
    #[error("{what} is {size}, above the device limit {limit_name} = {limit}")]
    TooLarge {
        /// What exceeds the limit (with its size).
        what: String,
        /// The size compared with the limit.
        size: u64,
        /// The limit's name (`max_texture_dimension_2d`, `max_buffer_size`, …).
        limit_name: &'static str,
        /// The limit's value.
        limit: u64,
    },
    /// The frame cannot be rendered (camera inside the object, bad `spp`, empty image): the same
    /// conditions as the CPU renderer's.
    #[error("{0}")]
    Render(#[from] RenderError),
    /// The device was requested but refused (features or limits).
    #[error("cannot open the GPU device: {0}")]
    Device(String),
    /// wgpu reported a validation error (a bug of this crate, or of the driver).
    #[error("GPU validation error: {0}")]
    Validation(String),
    /// The device ran out of memory.
    #[error("GPU out of memory: {0}")]
    OutOfMemory(String),
    /// An internal error of wgpu or the driver.
    #[error("GPU internal error: {0}")]
    Internal(String),
    /// The device was lost (driver reset, crash, removal).
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    /// The GPU did not finish within the timeout.
    #[error("the GPU did not finish within {0:.0} s")]
    Timeout(f64),
    /// Mapping a read-back buffer failed.
    #[error("cannot read back from the GPU: {0}")]
    Readback(String),
}
