// Instanced shapes with analytic antialiasing. Each instance is a quad in a layer frame
// (world metres, or pixels for the screen layer); the fragment shader evaluates the shape's
// signed distance d in local units and covers clamp(0.5 - d / pixel, 0, 1).

struct ViewUniform {
    // Mode 0: clip = clip_from_layer * p (top view, pinhole, screen layer).
    clip_from_layer: mat4x4<f32>,
    // Mode 1 (camera view): p_camera = camera_from_world * p, then OpenCV's plumb-bob
    // distortion per vertex and the intrinsics of the output image.
    camera_from_world: mat4x4<f32>,
    // fx, fy, cx, cy in output pixels.
    intrinsics: vec4<f32>,
    // k1, k2, p1, p2.
    dist: vec4<f32>,
    // k3, output width, output height, near plane (m).
    extra: vec4<f32>,
    // Approximate layer units per pixel, to grow quads for the antialiased edge.
    px_size: f32,
    mode: u32,
    // Largest r^2 (normalized) distorted; beyond it vertices are projected undistorted.
    r2_max: f32,
    _pad: f32,
};

@group(0) @binding(0) var<uniform> view: ViewUniform;
@group(0) @binding(1) var atlas: texture_2d<f32>;
@group(0) @binding(2) var floor_image: texture_2d<f32>;
@group(0) @binding(3) var samp: sampler;

// Kinds, as in shapes.rs `Kind` (the vertex shader only needs these two).
const K_GLYPH: u32 = 6u;
const K_IMAGE: u32 = 7u;
const TAU: f32 = 6.28318530718;

fn to_clip(p: vec3<f32>) -> vec4<f32> {
    if (view.mode == 0u) {
        return view.clip_from_layer * vec4(p, 1.0);
    }
    let c = (view.camera_from_world * vec4(p, 1.0)).xyz;
    let inv_z = 1.0 / max(abs(c.z), 1e-6);
    let x = c.x * inv_z;
    let y = c.y * inv_z;
    let r2 = x * x + y * y;
    var xd = x;
    var yd = y;
    if (r2 <= view.r2_max) {
        let k = view.dist;
        let radial = 1.0 + r2 * (k.x + r2 * (k.y + r2 * view.extra.x));
        xd = x * radial + 2.0 * k.z * x * y + k.w * (r2 + 2.0 * x * x);
        yd = y * radial + k.z * (r2 + 2.0 * y * y) + 2.0 * k.w * x * y;
    }
    let u = view.intrinsics.x * xd + view.intrinsics.z;
    let v = view.intrinsics.y * yd + view.intrinsics.w;
    let ndc = vec2(2.0 * (u + 0.5) / view.extra.y - 1.0, 1.0 - 2.0 * (v + 0.5) / view.extra.z);
    // w = depth keeps the interpolation perspective-correct; behind the near plane clips.
    return vec4(ndc * c.z, c.z - view.extra.w, c.z);
}

struct VsOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) local: vec2<f32>,
    @location(1) @interpolate(flat) half: vec2<f32>,
    @location(2) @interpolate(flat) kind: u32,
    @location(3) @interpolate(flat) color: vec4<f32>,
    @location(4) @interpolate(flat) params: vec4<f32>,
    @location(5) uv: vec2<f32>,
};

@vertex
fn vs_shape(@builtin(vertex_index) vi: u32,
            @location(0) centre: vec2<f32>,
            @location(1) axis: vec2<f32>,
            @location(2) half: vec2<f32>,
            @location(3) z: f32,
            @location(4) kind: u32,
            @location(5) color: vec4<f32>,
            @location(6) params: vec4<f32>) -> VsOut {
    var corners = array<vec2<f32>, 6>(vec2(-1.0, -1.0), vec2(1.0, -1.0), vec2(1.0, 1.0),
                                      vec2(-1.0, -1.0), vec2(1.0, 1.0), vec2(-1.0, 1.0));
    let c = corners[vi];
    let k = kind & 0xffu;
    var margin = 1.5 * view.px_size;
    if (k == K_GLYPH || k == K_IMAGE) {
        margin = 0.0;
    }
    let local = c * (half + vec2(margin));
    let p = centre + axis * local.x + vec2(-axis.y, axis.x) * local.y;
    var o: VsOut;
    o.pos = to_clip(vec3(p, z));
    o.local = local;
    o.half = half;
    o.kind = kind;
    o.color = color;
    o.params = params;
    let t = c * 0.5 + vec2(0.5);
    if (k == K_GLYPH) {
        // Screen layer: local +y is down the screen, like texture v.
        o.uv = mix(params.xy, params.zw, t);
    } else {
        // World layer: image row 0 is at the top (+y).
        o.uv = vec2(t.x, 1.0 - t.y);
    }
    return o;
}

fn cover(d: f32, px: f32) -> f32 {
    return clamp(0.5 - d / px, 0.0, 1.0);
}

// Isosceles triangle (Inigo Quilez): tip at the origin, base at y = q.y, half base q.x.
fn sd_tri_iso(p_in: vec2<f32>, q: vec2<f32>) -> f32 {
    let p = vec2(abs(p_in.x), p_in.y);
    let a = p - q * clamp(dot(p, q) / dot(q, q), 0.0, 1.0);
    let b = p - q * vec2(clamp(p.x / q.x, 0.0, 1.0), 1.0);
    let s = -sign(q.y);
    let d = min(vec2(dot(a, a), s * (p.x * q.y - p.y * q.x)), vec2(dot(b, b), s * (p.y - q.y)));
    return -sqrt(d.x) * sign(d.y);
}

// Marker cell at local point l: x = 1 inside, y = 1 if white. Top edge faces local +x.
fn marker_cell(l: vec2<f32>, half: f32, code: u32) -> vec2<f32> {
    let cell = floor((vec2(-l.y, -l.x) / (2.0 * half) + vec2(0.5)) * 6.0);
    if (cell.x < 0.0 || cell.y < 0.0 || cell.x > 5.0 || cell.y > 5.0) {
        return vec2(0.0, 0.0);
    }
    let col = i32(cell.x);
    let row = i32(cell.y);
    if (col == 0 || row == 0 || col == 5 || row == 5) {
        return vec2(1.0, 0.0);
    }
    let bit = 15u - u32((row - 1) * 4 + (col - 1));
    return vec2(1.0, f32((code >> bit) & 1u));
}

// One fragment entry point per kind (a single shader with a switch costs every fragment all
// the cases on a software rasterizer). Derivatives first, in uniform control flow.
fn px_of(local: vec2<f32>) -> f32 {
    return max(0.5 * (length(dpdx(local)) + length(dpdy(local))), 1e-7);
}

fn shade(in: VsOut, a: f32) -> vec4<f32> {
    return vec4(in.color.rgb, in.color.a * a);
}

@fragment
fn fs_disc(in: VsOut) -> @location(0) vec4<f32> {
    let px = px_of(in.local);
    return shade(in, cover(length(in.local) - in.half.x, px));
}

@fragment
fn fs_ring(in: VsOut) -> @location(0) vec4<f32> {
    let px = px_of(in.local);
    let l = in.local;
    var d = abs(length(l) - in.params.x) - 0.5 * in.params.y;
    if (in.params.z > 0.0) {
        let f = fract(atan2(l.y, l.x) / TAU * in.params.z);
        let dash_len = TAU * in.params.x / in.params.z;
        d = max(d, (abs(f - 0.25) - 0.25) * dash_len);
    }
    var a = cover(d, px);
    if (in.params.w > 0.0) {
        a = clamp(1.0 - d / in.params.w, 0.0, 1.0) * cover(d - in.params.w, px);
        a = a * a;
    }
    return shade(in, a);
}

@fragment
fn fs_box(in: VsOut) -> @location(0) vec4<f32> {
    let px = px_of(in.local);
    let r = in.params.x;
    let q = abs(in.local) - in.half + vec2(r);
    return shade(in, cover(length(max(q, vec2(0.0))) + min(max(q.x, q.y), 0.0) - r, px));
}

@fragment
fn fs_capsule(in: VsOut) -> @location(0) vec4<f32> {
    let px = px_of(in.local);
    let l = in.local;
    return shade(in, cover(length(vec2(max(abs(l.x) - in.params.x, 0.0), l.y)) - in.params.y, px));
}

@fragment
fn fs_triangle(in: VsOut) -> @location(0) vec4<f32> {
    let px = px_of(in.local);
    let l = in.local;
    let d = sd_tri_iso(vec2(l.y, in.half.x - l.x), vec2(in.half.y, 2.0 * in.half.x));
    return shade(in, cover(d, px));
}

@fragment
fn fs_marker(in: VsOut) -> @location(0) vec4<f32> {
    // 4 x 4 supersampling over the pixel footprint: exact bits, smooth edges.
    let dx = dpdx(in.local);
    let dy = dpdy(in.local);
    let code = in.kind >> 16u;
    var inside = 0.0;
    var white = 0.0;
    for (var i = 0; i < 4; i++) {
        for (var j = 0; j < 4; j++) {
            let o = (vec2(f32(i), f32(j)) + vec2(0.5)) / 4.0 - vec2(0.5);
            let s = marker_cell(in.local + dx * o.x + dy * o.y, in.half.x, code);
            inside += s.x;
            white += s.y;
        }
    }
    return vec4(vec3(white / max(inside, 1.0)), in.color.a * inside / 16.0);
}

@fragment
fn fs_glyph(in: VsOut) -> @location(0) vec4<f32> {
    return shade(in, textureSampleLevel(atlas, samp, in.uv, 0.0).r);
}

@fragment
fn fs_image(in: VsOut) -> @location(0) vec4<f32> {
    let t = textureSampleLevel(floor_image, samp, in.uv, 0.0);
    return vec4(t.rgb, t.a * in.color.a);
}

@fragment
fn fs_glow(in: VsOut) -> @location(0) vec4<f32> {
    let r = length(in.local) / in.half.x;
    return shade(in, select(0.0, exp(-4.0 * r * r) * (1.0 - r), r < 1.0));
}

// Polygon fills (plain triangles, edges covered by antialiased outlines).
struct MeshOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_mesh(@location(0) pos: vec3<f32>, @location(1) color: vec4<f32>) -> MeshOut {
    var o: MeshOut;
    o.pos = to_clip(pos);
    o.color = color;
    return o;
}

@fragment
fn fs_mesh(in: MeshOut) -> @location(0) vec4<f32> {
    return in.color;
}
