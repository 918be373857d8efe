//! The renderer without a window: every WGSL file validated with naga, and the mesh pipeline
//! drawn offscreen into a texture whose pixels are checked against the colormap.

use editor::render::{Colormap, MeshBuffers, MeshData, MeshPipeline, Vertex, View, colormap};
use egui_wgpu::wgpu;

#[test]
fn every_shader_validates() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shaders");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let src = std::fs::read_to_string(&path).unwrap();
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::all(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{}: {e:?}", path.display()));
            count += 1;
        }
    }
    assert!(count >= 1);
}

fn device() -> (wgpu::Device, wgpu::Queue) {
    pollster::block_on(async {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::LowPower,
                ..Default::default()
            })
            .await
            .expect("a wgpu adapter (llvmpipe/lavapipe on CPU-only machines)");
        adapter
            .request_device(&wgpu::DeviceDescriptor::default())
            .await
            .expect("a device")
    })
}

#[test]
fn offscreen_render_matches_the_colormap() {
    let (device, queue) = device();
    let (w, h) = (256u32, 64u32);
    let format = wgpu::TextureFormat::Rgba8Unorm;
    let pipeline = MeshPipeline::new(&device, format);
    // A quad over [0, 1] x [0, 1] whose value is x.
    let quad = |x: f32, y: f32| Vertex {
        position: [x, y],
        uv: [x, y],
        value: x,
    };
    let mesh = MeshData {
        vertices: vec![
            quad(0.0, 0.0),
            quad(1.0, 0.0),
            quad(1.0, 1.0),
            quad(0.0, 1.0),
        ],
        indices: vec![0, 1, 2, 0, 2, 3],
        version: 1,
    };
    let mut buffers = None;
    MeshBuffers::upload(&mut buffers, &device, &queue, &mesh);
    let b = buffers.unwrap();
    // World [0,1]² to clip [-1,1]².
    let view = View {
        scale: [2.0, 2.0],
        offset: [-1.0, -1.0],
        range: [0.0, 1.0],
        colormap: Colormap::Turbo as u32,
        texture: 0,
    };
    queue.write_buffer(&pipeline.uniform, 0, bytemuck::bytes_of(&view));
    let target = device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let tv = target.create_view(&Default::default());
    let bytes_per_row = (w * 4).next_multiple_of(256);
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: (bytes_per_row * h) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: None,
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &tv,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&pipeline.pipeline);
        pass.set_bind_group(0, &pipeline.bind_group, &[]);
        pass.set_vertex_buffer(0, b.vertices.slice(..));
        pass.set_index_buffer(b.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..b.index_count, 0, 0..1);
    }
    encoder.copy_texture_to_buffer(
        target.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(bytes_per_row),
                rows_per_image: Some(h),
            },
        },
        wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    readback
        .slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.unwrap());
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let data = readback
        .slice(..)
        .get_mapped_range()
        .expect("mapped")
        .to_vec();
    for px in [8u32, 64, 128, 200, 250] {
        let row = h / 2;
        let i = (row * bytes_per_row + px * 4) as usize;
        let got = [data[i], data[i + 1], data[i + 2]].map(|c| c as f32 / 255.0);
        // Pixel centers: x = (px + 0.5) / w is the interpolated value.
        let want = colormap(Colormap::Turbo, (px as f32 + 0.5) / w as f32);
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() < 3.0 / 255.0,
                "pixel {px}: {got:?} vs {want:?}"
            );
        }
    }
}
