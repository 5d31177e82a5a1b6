// Lens distortion for the camera view's static background: each output pixel looks up
// where its ray lands in the undistorted (pinhole) image and filters it there.

struct WarpUniform {
    // Half an output pixel in intermediate texture coordinates, x and y.
    tap: vec2<f32>,
    _pad: vec2<f32>,
    background: vec4<f32>,
};

@group(0) @binding(0) var<uniform> warp: WarpUniform;
@group(0) @binding(1) var lut: texture_2d<f32>;
@group(0) @binding(2) var pinhole: texture_2d<f32>;
@group(0) @binding(3) var samp: sampler;

@vertex
fn vs_full(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    var p = array<vec2<f32>, 3>(vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
    return vec4(p[vi], 0.0, 1.0);
}

@fragment
fn fs_warp(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let uv = textureLoad(lut, vec2<i32>(floor(pos.xy)), 0).xy;
    if (uv.x < 0.0 || uv.y < 0.0 || uv.x > 1.0 || uv.y > 1.0) {
        return warp.background;
    }
    // Four bilinear taps a quarter pixel around the centre: a smooth one-pixel filter over
    // the 2x supersampled pinhole image (this runs once per renderer, for the background).
    let t = 0.5 * warp.tap;
    var c = textureSampleLevel(pinhole, samp, uv + vec2(-t.x, -t.y), 0.0);
    c += textureSampleLevel(pinhole, samp, uv + vec2(t.x, -t.y), 0.0);
    c += textureSampleLevel(pinhole, samp, uv + vec2(-t.x, t.y), 0.0);
    c += textureSampleLevel(pinhole, samp, uv + vec2(t.x, t.y), 0.0);
    return vec4(c.rgb * 0.25, 1.0);
}
