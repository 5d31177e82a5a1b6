// sRGB RGBA frame -> NV12 (BT.709, limited range) for the video encoder: a Y plane at full
// resolution and an interleaved CbCr plane at half resolution (2x2 averages of the
// gamma-encoded colour).

@group(0) @binding(0) var src: texture_2d<f32>;

@vertex
fn vs_full(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    var p = array<vec2<f32>, 3>(vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
    return vec4(p[vi], 0.0, 1.0);
}

// The `_raw` entry points read a unorm view of the sRGB output: the encoded bytes as they
// are. The others read the sRGB view (decoded to linear) and encode again (GL, which has
// no view formats; slower on a software rasterizer).
fn encoded(ij: vec2<i32>) -> vec3<f32> {
    let c = clamp(textureLoad(src, ij, 0).rgb, vec3(0.0), vec3(1.0));
    return select(1.055 * pow(c, vec3(1.0 / 2.4)) - vec3(0.055), 12.92 * c, c <= vec3(0.0031308));
}

fn raw(ij: vec2<i32>) -> vec3<f32> {
    return textureLoad(src, ij, 0).rgb;
}

fn luma(c: vec3<f32>) -> vec4<f32> {
    return vec4((16.0 + 219.0 * dot(c, vec3(0.2126, 0.7152, 0.0722))) / 255.0, 0.0, 0.0, 1.0);
}

fn chroma(c: vec3<f32>) -> vec4<f32> {
    let cb = (128.0 + 224.0 * dot(c, vec3(-0.114572, -0.385428, 0.5))) / 255.0;
    let cr = (128.0 + 224.0 * dot(c, vec3(0.5, -0.454153, -0.045847))) / 255.0;
    return vec4(cb, cr, 0.0, 1.0);
}

@fragment
fn fs_y_raw(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return luma(raw(vec2<i32>(floor(pos.xy))));
}

@fragment
fn fs_uv_raw(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let ij = vec2<i32>(floor(pos.xy)) * 2;
    return chroma(0.25 * (raw(ij) + raw(ij + vec2(1, 0)) + raw(ij + vec2(0, 1)) + raw(ij + vec2(1, 1))));
}

@fragment
fn fs_y(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    return luma(encoded(vec2<i32>(floor(pos.xy))));
}

@fragment
fn fs_uv(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let ij = vec2<i32>(floor(pos.xy)) * 2;
    return chroma(0.25 * (encoded(ij) + encoded(ij + vec2(1, 0)) + encoded(ij + vec2(0, 1)) + encoded(ij + vec2(1, 1))));
}

// Packed variants (width a multiple of 4): each fragment of an RGBA8 target W/4 wide writes
// four consecutive bytes of a plane, so the texture's bytes are the plane's bytes and a
// quarter as many fragments run.
@fragment
fn fs_y_packed(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let ij = vec2<i32>(floor(pos.xy)) * vec2(4, 1);
    return vec4(
        luma(raw(ij)).x,
        luma(raw(ij + vec2(1, 0))).x,
        luma(raw(ij + vec2(2, 0))).x,
        luma(raw(ij + vec2(3, 0))).x,
    );
}

fn block(ij: vec2<i32>) -> vec2<f32> {
    return chroma(0.25 * (raw(ij) + raw(ij + vec2(1, 0)) + raw(ij + vec2(0, 1)) + raw(ij + vec2(1, 1)))).xy;
}

@fragment
fn fs_uv_packed(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    // Two chroma samples (Cb, Cr, Cb, Cr) from two 2x2 blocks side by side.
    let ij = vec2<i32>(floor(pos.xy)) * vec2(4, 2);
    return vec4(block(ij), block(ij + vec2(2, 0)));
}
