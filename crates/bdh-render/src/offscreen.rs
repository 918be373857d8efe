//! The mesh pipeline drawn into a texture and read back, without a window: on a GPU, or on
//! Mesa's llvmpipe/lavapipe where there is none.

use crate::pipeline::{MeshBuffers, MeshData, MeshPipeline, TextureImage};
use crate::view::View;

/// The colour format of the offscreen target: the same non-sRGB format egui-wgpu draws the
/// editor's window in, so a pixel has the same value on screen and in a PNG.
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Why nothing could be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter: wgpu found neither a GPU nor a software renderer ({0}); on Debian \
         install mesa-vulkan-drivers (Vulkan's lavapipe) or libegl1-mesa (GL's llvmpipe)"
    )]
    NoAdapter(String),
    #[error("the graphics adapter refused a device: {0}")]
    NoDevice(String),
    #[error(
        "the picture of {width} × {height} pixels is larger than the adapter's {max} pixels a side"
    )]
    TooLarge { width: u32, height: u32, max: u32 },
    #[error(
        "a picture of {width} × {height} pixels leaves no room for the mesh: it needs at least \
         {min_width} × {min_height}"
    )]
    TooSmall {
        width: u32,
        height: u32,
        min_width: u32,
        min_height: u32,
    },
    #[error("reading the picture back failed: {0}")]
    Readback(String),
}

/// A wgpu device with the mesh pipeline for [`FORMAT`], and the mesh buffers it keeps.
pub struct Offscreen {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    /// The adapter's name and back end, for reports.
    pub adapter: String,
    pub pipeline: MeshPipeline,
    buffers: Option<MeshBuffers>,
}

impl Offscreen {
    /// The first adapter wgpu offers (low power first), a device and the pipeline. Vulkan is
    /// asked first and the other back ends only where it has no adapter, so that a headless
    /// machine is not probed for GL display servers it does not have; `WGPU_BACKEND` overrides.
    pub fn new() -> Result<Self, RenderError> {
        let tries = match wgpu::Backends::from_env() {
            Some(b) => vec![b],
            None => vec![wgpu::Backends::VULKAN, wgpu::Backends::all()],
        };
        let mut why = String::new();
        for backends in tries {
            let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            descriptor.backends = backends;
            let instance = wgpu::Instance::new(descriptor);
            let options = wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::LowPower,
                ..Default::default()
            };
            match pollster::block_on(instance.request_adapter(&options)) {
                Ok(adapter) => return Self::on(adapter),
                Err(e) => why = e.to_string(),
            }
        }
        Err(RenderError::NoAdapter(why))
    }

    fn on(adapter: wgpu::Adapter) -> Result<Self, RenderError> {
        let info = adapter.get_info();
        let (device, queue) =
            pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default()))
                .map_err(|e| RenderError::NoDevice(e.to_string()))?;
        let pipeline = MeshPipeline::new(&device, FORMAT);
        Ok(Self {
            device,
            queue,
            adapter: format!("{} ({:?})", info.name, info.backend),
            pipeline,
            buffers: None,
        })
    }

    /// Draws `mesh` with `view` over `background` (linear RGBA) into a `width × height`
    /// picture, `image` bound as the texture when given; RGBA8, rows top to bottom. The
    /// versions of `mesh` and `image` are ignored: each call uploads what it is given.
    pub fn render(
        &mut self,
        mesh: &MeshData,
        view: View,
        image: Option<&TextureImage>,
        (width, height): (u32, u32),
        background: [f64; 4],
    ) -> Result<Vec<u8>, RenderError> {
        let max = self.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::TooLarge { width, height, max });
        }
        let (device, queue) = (&self.device, &self.queue);
        // Each picture stands alone: the mesh and the image are written whatever their versions.
        if let Some(image) = image {
            self.pipeline.replace_texture(device, queue, image);
        }
        MeshBuffers::write(&mut self.buffers, device, queue, mesh);
        queue.write_buffer(&self.pipeline.uniform, 0, bytemuck::bytes_of(&view));
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let target = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("bdh offscreen"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let target_view = target.create_view(&Default::default());
        let bytes_per_row = (width * 4).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("bdh offscreen readback"),
            size: u64::from(bytes_per_row) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let [r, g, b, a] = background;
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("bdh offscreen"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if let Some(b) = self.buffers.as_ref().filter(|b| b.index_count > 0) {
                pass.set_pipeline(&self.pipeline.pipeline);
                pass.set_bind_group(0, &self.pipeline.bind_group, &[]);
                pass.set_bind_group(1, &self.pipeline.texture_group, &[]);
                pass.set_vertex_buffer(0, b.vertices.slice(..));
                pass.set_index_buffer(b.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..b.index_count, 0, 0..1);
            }
        }
        encoder.copy_texture_to_buffer(
            target.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(bytes_per_row),
                    rows_per_image: Some(height),
                },
            },
            size,
        );
        queue.submit([encoder.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        readback.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        rx.recv()
            .map_err(|e| RenderError::Readback(e.to_string()))?
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let data = readback
            .slice(..)
            .get_mapped_range()
            .map_err(|e| RenderError::Readback(format!("{e:?}")))?;
        let row = (width * 4) as usize;
        let mut pixels = Vec::with_capacity(row * height as usize);
        for y in 0..height as usize {
            let start = y * bytes_per_row as usize;
            pixels.extend_from_slice(&data[start..start + row]);
        }
        Ok(pixels)
    }
}
