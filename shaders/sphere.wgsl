// 3D spheres as ray-cast impostors: a camera-facing quad per sphere, the exact surface found per
// pixel, with its true depth written so that spheres intersect and hide each other correctly.

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    // The point on the quad, view space; the eye is at the origin.
    @location(0) ray: vec3<f32>,
    @location(1) @interpolate(flat) center: vec3<f32>,
    @location(2) @interpolate(flat) radius: f32,
    @location(3) @interpolate(flat) color: vec3<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, inst: Instance) -> Varyings {
    var out: Varyings;
    let c = (g.view * vec4<f32>(inst.center, 1.0)).xyz;
    let r = inst.radius;
    let d2 = dot(c, c);
    if d2 <= r * r * 1.0001 {
        // The eye is inside this sphere: a point beyond the far plane is clipped away.
        out.clip = vec4<f32>(0.0, 0.0, 2.0, 1.0);
        return out;
    }
    let d = sqrt(d2);
    let axis = c / d;
    // The tangent cone from the eye has sin(alpha) = r / d. A square through the centre,
    // perpendicular to the cone's axis, with half-side d tan(alpha), contains the cone's cross
    // section, so its projection covers the sphere's silhouette wherever it is on screen.
    let half_side = r * d / sqrt(d2 - r * r);
    var up = vec3<f32>(0.0, 1.0, 0.0);
    if abs(axis.y) > 0.9 {
        up = vec3<f32>(1.0, 0.0, 0.0);
    }
    let u = normalize(cross(up, axis));
    let v = cross(axis, u);
    let corner = quad_corner(vi);
    let p = c + (corner.x * u + corner.y * v) * half_side;
    out.clip = g.proj * vec4<f32>(p, 1.0);
    out.ray = p;
    out.center = c;
    out.radius = r;
    out.color = srgb_to_linear(inst.color.rgb);
    return out;
}

struct Fragment {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_main(in: Varyings) -> Fragment {
    let dir = normalize(in.ray);
    let along = dot(dir, in.center);
    // Squared distance of the ray from the centre, from the perpendicular part directly:
    // b^2 - |c|^2 would cancel catastrophically for small spheres seen from far away.
    let perp = in.center - along * dir;
    let h = in.radius * in.radius - dot(perp, perp);
    if h < 0.0 {
        discard;
    }
    let hit = dir * (along - sqrt(h));
    let n = (hit - in.center) / in.radius;
    let light = normalize(vec3<f32>(-0.4, 0.6, 0.7));
    let diffuse = max(dot(n, light), 0.0);
    let specular = pow(max(dot(n, normalize(light - dir)), 0.0), 48.0);
    let shade = in.color * (0.22 + 0.78 * diffuse) + vec3<f32>(0.22 * specular);
    let clip = g.proj * vec4<f32>(hit, 1.0);
    var out: Fragment;
    out.color = vec4<f32>(to_target(shade), 1.0);
    out.depth = clip.z / clip.w;
    return out;
}
