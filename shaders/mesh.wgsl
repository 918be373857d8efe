// The deformed mesh, coloured by a distortion quantity through a colormap, optionally
// multiplied by a checkerboard texture in source coordinates.

struct View {
    // world -> clip: clip = world * scale + offset
    scale: vec2<f32>,
    offset: vec2<f32>,
    // value -> [0, 1]: t = (value - lo) / (hi - lo)
    range: vec2<f32>,
    // 0 turbo, 1 viridis, 2 jet, 3 none (light grey)
    colormap: u32,
    // 0 none, 1 checkerboard, 2 image
    texture: u32,
};

@group(0) @binding(0) var<uniform> view: View;
// The texture image, mapped by the source positions normalised to their bounding box.
@group(1) @binding(0) var image_texture: texture_2d<f32>;
@group(1) @binding(1) var image_sampler: sampler;

struct VertexIn {
    @location(0) position: vec2<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) value: f32,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) value: f32,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = vec4<f32>(v.position * view.scale + view.offset, 0.0, 1.0);
    out.uv = v.uv;
    out.value = v.value;
    return out;
}

// Turbo (Mikhailov 2019), polynomial approximation.
fn turbo(t: f32) -> vec3<f32> {
    let x = clamp(t, 0.0, 1.0);
    let r = 0.13572138 + x * (4.61539260 + x * (-42.66032258 + x * (132.13108234 + x * (-152.94239396 + x * 59.28637943))));
    let g = 0.09140261 + x * (2.19418839 + x * (4.84296658 + x * (-14.18503333 + x * (4.27729857 + x * 2.82956604))));
    let b = 0.10667330 + x * (12.64194608 + x * (-60.58204836 + x * (110.36276771 + x * (-89.90310912 + x * 27.34824973))));
    return clamp(vec3<f32>(r, g, b), vec3<f32>(0.0), vec3<f32>(1.0));
}

// Viridis, polynomial approximation.
fn viridis(t: f32) -> vec3<f32> {
    let x = clamp(t, 0.0, 1.0);
    let c0 = vec3<f32>(0.2777273272234177, 0.005407344544966578, 0.3340998053353061);
    let c1 = vec3<f32>(0.1050930431085774, 1.404613529898575, 1.384590162594685);
    let c2 = vec3<f32>(-0.3308618287255563, 0.214847559468213, 0.09509516302823659);
    let c3 = vec3<f32>(-4.634230498983486, -5.799100973351585, -19.33244095627987);
    let c4 = vec3<f32>(6.228269936347081, 14.17993336680509, 56.69055260068105);
    let c5 = vec3<f32>(4.776384997670288, -13.74514537774601, -65.35303263337234);
    let c6 = vec3<f32>(-5.435455855934631, 4.645852612178535, 26.3124352495832);
    return clamp(c0 + x * (c1 + x * (c2 + x * (c3 + x * (c4 + x * (c5 + x * c6))))), vec3<f32>(0.0), vec3<f32>(1.0));
}

// Jet, as in the paper's figures.
fn jet(t: f32) -> vec3<f32> {
    let x = clamp(t, 0.0, 1.0);
    return clamp(vec3<f32>(1.5 - abs(4.0 * x - 3.0), 1.5 - abs(4.0 * x - 2.0), 1.5 - abs(4.0 * x - 1.0)), vec3<f32>(0.0), vec3<f32>(1.0));
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let span = max(view.range.y - view.range.x, 1e-6);
    let t = (in.value - view.range.x) / span;
    var color: vec3<f32>;
    if (view.colormap == 1u) {
        color = viridis(t);
    } else if (view.colormap == 2u) {
        color = jet(t);
    } else if (view.colormap == 3u) {
        color = vec3<f32>(0.85, 0.85, 0.85);
    } else {
        color = turbo(t);
    }
    // Sampled unconditionally: textureSample needs uniform control flow.
    let texel = textureSample(image_texture, image_sampler, vec2<f32>(in.uv.x, 1.0 - in.uv.y)).rgb;
    if (view.texture == 2u) {
        color = color * texel;
    }
    if (view.texture == 1u) {
        let cells = floor(in.uv * 16.0);
        let odd = (i32(cells.x) + i32(cells.y)) % 2;
        if (odd != 0) {
            color = color * 0.72;
        }
    }
    return vec4<f32>(color, 1.0);
}

// The mesh's edges, drawn as lines over it.
@fragment
fn fs_edge(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(0.0, 0.0, 0.0, 0.3);
}
