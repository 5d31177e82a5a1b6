//! Frames per second of rendering and encoding a 20-robot run at 1280x720:
//! `cargo bench -p twin-render` (set `TWIN_RENDER_BENCH_FRAMES` to change the length,
//! default 300 = 10 s at 30 fps; `TWIN_RENDER_BENCH_PRESET` for the x264 preset, default
//! veryfast). Prints a table; no assertions.

use std::time::Instant;

use twin_render::{
    CollectFrames, FrameSink, FrameState, Overlays, PixelFormat, RenderOptions, Renderer,
    SceneStatic, VideoEncoder, VideoSettings, View, demo,
};

const W: u32 = 1280;
const H: u32 = 720;
const FPS: f64 = 30.0;

/// Keeps the last frame and hands its buffer back, like a sink that keeps up.
#[derive(Default)]
struct Discard {
    format: PixelFormat,
    spare: Option<Vec<u8>>,
}

impl FrameSink for Discard {
    fn push_frame(&mut self, frame: Vec<u8>) -> twin_render::Result<()> {
        self.spare = Some(std::hint::black_box(frame));
        Ok(())
    }

    fn pixel_format(&self) -> PixelFormat {
        self.format
    }

    fn spare_buffer(&mut self) -> Option<Vec<u8>> {
        self.spare.take()
    }
}

struct Row {
    stage: String,
    frames: u64,
    secs: f64,
    cpu_secs: f64,
}

/// CPU seconds used by this process (all threads, lavapipe's included) and its waited-for
/// children (ffmpeg), from /proc/self/stat; 0 where that is unavailable.
fn cpu_secs() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the command name (which is in parentheses): utime is field 14.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    // rest starts at field 3 (state, not a number, skipped by the parse): utime, stime,
    // cutime, cstime are fields 14..=17, i.e. f[10..14] after dropping "state".
    f.get(10..14).map_or(0.0, |t| t.iter().sum::<f64>() / 100.0)
}

fn settings(preset: &str) -> VideoSettings {
    VideoSettings {
        preset: preset.to_string(),
        ..VideoSettings::h264(W, H, FPS)
    }
}

type BenchResult = Result<(), Box<dyn std::error::Error>>;

fn bench_view(
    name: &str,
    view: View,
    overlays: Overlays,
    log: &[FrameState],
    preset: &str,
    rows: &mut Vec<Row>,
) -> BenchResult {
    let scene = SceneStatic::robotarium();
    let opts = RenderOptions::new(W, H, view).with_overlays(overlays);
    let t = Instant::now();
    let mut r = Renderer::new(&scene, &opts)?;
    let setup_s = t.elapsed().as_secs_f64();
    if rows.is_empty() {
        println!("adapter: {}", r.gpu().describe());
    }
    println!("{name}: renderer set-up {:.0} ms", 1e3 * setup_s);
    for f in log.iter().take(10) {
        r.render(f)?;
    }
    let n = log.len() as u64;
    let mut row = |stage: &str, (secs, cpu_secs): (f64, f64)| {
        rows.push(Row {
            stage: format!("{name}: {stage}"),
            frames: n,
            secs,
            cpu_secs,
        })
    };
    let start = || (Instant::now(), cpu_secs());
    let since = |(t, c): (Instant, f64)| (t.elapsed().as_secs_f64(), cpu_secs() - c);

    let t = start();
    for f in log {
        r.render_to_texture(f)?;
    }
    row("render only (draw + wait)", since(t));

    let t = start();
    for f in log {
        std::hint::black_box(r.render(f)?);
    }
    row("render + RGBA readback, one at a time", since(t));

    for format in [PixelFormat::Rgba8, PixelFormat::Nv12] {
        let mut sink = Discard {
            format,
            ..Discard::default()
        };
        let t = start();
        r.render_sequence(log, &mut sink, &mut |_| {})?;
        row(
            &format!("render + {format:?} readback, pipelined"),
            since(t),
        );
    }

    // Encoding alone: NV12 frames rendered beforehand (60 distinct, cycled).
    let mut mem = CollectFrames {
        format: PixelFormat::Nv12,
        frames: Vec::new(),
    };
    r.render_sequence(log.iter().take(60), &mut mem, &mut |_| {})?;
    let path =
        std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("bench_{name}.mp4"));
    let t = start();
    let mut enc = VideoEncoder::create(&path, settings(preset))?;
    for k in 0..log.len() {
        let mut buf = enc.spare_buffer().unwrap_or_default();
        buf.clear();
        buf.extend_from_slice(&mem.frames[k % mem.frames.len()]);
        enc.push_frame(buf)?;
    }
    enc.finish()?;
    row(&format!("encode only (NV12 -> x264 {preset})"), since(t));

    let t = start();
    let mut enc = VideoEncoder::create(&path, settings(preset))?;
    r.render_sequence(log, &mut enc, &mut |_| {})?;
    let summary = enc.finish()?;
    row("END TO END (render, NV12, encode MP4)", since(t));
    assert_eq!(summary.frames, n);
    Ok(())
}

fn main() -> BenchResult {
    let frames: u32 = std::env::var("TWIN_RENDER_BENCH_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(300);
    let preset = std::env::var("TWIN_RENDER_BENCH_PRESET").unwrap_or_else(|_| "veryfast".into());
    let log = demo::circling_robots(20, frames, 1.0 / FPS);
    let mut rows = Vec::new();
    bench_view(
        "top",
        View::top(),
        Overlays::default(),
        &log,
        &preset,
        &mut rows,
    )?;
    bench_view(
        "camera",
        View::camera(),
        Overlays::none(),
        &log,
        &preset,
        &mut rows,
    )?;
    println!("\n20 robots, {W}x{H}, {frames} frames; real time is {FPS} frames/s\n");
    println!(
        "| {:<48} | {:>8} | {:>8} | {:>10} | {:>12} |",
        "stage", "ms/frame", "frames/s", "x realtime", "CPU ms/frame"
    );
    println!(
        "|{:-<50}|{:->10}|{:->10}|{:->12}|{:->14}|",
        "", "", "", "", ""
    );
    for r in &rows {
        let per_frame = |s: f64| 1e3 * s / r.frames as f64;
        let fps = r.frames as f64 / r.secs;
        println!(
            "| {:<48} | {:>8.2} | {:>8.1} | {:>10.2} | {:>12.2} |",
            r.stage,
            per_frame(r.secs),
            fps,
            fps / FPS,
            per_frame(r.cpu_secs)
        );
    }
    println!(
        "\n{frames} frames a row. CPU ms/frame: this process (all threads, lavapipe's too) plus"
    );
    println!(
        "ffmpeg, summed over cores; on an idle machine frames/s is at most cores * 1000 / that."
    );
    Ok(())
}
