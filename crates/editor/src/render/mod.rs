//! The wgpu renderer of the deformed mesh: one pipeline ([`MeshPipeline`]) created once,
//! vertex and index buffers re-uploaded in `prepare` only when the mesh changed, drawn in
//! `paint` through egui-wgpu's callback. The shader is `shaders/mesh.wgsl`; the colormaps there
//! are mirrored on the CPU by [`colormap`] for the legend and for tests.

use std::sync::Arc;

use bytemuck::{Pod, Zeroable};
use egui_wgpu::wgpu;

/// The WGSL source of the mesh pipeline.
pub const SHADER: &str = include_str!("../../../../shaders/mesh.wgsl");

/// One vertex: deformed position, source texture coordinate, the colormapped value.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct Vertex {
    pub position: [f32; 2],
    pub uv: [f32; 2],
    pub value: f32,
}

/// The uniform block `View` of the shader (WGSL layout: 8-byte vectors, 32 bytes in all).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct View {
    pub scale: [f32; 2],
    pub offset: [f32; 2],
    pub range: [f32; 2],
    pub colormap: u32,
    pub texture: u32,
}

/// Colormaps of the shader.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Colormap {
    Turbo = 0,
    Viridis = 1,
    Jet = 2,
}

fn poly(x: f32, c: &[f32]) -> f32 {
    c.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

/// The colormap of the shader at `t ∈ [0, 1]`, as linear RGB in `[0, 1]`.
// The coefficients are those of the shader, digit for digit, so both agree.
#[allow(clippy::excessive_precision)]
pub fn colormap(map: Colormap, t: f32) -> [f32; 3] {
    let x = t.clamp(0.0, 1.0);
    let rgb = match map {
        Colormap::Turbo => [
            poly(
                x,
                &[
                    0.13572138,
                    4.6153926,
                    -42.66032258,
                    132.13108234,
                    -152.94239396,
                    59.28637943,
                ],
            ),
            poly(
                x,
                &[
                    0.09140261,
                    2.19418839,
                    4.84296658,
                    -14.18503333,
                    4.27729857,
                    2.82956604,
                ],
            ),
            poly(
                x,
                &[
                    0.1066733,
                    12.64194608,
                    -60.58204836,
                    110.36276771,
                    -89.90310912,
                    27.34824973,
                ],
            ),
        ],
        Colormap::Viridis => [
            poly(
                x,
                &[
                    0.27772733,
                    0.10509304,
                    -0.33086183,
                    -4.6342305,
                    6.22826994,
                    4.776385,
                    -5.43545586,
                ],
            ),
            poly(
                x,
                &[
                    0.00540734,
                    1.40461353,
                    0.21484756,
                    -5.79910097,
                    14.17993337,
                    -13.74514538,
                    4.64585261,
                ],
            ),
            poly(
                x,
                &[
                    0.33409981,
                    1.38459016,
                    0.09509516,
                    -19.33244096,
                    56.69055260,
                    -65.35303263,
                    26.31243525,
                ],
            ),
        ],
        Colormap::Jet => [
            1.5 - (4.0 * x - 3.0).abs(),
            1.5 - (4.0 * x - 2.0).abs(),
            1.5 - (4.0 * x - 1.0).abs(),
        ],
    };
    rgb.map(|c| c.clamp(0.0, 1.0))
}

/// An RGBA8 texture image; `version` changes whenever the pixels do.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureImage {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
    pub version: u64,
}

/// The pipeline, its uniform buffer and the texture bind group, created once per target format.
pub struct MeshPipeline {
    pub pipeline: wgpu::RenderPipeline,
    pub bind_group: wgpu::BindGroup,
    pub uniform: wgpu::Buffer,
    texture_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    /// Bind group of the current texture image: a 1×1 placeholder until one is loaded (the
    /// shader uses the texel only in image mode).
    pub texture_group: wgpu::BindGroup,
    texture_version: u64,
}

impl MeshPipeline {
    /// Creates the pipeline for color target `format`.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("bdh mesh"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("bdh mesh view"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let texture_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("bdh mesh texture"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("bdh mesh"),
            bind_group_layouts: &[Some(&layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("bdh mesh"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x2, 1 => Float32x2, 2 => Float32],
                })],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("bdh mesh view"),
            size: std::mem::size_of::<View>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("bdh mesh view"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("bdh mesh texture"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let placeholder = TextureImage {
            width: 1,
            height: 1,
            rgba: vec![255; 4],
            version: 0,
        };
        let texture_group =
            Self::texture_group(device, &texture_layout, &sampler, None, &placeholder);
        Self {
            pipeline,
            bind_group,
            uniform,
            texture_layout,
            sampler,
            texture_group,
            texture_version: 0,
        }
    }

    fn texture_group(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        sampler: &wgpu::Sampler,
        queue: Option<&wgpu::Queue>,
        image: &TextureImage,
    ) -> wgpu::BindGroup {
        let size = wgpu::Extent3d {
            width: image.width.max(1),
            height: image.height.max(1),
            depth_or_array_layers: 1,
        };
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("bdh mesh texture"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        if let Some(queue) = queue {
            queue.write_texture(
                texture.as_image_copy(),
                &image.rgba,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * size.width),
                    rows_per_image: Some(size.height),
                },
                size,
            );
        }
        let view = texture.create_view(&Default::default());
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("bdh mesh texture"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(sampler),
                },
            ],
        })
    }

    /// Uploads `image` when its version differs from the one bound.
    pub fn set_texture(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        image: &TextureImage,
    ) {
        if image.version == self.texture_version {
            return;
        }
        self.texture_group = Self::texture_group(
            device,
            &self.texture_layout,
            &self.sampler,
            Some(queue),
            image,
        );
        self.texture_version = image.version;
    }
}

/// GPU-side mesh buffers, grown when needed and rewritten when the mesh version changes.
pub struct MeshBuffers {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    pub version: u64,
}

impl MeshBuffers {
    /// Uploads `mesh` into the buffers, reallocating when they are too small.
    pub fn upload(
        this: &mut Option<Self>,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        mesh: &MeshData,
    ) {
        if this.as_ref().is_some_and(|b| b.version == mesh.version) {
            return;
        }
        let vbytes: &[u8] = bytemuck::cast_slice(&mesh.vertices);
        let ibytes: &[u8] = bytemuck::cast_slice(&mesh.indices);
        let fits = this.as_ref().is_some_and(|b| {
            b.vertices.size() >= vbytes.len() as u64 && b.indices.size() >= ibytes.len() as u64
        });
        if !fits {
            let make = |label, size: usize, usage| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: (size.max(16) as u64).next_multiple_of(wgpu::COPY_BUFFER_ALIGNMENT),
                    usage: usage | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            };
            *this = Some(Self {
                vertices: make(
                    "bdh mesh vertices",
                    vbytes.len(),
                    wgpu::BufferUsages::VERTEX,
                ),
                indices: make("bdh mesh indices", ibytes.len(), wgpu::BufferUsages::INDEX),
                index_count: 0,
                version: u64::MAX,
            });
        }
        let b = this.as_mut().expect("allocated");
        queue.write_buffer(&b.vertices, 0, &pad4(vbytes));
        queue.write_buffer(&b.indices, 0, &pad4(ibytes));
        b.index_count = mesh.indices.len() as u32;
        b.version = mesh.version;
    }
}

fn pad4(bytes: &[u8]) -> Vec<u8> {
    let mut v = bytes.to_vec();
    v.resize(bytes.len().next_multiple_of(4).max(4), 0);
    v
}

/// A mesh ready for the GPU; `version` changes whenever the contents do.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeshData {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    pub version: u64,
}

/// What egui's callback resources hold for us.
pub struct Resources {
    pub pipeline: MeshPipeline,
    pub buffers: Option<MeshBuffers>,
}

/// The paint callback of the canvas.
pub struct MeshCallback {
    pub mesh: Arc<MeshData>,
    pub view: View,
    /// The texture image to bind, if one is loaded.
    pub image: Option<Arc<TextureImage>>,
}

impl egui_wgpu::CallbackTrait for MeshCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(r) = resources.get_mut::<Resources>() {
            if let Some(image) = &self.image {
                r.pipeline.set_texture(device, queue, image);
            }
            queue.write_buffer(&r.pipeline.uniform, 0, bytemuck::bytes_of(&self.view));
            MeshBuffers::upload(&mut r.buffers, device, queue, &self.mesh);
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(r) = resources.get::<Resources>() else {
            return;
        };
        let Some(b) = &r.buffers else { return };
        if b.index_count == 0 {
            return;
        }
        pass.set_pipeline(&r.pipeline.pipeline);
        pass.set_bind_group(0, &r.pipeline.bind_group, &[]);
        pass.set_bind_group(1, &r.pipeline.texture_group, &[]);
        pass.set_vertex_buffer(0, b.vertices.slice(..));
        pass.set_index_buffer(b.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..b.index_count, 0, 0..1);
    }
}
