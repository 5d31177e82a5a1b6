//! The wgpu device: any adapter on Vulkan or GL, a real GPU or Mesa's software rasterizer
//! (lavapipe / llvmpipe), no window and no surface.

use crate::error::{RenderError, Result};

/// A device and its queue, with what was picked.
#[derive(Debug, Clone)]
pub struct GpuContext {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter_info: wgpu::AdapterInfo,
    /// What the adapter can do beyond WebGL2-level GL (e.g. texture view formats).
    pub downlevel: wgpu::DownlevelCapabilities,
}

impl GpuContext {
    /// Backends from `WGPU_BACKEND` (e.g. `vulkan`, `gl`), else every native backend.
    pub fn new() -> Result<GpuContext> {
        let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        let backends = if desc.backends.is_empty() {
            wgpu::Backends::all()
        } else {
            desc.backends
        };
        GpuContext::with_backends(backends)
    }

    /// The first adapter on `backends` (a high-performance one preferred, then a software
    /// fallback). [`RenderError::NoAdapter`] when there is none.
    pub fn with_backends(backends: wgpu::Backends) -> Result<GpuContext> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
            backends,
            ..wgpu::InstanceDescriptor::new_without_display_handle_from_env()
        });
        let request = |force_fallback_adapter| {
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                force_fallback_adapter,
                compatible_surface: None,
                apply_limit_buckets: false,
            }))
        };
        let adapter = match request(false) {
            Ok(a) => a,
            Err(first) => request(true).map_err(|e| RenderError::NoAdapter {
                backends: format!("{backends:?}"),
                details: format!("{first}; software fallback: {e}"),
            })?,
        };
        let adapter_info = adapter.get_info();
        let downlevel = adapter.get_downlevel_capabilities();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("twin-render"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::RequestDevice {
            adapter: format!("{} ({:?})", adapter_info.name, adapter_info.backend),
            details: e.to_string(),
        })?;
        Ok(GpuContext {
            device,
            queue,
            adapter_info,
            downlevel,
        })
    }

    /// "llvmpipe (LLVM 15.0.6, 256 bits) on Vulkan" and the like.
    #[must_use]
    pub fn describe(&self) -> String {
        format!(
            "{} on {:?} ({:?})",
            self.adapter_info.name, self.adapter_info.backend, self.adapter_info.device_type
        )
    }

    /// Whether an sRGB texture can be viewed as plain unorm (not on GL).
    #[must_use]
    pub fn has_view_formats(&self) -> bool {
        self.downlevel
            .flags
            .contains(wgpu::DownlevelFlags::VIEW_FORMATS)
    }

    /// Largest 2D texture side this device accepts.
    #[must_use]
    pub fn max_texture_side_px(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }

    /// Blocks until the queue is idle.
    pub fn wait_idle(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| RenderError::Gpu {
                stage: "poll",
                details: e.to_string(),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_backends_is_a_clear_error() {
        let err = GpuContext::with_backends(wgpu::Backends::empty()).unwrap_err();
        assert!(matches!(err, RenderError::NoAdapter { .. }), "{err}");
        assert!(err.to_string().contains("mesa-vulkan-drivers"));
    }
}
