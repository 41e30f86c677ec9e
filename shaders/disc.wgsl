// 2D discs and 1D rods: one quad per particle, the exact shape cut out in the fragment shader
// with a one-pixel linear coverage ramp centred on the true edge, so that summed coverage
// equals the shape's area.

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    // From the particle's centre, world units.
    @location(0) offset: vec2<f32>,
    @location(1) world: vec2<f32>,
    @location(2) @interpolate(flat) half_size: vec2<f32>,
    @location(3) @interpolate(flat) color: vec3<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, inst: Instance) -> Varyings {
    var half_size = vec2<f32>(inst.radius);
    if (g.flags & FLAG_RODS) != 0u {
        half_size.y = g.rod_half_height;
    }
    // Grown by more than half a pixel so the coverage ramp outside the edge is rasterised too.
    let offset = quad_corner(vi) * (half_size + g.px);
    let world = inst.center.xy + offset;
    var out: Varyings;
    out.clip = g.proj * g.view * vec4<f32>(world, 0.0, 1.0);
    out.offset = offset;
    out.world = world;
    out.half_size = half_size;
    out.color = srgb_to_linear(inst.color.rgb);
    return out;
}

@fragment
fn fs_main(in: Varyings) -> @location(0) vec4<f32> {
    let rods = (g.flags & FLAG_RODS) != 0u;
    // Periodic images reach out of the box; the picture is the box itself.
    let outside_x = in.world.x < 0.0 || in.world.x > g.box_len;
    let outside_y = !rods && (in.world.y < 0.0 || in.world.y > g.box_len);
    if outside_x || outside_y {
        discard;
    }
    var coverage: f32;
    if rods {
        let edge = (abs(in.offset) - in.half_size) / g.px;
        coverage = clamp(0.5 - edge.x, 0.0, 1.0) * clamp(0.5 - edge.y, 0.0, 1.0);
    } else {
        coverage = clamp(0.5 - (length(in.offset) - in.half_size.x) / g.px.x, 0.0, 1.0);
    }
    if coverage <= 0.0 {
        discard;
    }
    return vec4<f32>(to_target(in.color), coverage);
}
