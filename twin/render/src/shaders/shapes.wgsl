// Instanced shapes with analytic antialiasing. Each instance is a quad in a layer frame
// (world metres, or pixels for the screen layer); the fragment shader evaluates the shape's
// signed distance d in local units and covers clamp(0.5 - d / pixel, 0, 1).

struct ViewUniform {
    clip_from_layer: mat4x4<f32>,
    // Approximate layer units per pixel, to grow quads for the antialiased edge.
    px_size: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
};

@group(0) @binding(0) var<uniform> view: ViewUniform;
@group(0) @binding(1) var atlas: texture_2d<f32>;
@group(0) @binding(2) var floor_image: texture_2d<f32>;
@group(0) @binding(3) var samp: sampler;

const K_DISC: u32 = 0u;
const K_RING: u32 = 1u;
const K_BOX: u32 = 2u;
const K_CAPSULE: u32 = 3u;
const K_TRIANGLE: u32 = 4u;
const K_MARKER: u32 = 5u;
const K_GLYPH: u32 = 6u;
const K_IMAGE: u32 = 7u;
const K_GLOW: u32 = 8u;
const TAU: f32 = 6.28318530718;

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
    o.pos = view.clip_from_layer * vec4(p, z, 1.0);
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

@fragment
fn fs_shape(in: VsOut) -> @location(0) vec4<f32> {
    // Derivatives first, in uniform control flow.
    let dx = dpdx(in.local);
    let dy = dpdy(in.local);
    let px = max(0.5 * (length(dx) + length(dy)), 1e-7);
    let l = in.local;
    let k = in.kind & 0xffu;
    var color = in.color;
    var a = 0.0;
    switch k {
        case K_DISC: {
            a = cover(length(l) - in.half.x, px);
        }
        case K_RING: {
            let r = length(l);
            var d = abs(r - in.params.x) - 0.5 * in.params.y;
            if (in.params.z > 0.0) {
                let f = fract(atan2(l.y, l.x) / TAU * in.params.z);
                let dash_len = TAU * in.params.x / in.params.z;
                d = max(d, (abs(f - 0.25) - 0.25) * dash_len);
            }
            if (in.params.w > 0.0) {
                a = clamp(1.0 - d / in.params.w, 0.0, 1.0) * cover(d - in.params.w, px);
                a = a * a;
            } else {
                a = cover(d, px);
            }
        }
        case K_BOX: {
            let r = in.params.x;
            let q = abs(l) - in.half + vec2(r);
            a = cover(length(max(q, vec2(0.0))) + min(max(q.x, q.y), 0.0) - r, px);
        }
        case K_CAPSULE: {
            let d = length(vec2(max(abs(l.x) - in.params.x, 0.0), l.y)) - in.params.y;
            a = cover(d, px);
        }
        case K_TRIANGLE: {
            let d = sd_tri_iso(vec2(l.y, in.half.x - l.x), vec2(in.half.y, 2.0 * in.half.x));
            a = cover(d, px);
        }
        case K_MARKER: {
            // 4 x 4 supersampling over the pixel footprint: exact bits, smooth edges.
            let code = in.kind >> 16u;
            var inside = 0.0;
            var white = 0.0;
            for (var i = 0; i < 4; i++) {
                for (var j = 0; j < 4; j++) {
                    let o = (vec2(f32(i), f32(j)) + vec2(0.5)) / 4.0 - vec2(0.5);
                    let s = marker_cell(l + dx * o.x + dy * o.y, in.half.x, code);
                    inside += s.x;
                    white += s.y;
                }
            }
            a = inside / 16.0;
            color = vec4(vec3(white / max(inside, 1.0)), in.color.a);
        }
        case K_GLYPH: {
            a = textureSampleLevel(atlas, samp, in.uv, 0.0).r;
        }
        case K_IMAGE: {
            let t = textureSampleLevel(floor_image, samp, in.uv, 0.0);
            color = vec4(t.rgb, t.a * in.color.a);
            a = 1.0;
        }
        case K_GLOW: {
            let r = length(l) / in.half.x;
            a = select(0.0, exp(-4.0 * r * r) * (1.0 - r), r < 1.0);
        }
        default: {
            a = 0.0;
        }
    }
    return vec4(color.rgb, color.a * a);
}

// Polygon fills (plain triangles, edges covered by antialiased outlines).
struct MeshOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_mesh(@location(0) pos: vec3<f32>, @location(1) color: vec4<f32>) -> MeshOut {
    var o: MeshOut;
    o.pos = view.clip_from_layer * vec4(pos, 1.0);
    o.color = color;
    return o;
}

@fragment
fn fs_mesh(in: MeshOut) -> @location(0) vec4<f32> {
    return in.color;
}
