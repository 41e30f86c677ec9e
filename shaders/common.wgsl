// Shared by every clump pipeline; the renderer prepends it to each shader.

struct Globals {
    view: mat4x4<f32>,
    proj: mat4x4<f32>,
    line_color: vec4<f32>,
    // World units per pixel along x and y (1D and 2D).
    px: vec2<f32>,
    box_len: f32,
    rod_half_height: f32,
    flags: u32,
}

const FLAG_RODS: u32 = 1u;
const FLAG_ENCODE_SRGB: u32 = 2u;

@group(0) @binding(0) var<uniform> g: Globals;

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// Shading happens in linear light; an sRGB target encodes by itself, a UNORM one needs it here.
fn to_target(c: vec3<f32>) -> vec3<f32> {
    if (g.flags & FLAG_ENCODE_SRGB) != 0u {
        return linear_to_srgb(c);
    }
    return c;
}

// Corners of a quad drawn as a 4-vertex triangle strip, in [-1, 1]^2.
fn quad_corner(vi: u32) -> vec2<f32> {
    return vec2<f32>(f32(vi & 1u), f32(vi >> 1u)) * 2.0 - 1.0;
}

struct Instance {
    @location(0) center: vec3<f32>,
    @location(1) radius: f32,
    @location(2) color: vec4<f32>,
}
