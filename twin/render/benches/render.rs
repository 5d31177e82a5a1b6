//! Frames per second of rendering and encoding a 20-robot run at 1280x720:
//! `cargo bench -p twin-render` (set `TWIN_RENDER_BENCH_FRAMES` to change the length,
//! default 300 = 10 s at 30 fps). Prints a table; no assertions.

use std::time::Instant;

use twin_render::{
    CollectFrames, FrameSink, FrameState, Overlays, RenderOptions, Renderer, SceneStatic,
    VideoEncoder, VideoSettings, View, demo,
};

const W: u32 = 1280;
const H: u32 = 720;
const FPS: f64 = 30.0;

/// Keeps the last frame and hands its buffer back, like a sink that keeps up.
#[derive(Default)]
struct Discard {
    spare: Option<Vec<u8>>,
    frames: u64,
}

impl FrameSink for Discard {
    fn push_frame(&mut self, rgba: Vec<u8>) -> twin_render::Result<()> {
        self.frames += 1;
        self.spare = Some(std::hint::black_box(rgba));
        Ok(())
    }
    fn spare_buffer(&mut self) -> Option<Vec<u8>> {
        self.spare.take()
    }
}

struct Row {
    stage: String,
    frames: u64,
    secs: f64,
}

fn bench_view(
    name: &str,
    view: View,
    overlays: Overlays,
    log: &[FrameState],
    rows: &mut Vec<Row>,
) -> Result<(), Box<dyn std::error::Error>> {
    let scene = SceneStatic::robotarium();
    let opts = RenderOptions::new(W, H, view).with_overlays(overlays);
    let mut r = Renderer::new(&scene, &opts)?;
    if rows.is_empty() {
        println!("adapter: {}", r.gpu().describe());
    }
    for f in log.iter().take(10) {
        r.render(f)?;
    }
    let n = log.len() as u64;
    let mut row = |stage: &str, secs: f64| {
        rows.push(Row {
            stage: format!("{name}: {stage}"),
            frames: n,
            secs,
        })
    };

    let t = Instant::now();
    for f in log {
        r.render_to_texture(f)?;
    }
    row("render only (draw + wait)", t.elapsed().as_secs_f64());

    let t = Instant::now();
    for f in log {
        std::hint::black_box(r.render(f)?);
    }
    row(
        "render + readback, one at a time",
        t.elapsed().as_secs_f64(),
    );

    let t = Instant::now();
    r.render_sequence(log, &mut Discard::default(), &mut |_| {})?;
    row("render + readback, pipelined", t.elapsed().as_secs_f64());

    // Encoding alone: the same frames, rendered beforehand (at most 60 distinct, cycled).
    let mut mem = CollectFrames::default();
    r.render_sequence(log.iter().take(60), &mut mem, &mut |_| {})?;

    let path =
        std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("bench_{name}.mp4"));
    let t = Instant::now();
    let mut enc = VideoEncoder::create(&path, VideoSettings::h264(W, H, FPS))?;
    for k in 0..log.len() {
        let mut buf = enc.spare_buffer().unwrap_or_default();
        buf.clear();
        buf.extend_from_slice(&mem.frames[k % mem.frames.len()]);
        enc.push_frame(buf)?;
    }
    enc.finish()?;
    row(
        "encode only (ffmpeg libx264 veryfast)",
        t.elapsed().as_secs_f64(),
    );

    let t = Instant::now();
    let mut enc = VideoEncoder::create(&path, VideoSettings::h264(W, H, FPS))?;
    r.render_sequence(log, &mut enc, &mut |_| {})?;
    let summary = enc.finish()?;
    row(
        "end to end (render, readback, encode)",
        t.elapsed().as_secs_f64(),
    );
    assert_eq!(summary.frames, n);
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: u32 = std::env::var("TWIN_RENDER_BENCH_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let log = demo::circling_robots(20, frames, 1.0 / FPS);
    let mut rows = Vec::new();
    bench_view("top", View::top(), Overlays::default(), &log, &mut rows)?;
    bench_view("camera", View::camera(), Overlays::none(), &log, &mut rows)?;
    println!("\n20 robots, {W}x{H}, {frames} frames; real time is {FPS} frames/s\n");
    println!(
        "| {:<52} | {:>7} | {:>8} | {:>8} | {:>10} |",
        "stage", "frames", "ms/frame", "frames/s", "x realtime"
    );
    println!(
        "|{:-<54}|{:->9}|{:->10}|{:->10}|{:->12}|",
        "", "", "", "", ""
    );
    for r in &rows {
        let fps = r.frames as f64 / r.secs;
        println!(
            "| {:<52} | {:>7} | {:>8.2} | {:>8.1} | {:>10.2} |",
            r.stage,
            r.frames,
            1e3 * r.secs / r.frames as f64,
            fps,
            fps / FPS
        );
    }
    Ok(())
}
