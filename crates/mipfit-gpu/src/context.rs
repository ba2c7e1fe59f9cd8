//! The device: adapter choice, the features the renderer needs, error scopes, and waiting with
//! a timeout, so that every GPU failure comes back as a [`GpuError`].
//!
//! Adapter choice: Vulkan first (lavapipe on machines without a GPU), then GL, and the first
//! adapter that has everything the renderer needs wins ([`REQUIRED_FEATURES`]: 32-bit float
//! textures sampled with filtering — the lobe chains are `Rgba32Float` and `R32Float`, and
//! the lit texture is `R32Float`). The GL backend of Mesa (llvmpipe) lacks
//! `FLOAT32_FILTERABLE`, so it is skipped there.

use crate::error::GpuError;
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// Features without which no mode can run.
pub const REQUIRED_FEATURES: wgpu::Features = wgpu::Features::FLOAT32_FILTERABLE;

/// Features used when present: per-pass timestamps, and additive blending into the reference's
/// `Rgba32Float` accumulator (the `reference` mode needs it).
pub const OPTIONAL_FEATURES: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::FLOAT32_BLENDABLE);

/// Default time to wait for one frame before [`GpuError::Timeout`].
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(120);

/// An open device and what it can do.
pub struct Gpu {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub features: wgpu::Features,
    pub limits: wgpu::Limits,
    pub timeout: Duration,
    lost: Arc<Mutex<Option<String>>>,
    uncaptured: Arc<Mutex<Vec<String>>>,
}

impl Gpu {
    /// Opens the first suitable adapter (module doc).
    ///
    /// # Errors
    /// [`GpuError::NoAdapter`] when none qualifies; [`GpuError::Device`] when it refuses the
    /// device.
    pub fn new() -> Result<Gpu, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
        if std::env::var_os("WGPU_BACKEND").is_none() {
            desc.backends = wgpu::Backends::VULKAN | wgpu::Backends::GL;
        }
        let instance = wgpu::Instance::new(desc);
        let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        // Vulkan before GL, then hardware before software, in enumeration order otherwise.
        adapters.sort_by_key(|a| {
            let info = a.get_info();
            let backend = match info.backend {
                wgpu::Backend::Vulkan => 0,
                wgpu::Backend::Metal | wgpu::Backend::Dx12 => 1,
                _ => 2,
            };
            let kind = match info.device_type {
                wgpu::DeviceType::DiscreteGpu => 0,
                wgpu::DeviceType::IntegratedGpu => 1,
                wgpu::DeviceType::VirtualGpu => 2,
                wgpu::DeviceType::Cpu => 3,
                wgpu::DeviceType::Other => 4,
            };
            (backend, kind)
        });
        let adapter = adapters
            .into_iter()
            .find(suitable)
            .ok_or(GpuError::NoAdapter)?;
        let features = REQUIRED_FEATURES | (adapter.features() & OPTIONAL_FEATURES);
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("mipfit-gpu"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        let lost = Arc::new(Mutex::new(None));
        let lost_cb = lost.clone();
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut l) = lost_cb.lock() {
                *l = Some(format!("{reason:?}: {message}"));
            }
        });
        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let unc = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut u) = unc.lock() {
                u.push(e.to_string());
            }
        }));
        Ok(Gpu {
            instance,
            adapter,
            device,
            queue,
            features,
            limits,
            timeout: DEFAULT_TIMEOUT,
            lost,
            uncaptured,
        })
    }

    /// `"name (backend, device type, driver)"`.
    pub fn adapter_info(&self) -> String {
        let i = self.adapter.get_info();
        format!(
            "{} ({:?}, {:?}, {} {})",
            i.name, i.backend, i.device_type, i.driver, i.driver_info
        )
    }

    /// A lost device or an error that escaped the scopes, as an error.
    pub fn check_lost(&self) -> Result<(), GpuError> {
        if let Some(m) = self.lost.lock().ok().and_then(|l| l.clone()) {
            return Err(GpuError::DeviceLost(m));
        }
        if let Some(m) = self.uncaptured.lock().ok().and_then(|mut u| u.pop()) {
            return Err(GpuError::Validation(m));
        }
        Ok(())
    }

    /// Blocks until `submission` has finished, at most [`Gpu::timeout`].
    pub fn wait(&self, submission: wgpu::SubmissionIndex) -> Result<(), GpuError> {
        match self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(submission),
            timeout: Some(self.timeout),
        }) {
            Ok(_) => self.check_lost(),
            Err(wgpu::PollError::Timeout) => Err(GpuError::Timeout(self.timeout.as_secs_f64())),
            Err(e) => {
                self.check_lost()?;
                Err(GpuError::DeviceLost(e.to_string()))
            }
        }
    }

    /// Maps `buffer` (a `MAP_READ` buffer whose copies were submitted as `submission`), copies
    /// its first `len` bytes out and unmaps it.
    pub fn read_buffer(
        &self,
        buffer: &wgpu::Buffer,
        len: u64,
        submission: wgpu::SubmissionIndex,
    ) -> Result<Vec<u8>, GpuError> {
        let slice = buffer.slice(..len);
        let result = Arc::new(Mutex::new(None));
        let r = result.clone();
        slice.map_async(wgpu::MapMode::Read, move |res| {
            if let Ok(mut g) = r.lock() {
                *g = Some(res);
            }
        });
        self.wait(submission)?;
        // The callback runs inside poll; poll once more in case it was queued after the wait.
        let _ = self.device.poll(wgpu::PollType::Poll);
        match result.lock().ok().and_then(|mut g| g.take()) {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(GpuError::Readback(e.to_string())),
            None => return Err(GpuError::Readback("the buffer was not mapped".into())),
        }
        let bytes = {
            let view = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            view.to_vec()
        };
        buffer.unmap();
        Ok(bytes)
    }

    /// Fails with [`GpuError::TooLarge`] when a 2-D texture of `width × height` exceeds
    /// `max_texture_dimension_2d`.
    pub fn check_texture_size(&self, what: &str, width: u32, height: u32) -> Result<(), GpuError> {
        let limit = self.limits.max_texture_dimension_2d;
        let size = width.max(height);
        if size > limit {
            return Err(GpuError::TooLarge {
                what: format!("{what} ({width}×{height})"),
                size: size as u64,
                limit_name: "max_texture_dimension_2d",
                limit: limit as u64,
            });
        }
        Ok(())
    }

    /// Fails with [`GpuError::TooLarge`] when a storage buffer of `bytes` exceeds the binding
    /// or buffer size limits.
    pub fn check_storage_size(&self, what: &str, bytes: u64) -> Result<(), GpuError> {
        let binding = self.limits.max_storage_buffer_binding_size;
        if bytes > binding {
            return Err(GpuError::TooLarge {
                what: what.to_string(),
                size: bytes,
                limit_name: "max_storage_buffer_binding_size",
                limit: binding,
            });
        }
        if bytes > self.limits.max_buffer_size {
            return Err(GpuError::TooLarge {
                what: what.to_string(),
                size: bytes,
                limit_name: "max_buffer_size",
                limit: self.limits.max_buffer_size,
            });
        }
        Ok(())
    }
}

/// Whether an adapter has the features and formats the renderer needs.
fn suitable(a: &wgpu::Adapter) -> bool {
    if !a.features().contains(REQUIRED_FEATURES) {
        return false;
    }
    let render = |f: wgpu::TextureFormat| {
        a.get_texture_format_features(f)
            .allowed_usages
            .contains(wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING)
    };
    let storage = |f: wgpu::TextureFormat| {
        a.get_texture_format_features(f)
            .allowed_usages
            .contains(wgpu::TextureUsages::STORAGE_BINDING)
    };
    render(wgpu::TextureFormat::Rgba32Float)
        && render(wgpu::TextureFormat::R32Float)
        && storage(wgpu::TextureFormat::R32Float)
}

/// Validation, out-of-memory and internal error scopes around a frame's GPU calls.
pub struct ErrorScopes {
    validation: wgpu::ErrorScopeGuard,
    oom: wgpu::ErrorScopeGuard,
    internal: wgpu::ErrorScopeGuard,
}

impl ErrorScopes {
    /// Pushes the three scopes.
    pub fn push(device: &wgpu::Device) -> ErrorScopes {
        let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
        let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        ErrorScopes {
            validation,
            oom,
            internal,
        }
    }

    /// Pops them (innermost first) and turns the first captured error into a [`GpuError`].
    pub fn pop(self) -> Result<(), GpuError> {
        let v = pollster::block_on(self.validation.pop());
        let o = pollster::block_on(self.oom.pop());
        let i = pollster::block_on(self.internal.pop());
        if let Some(e) = v {
            return Err(GpuError::Validation(e.to_string()));
        }
        if let Some(e) = o {
            return Err(GpuError::OutOfMemory(e.to_string()));
        }
        if let Some(e) = i {
            return Err(GpuError::Internal(e.to_string()));
        }
        Ok(())
    }
}
