// The colour bar panel: a CPU-drawn sRGB image copied pixel for pixel into its viewport.

@group(1) @binding(0) var panel: texture_2d<f32>;

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

// One triangle covering the viewport.
@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> Varyings {
    let uv = vec2<f32>(f32((vi << 1u) & 2u), f32(vi & 2u));
    var out: Varyings;
    out.clip = vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    return out;
}

@fragment
fn fs_main(in: Varyings) -> @location(0) vec4<f32> {
    let size = vec2<f32>(textureDimensions(panel));
    let texel = vec2<i32>(min(floor(in.uv * size), size - 1.0));
    return vec4<f32>(to_target(textureLoad(panel, texel, 0).rgb), 1.0);
}
