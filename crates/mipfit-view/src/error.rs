//! The viewer's errors: the renderer's ([`GpuError`]), the window system's, and writing the
//! screenshot.

use mipfit_gpu::GpuError;
use mipfit_io::IoError;

/// Why the viewer cannot start or stopped.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The renderer failed (no adapter, a device limit, a frame that cannot be rendered, a GPU
    /// error at run time).
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// The window, event loop or surface failed (no display, an adapter that cannot present).
    #[error("viewer: {0}")]
    Window(String),
    /// Writing the screenshot failed.
    #[error("{0}")]
    Io(#[from] IoError),
}
