//! Per-pass GPU times: timestamp queries around each named section of a frame when the
//! adapter has `TIMESTAMP_QUERY`; otherwise each section is submitted on its own and timed on
//! the CPU from submit to completion (which includes the submission overhead).

use crate::context::Gpu;
use crate::error::GpuError;
use std::time::Instant;

/// Most sections one frame can time.
pub const MAX_SECTIONS: u32 = 16;

/// Where a section's first and last pass write their timestamps.
#[derive(Clone, Copy)]
pub struct Slot<'a> {
    query_set: Option<&'a wgpu::QuerySet>,
    begin: u32,
}

impl<'a> Slot<'a> {
    /// Timestamp writes of a render pass that is the `first` and/or `last` of its section.
    pub fn render(&self, first: bool, last: bool) -> Option<wgpu::RenderPassTimestampWrites<'a>> {
        let qs = self.query_set?;
        (first || last).then_some(wgpu::RenderPassTimestampWrites {
            query_set: qs,
            beginning_of_pass_write_index: first.then_some(self.begin),
            end_of_pass_write_index: last.then_some(self.begin + 1),
        })
    }

    /// Timestamp writes of a compute pass that is the `first` and/or `last` of its section.
    pub fn compute_part(
        &self,
        first: bool,
        last: bool,
    ) -> Option<wgpu::ComputePassTimestampWrites<'a>> {
        let qs = self.query_set?;
        (first || last).then_some(wgpu::ComputePassTimestampWrites {
            query_set: qs,
            beginning_of_pass_write_index: first.then_some(self.begin),
            end_of_pass_write_index: last.then_some(self.begin + 1),
        })
    }

    /// Timestamp writes of a compute pass that is the whole section.
    pub fn compute(&self) -> Option<wgpu::ComputePassTimestampWrites<'a>> {
        let qs = self.query_set?;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: qs,
            beginning_of_pass_write_index: Some(self.begin),
            end_of_pass_write_index: Some(self.begin + 1),
        })
    }
}

/// The timestamp resources, kept across frames.
pub struct Timer {
    query_set: Option<wgpu::QuerySet>,
    resolve: Option<wgpu::Buffer>,
    readback: Option<wgpu::Buffer>,
    period_ns: f64,
}

impl Timer {
    pub fn new(gpu: &Gpu) -> Timer {
        if !gpu.features.contains(wgpu::Features::TIMESTAMP_QUERY) {
            return Timer {
                query_set: None,
                resolve: None,
                readback: None,
                period_ns: 1.0,
            };
        }
        let count = 2 * MAX_SECTIONS;
        let query_set = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count,
        });
        let size = count as u64 * 8;
        let resolve = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamp resolve"),
            size,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamp readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Timer {
            query_set: Some(query_set),
            resolve: Some(resolve),
            readback: Some(readback),
            period_ns: gpu.queue.get_timestamp_period() as f64,
        }
    }

    /// Whether GPU timestamps are used.
    pub fn has_timestamps(&self) -> bool {
        self.query_set.is_some()
    }
}

/// Records one frame's command buffers as named sections.
pub struct Recorder<'g> {
    gpu: &'g Gpu,
    timer: &'g Timer,
    encoder: Option<wgpu::CommandEncoder>,
    names: Vec<String>,
    cpu_ms: Vec<f64>,
}

impl<'g> Recorder<'g> {
    pub fn new(gpu: &'g Gpu, timer: &'g Timer) -> Recorder<'g> {
        Recorder {
            gpu,
            timer,
            encoder: None,
            names: Vec::new(),
            cpu_ms: Vec::new(),
        }
    }

    fn encoder(&mut self) -> &mut wgpu::CommandEncoder {
        let device = &self.gpu.device;
        self.encoder.get_or_insert_with(|| {
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("mipfit frame"),
            })
        })
    }

    /// Records a section named `name`: `f` encodes its passes, writing timestamps through the
    /// [`Slot`] (first pass begins, last pass ends). Without timestamps, the section is
    /// submitted and waited for here, and its CPU time recorded.
    pub fn section(
        &mut self,
        name: &str,
        f: impl FnOnce(&mut wgpu::CommandEncoder, Slot<'_>),
    ) -> Result<(), GpuError> {
        let index = self.names.len() as u32;
        if index >= MAX_SECTIONS {
            return Err(GpuError::Internal(format!(
                "more than {MAX_SECTIONS} timed sections"
            )));
        }
        self.names.push(name.to_string());
        let timer = self.timer;
        let slot = Slot {
            query_set: timer.query_set.as_ref(),
            begin: 2 * index,
        };
        if timer.has_timestamps() {
            f(self.encoder(), slot);
            return Ok(());
        }
        // CPU timing: flush what came before, then time this section alone.
        self.flush()?;
        let start = Instant::now();
        f(self.encoder(), slot);
        self.flush()?;
        self.cpu_ms.push(start.elapsed().as_secs_f64() * 1e3);
        Ok(())
    }

    /// Encodes outside any section (copies, clears).
    pub fn untimed(&mut self, f: impl FnOnce(&mut wgpu::CommandEncoder)) {
        f(self.encoder());
    }

    /// Submits what was recorded so far (without waiting) and returns its submission, so that
    /// the host can read a result mid-frame; recording continues in a new encoder.
    pub fn submit_so_far(&mut self) -> wgpu::SubmissionIndex {
        self.encoder();
        let enc = self
            .encoder
            .take()
            .expect("an encoder was just created")
            .finish();
        self.gpu.queue.submit([enc])
    }

    fn flush(&mut self) -> Result<(), GpuError> {
        if let Some(enc) = self.encoder.take() {
            let sub = self.gpu.queue.submit([enc.finish()]);
            self.gpu.wait(sub)?;
        }
        Ok(())
    }

    /// Submits the frame and returns its submission and the section names.
    pub fn submit(mut self) -> (wgpu::SubmissionIndex, Vec<String>, Vec<f64>) {
        let n = self.names.len() as u32;
        let timer = self.timer;
        if let (Some(qs), Some(resolve), Some(readback)) = (
            timer.query_set.as_ref(),
            timer.resolve.as_ref(),
            timer.readback.as_ref(),
        ) {
            if n > 0 {
                let enc = self.encoder();
                enc.resolve_query_set(qs, 0..2 * n, resolve, 0);
                enc.copy_buffer_to_buffer(resolve, 0, readback, 0, 2 * n as u64 * 8);
            }
        }
        self.encoder();
        let enc = self
            .encoder
            .take()
            .expect("an encoder was just created")
            .finish();
        let sub = self.gpu.queue.submit([enc]);
        (sub, self.names, self.cpu_ms)
    }
}

/// Reads the frame's pass times in milliseconds (after the frame's submission).
pub fn read_times(
    gpu: &Gpu,
    timer: &Timer,
    sub: wgpu::SubmissionIndex,
    names: Vec<String>,
    cpu_ms: Vec<f64>,
) -> Result<Vec<(String, f64)>, GpuError> {
    let Some(readback) = timer.readback.as_ref() else {
        return Ok(names.into_iter().zip(cpu_ms).collect());
    };
    if names.is_empty() {
        gpu.wait(sub)?;
        return Ok(Vec::new());
    }
    let bytes = gpu.read_buffer(readback, names.len() as u64 * 16, sub)?;
    let ticks: &[u64] = bytemuck::cast_slice(&bytes);
    Ok(names
        .into_iter()
        .enumerate()
        .map(|(i, n)| {
            let dt = ticks[2 * i + 1].saturating_sub(ticks[2 * i]);
            (n, dt as f64 * timer.period_ns * 1e-6)
        })
        .collect())
}
