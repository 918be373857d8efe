//! # bdh-render
//!
//! Drawing deformed meshes with a distortion colormap, shared by the editor and the `bdh render`
//! and `bdh compare` commands. `bdh-core` keeps no GPU dependency; this crate depends on it
//! for the bounds and the distortion of `(f_z, f_z̄)`.
//!
//! - [`colormap`](mod@colormap): turbo, viridis and jet, the shader's polynomials mirrored on the CPU.
//! - [`view`]: the view transform (pan, zoom, fit; glam) and the shader's uniform block.
//! - [`quantity`]: τ, k, σ, Σ, their ranges against the bounds, and their values.
//! - [`pipeline`]: the wgpu pipeline of `shaders/mesh.wgsl` and its buffers.
//! - [`offscreen`]: that pipeline drawn into a texture and read back, without a window.
//! - [`figure`]: a picture with caption, overlays and legend, for papers and reports.

pub mod colormap;
pub mod figure;
pub mod offscreen;
pub mod pipeline;
pub mod quantity;
pub mod view;

pub use colormap::{Colormap, colormap, colormap_rgb8};
pub use figure::{Figure, Handle, Legend, Placement};
pub use glam;
pub use offscreen::{Offscreen, RenderError};
pub use pipeline::{MeshBuffers, MeshData, MeshPipeline, SHADER, TextureImage, Vertex, edge_list};
pub use quantity::{Distortions, Quantity};
pub use view::{TextureMode, View, ViewTransform};
