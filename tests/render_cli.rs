//! `twin render` and `twin run --video` end to end: a short run of the demo
//! scene is rendered from its MCAP log; `ffprobe` (an independent reader)
//! checks the MP4's codec, size and frame count; PNG frames are decoded by
//! `ffmpeg` and must show every robot in its own colour where the run had it
//! (its scene pose in the first frame, its final pose in the last one);
//! non-logs, odd sizes and `--video --no-log` fail with clear messages; a
//! log cut short renders up to its last complete chunk.
//!
//! Rendering runs on whatever adapter wgpu finds (Mesa lavapipe on CI), so
//! the sizes are small.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use twin_render::{Color, RectM, TopView};
use twin_tests::{Rgb, png_size, root, scratch, twin, twin_ok};

/// The log's step (the demo's default `dt_s`).
const DT_S: f64 = 1.0 / 30.0;

/// `scenes/demo.toml` cut to `seconds`, written into `dir`.
fn short_scene(dir: &Path, seconds: f64) -> PathBuf {
    let text = std::fs::read_to_string(root().join("scenes/demo.toml")).unwrap();
    assert!(text.contains("duration_s = 40.0"), "the demo scene changed");
    let text = text.replace("duration_s = 40.0", &format!("duration_s = {seconds:?}"));
    let path = dir.join("short.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs the short demo into `dir/run`; returns that folder.
fn short_run(dir: &Path, seconds: f64) -> PathBuf {
    let scene = short_scene(dir, seconds);
    let out = dir.join("run");
    let _ = twin_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(out.join("run.mcap").exists());
    out
}

fn summary(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The video frames a log of `steps` steps of `DT_S` gives at `fps`.
fn expected_frames(steps: u64, fps: f64) -> u64 {
    (steps as f64 * DT_S * fps).round() as u64
}

fn run_cmd(cmd: &mut Command) -> (bool, String, String) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e} (scripts/deps.sh installs ffmpeg)"));
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// What ffprobe says about the first video stream, frames counted by decoding.
struct Probe {
    codec: String,
    width: u64,
    height: u64,
    frames: u64,
    pix_fmt: String,
}

fn probe(video: &Path) -> Probe {
    let (ok, stdout, stderr) = run_cmd(
        Command::new("ffprobe")
            .args(["-v", "error", "-select_streams", "v:0", "-count_frames"])
            .args([
                "-show_entries",
                "stream=codec_name,width,height,nb_read_frames,pix_fmt",
            ])
            .args(["-of", "json"])
            .arg(video),
    );
    assert!(ok, "ffprobe rejects {}:\n{stderr}", video.display());
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let s = &v["streams"][0];
    Probe {
        codec: s["codec_name"].as_str().unwrap_or("").to_string(),
        width: s["width"].as_u64().unwrap_or(0),
        height: s["height"].as_u64().unwrap_or(0),
        frames: s["nb_read_frames"]
            .as_str()
            .and_then(|n| n.parse().ok())
            .unwrap_or(0),
        pix_fmt: s["pix_fmt"].as_str().unwrap_or("").to_string(),
    }
}

fn rgb(c: Color) -> [u8; 3] {
    [c.r, c.g, c.b]
}

/// The top view `twin render` draws of the demo's arena: the arena plus 8 cm.
fn top_view() -> TopView {
    TopView {
        fit_m: RectM::ROBOTARIUM.grown(0.08),
    }
}

/// The demo's robots: (id, scene pose) from the scene file.
fn scene_poses() -> Vec<(u32, [f64; 2])> {
    let text = std::fs::read_to_string(root().join("scenes/demo.toml")).unwrap();
    let mut out = Vec::new();
    let mut id = None;
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("id = ") {
            id = v.trim().parse().ok();
        }
        if let (Some(i), Some(v)) = (id, line.strip_prefix("pose = [")) {
            let xs: Vec<f64> = v
                .trim_end_matches(']')
                .split(',')
                .map(|s| s.trim().parse().unwrap())
                .collect();
            out.push((i, [xs[0], xs[1]]));
            id = None;
        }
    }
    assert_eq!(out.len(), 8, "the demo has eight robots");
    out
}

#[test]
fn render_writes_h264_of_the_asked_size_and_length() {
    let dir = scratch("render-mp4");
    let out = short_run(&dir, 3.0);
    let steps = summary(&out)["steps"].as_u64().unwrap();
    let log = out.join("run.mcap");
    for (fps, view, (w, h)) in [
        (30.0, "top", (320, 200)),
        (12.0, "top", (320, 200)),
        (10.0, "camera", (320, 180)),
    ] {
        let video = dir.join(format!("{view}-{fps}.mp4"));
        let stdout = twin_ok(&[
            "render",
            log.to_str().unwrap(),
            "-o",
            video.to_str().unwrap(),
            "--width",
            &w.to_string(),
            "--height",
            &h.to_string(),
            "--fps",
            &fps.to_string(),
            "--view",
            view,
        ]);
        let want = expected_frames(steps, fps);
        assert!(want.abs_diff((3.0 * fps) as u64) <= 1);
        assert!(
            stdout.contains(&format!("rendered {want} frames from {steps} steps")),
            "{stdout}"
        );
        assert!(stdout.contains(video.to_str().unwrap()), "{stdout}");
        assert!(!stdout.contains("cut short"), "{stdout}");
        let p = probe(&video);
        assert_eq!(p.codec, "h264", "{}", video.display());
        assert_eq!((p.width, p.height), (w, h));
        assert_eq!(p.pix_fmt, "yuv420p");
        assert!(
            p.frames.abs_diff(want) <= 1,
            "{} has {} frames, expected {want} ({fps} fps, {steps} steps)",
            video.display(),
            p.frames
        );
    }
}

#[test]
fn png_frames_show_the_robots_where_the_run_had_them() {
    let dir = scratch("render-png");
    let out = short_run(&dir, 1.0);
    let s = summary(&out);
    let steps = s["steps"].as_u64().unwrap();
    let pngs = dir.join("frames");
    let (w, h) = (640u32, 400u32);
    let stdout = twin_ok(&[
        "render",
        out.join("run.mcap").to_str().unwrap(),
        "--png",
        pngs.to_str().unwrap(),
        "--width",
        &w.to_string(),
        "--height",
        &h.to_string(),
    ]);
    let n = expected_frames(steps, 30.0);
    assert!(n.abs_diff(30) <= 1);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&pngs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len() as u64, n, "{stdout}");
    for (k, f) in files.iter().enumerate() {
        assert_eq!(
            f.file_name().unwrap().to_str().unwrap(),
            format!("frame_{k:06}.png")
        );
        assert_eq!(png_size(f), (w, h), "{}", f.display());
    }
    assert!(stdout.contains(&format!("{n} PNGs")), "{stdout}");
    // No video unless asked for.
    assert!(!out.join("run.mp4").exists());

    let view = top_view();
    let px = |p: [f64; 2]| view.world_to_pixel(p, w, h);
    let ppm = view.pixels_per_m(w, h);
    let radius_px = 0.055 * ppm;
    let first = Rgb::load(&files[0]);
    let last = Rgb::load(files.last().unwrap());
    let finals: Vec<(u32, [f64; 2])> = s["robots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let p = &r["final_pose"];
            (
                r["id"].as_u64().unwrap() as u32,
                [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()],
            )
        })
        .collect();
    for ((id, start), (final_id, end)) in scene_poses().into_iter().zip(finals) {
        assert_eq!(id, final_id);
        let colour = Color::palette(id);
        // The body in its colour where the robot started (the initial-pose
        // noise is millimetres) ...
        let at_start = first.count_near(px(start), radius_px, rgb(colour), 12);
        assert!(
            at_start >= 20,
            "robot {id}: {at_start} pixels of its colour {colour:?} at its start {start:?} in frame 0"
        );
        // ... and where it ended (the last frame is one step before the end).
        let at_end = last.count_near(px(end), radius_px, rgb(colour), 12);
        assert!(
            at_end >= 20,
            "robot {id}: {at_end} pixels of its colour at its final pose {end:?} in the last frame"
        );
        // It drove: the picture around its start changed.
        let moved_m = (end[0] - start[0]).hypot(end[1] - start[1]);
        assert!(moved_m > 0.03, "robot {id} moved only {moved_m} m");
        assert!(last.changed_near(&first, px(start), radius_px) >= 20);
        // No robot colour where no robot is: the arena centre in frame 0.
        assert_eq!(
            first.count_near(px([0.0, 0.0]), 2.0 * radius_px, rgb(colour), 12),
            0
        );
    }
}

#[test]
fn bad_inputs_fail_clearly() {
    let dir = scratch("render-bad");
    let video = dir.join("x.mp4");
    let video = video.to_str().unwrap();

    // Not MCAP at all.
    let o = twin(&["render", "Cargo.toml", "-o", video]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("Cargo.toml") && err.contains("not an MCAP file"),
        "{err}"
    );
    assert!(!Path::new(video).exists());

    // No such file.
    let o = twin(&["render", "no/such/run.mcap", "-o", video]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("cannot read") && err.contains("no/such/run.mcap"),
        "{err}"
    );

    // An odd size for H.264, a bad fps: refused before anything renders.
    let out = short_run(&dir, 1.0);
    let log = out.join("run.mcap");
    let o = twin(&[
        "render",
        log.to_str().unwrap(),
        "-o",
        video,
        "--width",
        "321",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("even"), "{err}");
    let o = twin(&["render", log.to_str().unwrap(), "-o", video, "--fps", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--fps"));
    assert!(!Path::new(video).exists());

    // --video needs the log.
    let scene = short_scene(&dir, 1.0);
    let o = twin(&[
        "run",
        scene.to_str().unwrap(),
        "--no-log",
        "--video",
        video,
        "--out",
        dir.join("nolog").to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--no-log") && err.contains("--video"), "{err}");
    assert!(!Path::new(video).exists());
}

#[test]
fn a_log_cut_short_renders_up_to_its_last_chunk() {
    let dir = scratch("render-cut");
    let out = short_run(&dir, 3.0);
    let bytes = std::fs::read(out.join("run.mcap")).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 7 / 10]).unwrap();
    let video = dir.join("cut.mp4");
    let stdout = twin_ok(&[
        "render",
        cut.to_str().unwrap(),
        "-o",
        video.to_str().unwrap(),
        "--width",
        "320",
        "--height",
        "200",
    ]);
    assert!(stdout.contains("cut short"), "{stdout}");
    let p = probe(&video);
    assert_eq!(p.codec, "h264");
    // The chunks are a simulated second each: at least one, not all three.
    assert!(p.frames >= 30 && p.frames < 90, "{} frames", p.frames);
}

#[test]
fn run_with_video_renders_its_log() {
    let dir = scratch("run-video");
    let scene = short_scene(&dir, 1.0);
    let out = dir.join("run");
    let video = dir.join("video/run.mp4");
    let stdout = twin_ok(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--video",
        video.to_str().unwrap(),
    ]);
    assert!(stdout.contains("rendered 30 frames"), "{stdout}");
    assert!(stdout.contains(video.to_str().unwrap()), "{stdout}");
    let p = probe(&video);
    assert_eq!(p.codec, "h264");
    assert_eq!((p.width, p.height), (1280, 720));
    assert!(p.frames.abs_diff(30) <= 1, "{} frames", p.frames);
}
