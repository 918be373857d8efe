//! The editor's side of the shared renderer ([`bdh_render`]): the mesh pipeline drawn in the
//! canvas through egui-wgpu's callback, its buffers re-uploaded in `prepare` only when the mesh
//! changed.

use std::sync::Arc;

use egui_wgpu::wgpu;

pub use bdh_render::{
    Colormap, MeshBuffers, MeshData, MeshPipeline, SHADER, TextureImage, TextureMode, Vertex, View,
    colormap,
};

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
    /// Outline the mesh's edges.
    pub edges: bool,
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
        if self.edges && b.edge_count > 0 {
            pass.set_pipeline(&r.pipeline.edges);
            pass.set_index_buffer(b.edge_indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..b.edge_count, 0, 0..1);
        }
    }
}
