//! The mesh pipeline of `shaders/mesh.wgsl`: created once per target format, with its uniform
//! buffer and texture bind group; vertex and index buffers re-uploaded only when the mesh
//! changes. The editor draws it through egui-wgpu's callback, [`crate::offscreen`] into a
//! texture.

use bytemuck::{Pod, Zeroable};

use crate::view::View;

/// The WGSL source of the mesh pipeline.
pub const SHADER: &str = include_str!("../../../shaders/mesh.wgsl");

/// One vertex: deformed position, source texture coordinate, the colormapped value.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable, PartialEq)]
pub struct Vertex {
    pub position: [f32; 2],
    pub uv: [f32; 2],
    pub value: f32,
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
    /// The mesh's edges as a line list over the same vertices, blended dark over the mesh.
    pub edges: wgpu::RenderPipeline,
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
        let (layout, texture_layout) = bind_group_layouts(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("bdh mesh"),
            bind_group_layouts: &[Some(&layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let make = |label, topology, fragment, blend| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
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
                primitive: wgpu::PrimitiveState {
                    topology,
                    ..Default::default()
                },
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &shader,
                    entry_point: Some(fragment),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let pipeline = make(
            "bdh mesh",
            wgpu::PrimitiveTopology::TriangleList,
            "fs_main",
            None,
        );
        let edges = make(
            "bdh mesh edges",
            wgpu::PrimitiveTopology::LineList,
            "fs_edge",
            Some(wgpu::BlendState::ALPHA_BLENDING),
        );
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
            edges,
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
        if image.version != self.texture_version {
            self.replace_texture(device, queue, image);
        }
    }

    /// Uploads `image` and binds it, whatever its version.
    pub fn replace_texture(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        image: &TextureImage,
    ) {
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

/// The layouts of the view uniform (group 0) and of the texture with its sampler (group 1).
fn bind_group_layouts(device: &wgpu::Device) -> (wgpu::BindGroupLayout, wgpu::BindGroupLayout) {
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
    (layout, texture_layout)
}

/// GPU-side mesh buffers, grown when needed and rewritten when the mesh version changes.
pub struct MeshBuffers {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    /// The edges' line list.
    pub edge_indices: wgpu::Buffer,
    pub edge_count: u32,
    pub version: u64,
}

impl MeshBuffers {
    /// Uploads `mesh` unless the buffers already hold its version.
    pub fn upload(
        this: &mut Option<Self>,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        mesh: &MeshData,
    ) {
        if this.as_ref().is_none_or(|b| b.version != mesh.version) {
            Self::write(this, device, queue, mesh);
        }
    }

    /// Writes `mesh` into the buffers whatever its version, reallocating when they are too
    /// small.
    pub fn write(
        this: &mut Option<Self>,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        mesh: &MeshData,
    ) {
        let vbytes: &[u8] = bytemuck::cast_slice(&mesh.vertices);
        let ibytes: &[u8] = bytemuck::cast_slice(&mesh.indices);
        let ebytes: &[u8] = bytemuck::cast_slice(&mesh.edges);
        let fits = this.as_ref().is_some_and(|b| {
            b.vertices.size() >= vbytes.len() as u64
                && b.indices.size() >= ibytes.len() as u64
                && b.edge_indices.size() >= ebytes.len() as u64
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
                edge_indices: make("bdh mesh edges", ebytes.len(), wgpu::BufferUsages::INDEX),
                edge_count: 0,
                version: u64::MAX,
            });
        }
        let b = this.as_mut().expect("allocated");
        queue.write_buffer(&b.vertices, 0, &pad4(vbytes));
        queue.write_buffer(&b.indices, 0, &pad4(ibytes));
        queue.write_buffer(&b.edge_indices, 0, &pad4(ebytes));
        b.index_count = mesh.indices.len() as u32;
        b.edge_count = mesh.edges.len() as u32;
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
    /// Triangle list.
    pub indices: Vec<u32>,
    /// Line list of the edges to outline (empty for none).
    pub edges: Vec<u32>,
    pub version: u64,
}

/// The line list of `triangles`' edges, each shared edge once.
pub fn edge_list(triangles: &[[u32; 3]]) -> Vec<u32> {
    let mut edges: Vec<(u32, u32)> = triangles
        .iter()
        .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges.into_iter().flat_map(|(a, b)| [a, b]).collect()
}

#[cfg(test)]
mod tests {
    /// Two triangles sharing an edge have five edges.
    #[test]
    fn shared_edges_are_listed_once() {
        let e = super::edge_list(&[[0, 1, 2], [0, 2, 3]]);
        assert_eq!(e, vec![0, 1, 0, 2, 0, 3, 1, 2, 2, 3]);
    }
}
