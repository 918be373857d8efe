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

/// Draws a quad over [0, 1]² whose value is x into a `w × h` texture and reads it back.
fn draw(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    pipeline: &MeshPipeline,
    view: View,
    w: u32,
    h: u32,
) -> (Vec<u8>, u32) {
    let format = wgpu::TextureFormat::Rgba8Unorm;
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
    MeshBuffers::upload(&mut buffers, device, queue, &mesh);
    let b = buffers.unwrap();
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
        pass.set_bind_group(1, &pipeline.texture_group, &[]);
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
    (data, bytes_per_row)
}

#[test]
fn offscreen_render_matches_the_colormap() {
    let (device, queue) = device();
    let (w, h) = (256u32, 64u32);
    let mut pipeline = MeshPipeline::new(&device, wgpu::TextureFormat::Rgba8Unorm);
    // World [0,1]² to clip [-1,1]².
    let view = View {
        scale: [2.0, 2.0],
        offset: [-1.0, -1.0],
        range: [0.0, 1.0],
        colormap: Colormap::Turbo as u32,
        texture: 0,
    };
    let pixel = |data: &[u8], bpr: u32, px: u32| {
        let i = ((h / 2) * bpr + px * 4) as usize;
        [data[i], data[i + 1], data[i + 2]].map(|c| c as f32 / 255.0)
    };
    let (data, bpr) = draw(&device, &queue, &pipeline, view, w, h);
    for px in [8u32, 64, 128, 200, 250] {
        let got = pixel(&data, bpr, px);
        // Pixel centers: x = (px + 0.5) / w is the interpolated value.
        let want = colormap(Colormap::Turbo, (px as f32 + 0.5) / w as f32);
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() < 3.0 / 255.0,
                "pixel {px}: {got:?} vs {want:?}"
            );
        }
    }
    // A loaded image multiplies the colormap: a uniform sRGB (255, 128, 0) image.
    let image = editor::render::TextureImage {
        width: 2,
        height: 2,
        rgba: [255u8, 128, 0, 255].repeat(4),
        version: 7,
    };
    pipeline.set_texture(&device, &queue, &image);
    let (data, bpr) = draw(
        &device,
        &queue,
        &pipeline,
        View {
            texture: 2,
            colormap: Colormap::Jet as u32,
            ..view
        },
        w,
        h,
    );
    let srgb_half = ((128.0f32 / 255.0 + 0.055) / 1.055).powf(2.4);
    for px in [40u32, 128, 220] {
        let got = pixel(&data, bpr, px);
        let c = colormap(Colormap::Jet, (px as f32 + 0.5) / w as f32);
        let want = [c[0], c[1] * srgb_half, 0.0];
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() < 4.0 / 255.0,
                "textured pixel {px}: {got:?} vs {want:?}"
            );
        }
    }
}
