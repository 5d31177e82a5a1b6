//! Renders synthetic logs to MP4 and checks the files with ffprobe: codec, size, frame
//! count (the log's steps at the chosen fps) and duration; and the PNG frame output.

use std::process::Command;

use twin_render::{
    CollectFrames, Overlays, PixelFormat, PngSequence, RenderError, RenderOptions, Renderer,
    SceneStatic, VideoEncoder, VideoSettings, View, demo, timing,
};

fn ffprobe(path: &std::path::Path) -> serde_like::Probe {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args(["-show_entries", "stream=codec_name,width,height,pix_fmt,nb_read_frames,avg_frame_rate:format=duration,format_name"])
        .args(["-of", "default=noprint_wrappers=1"])
        .arg(path)
        .output()
        .expect("ffprobe runs (apt-get install ffmpeg)");
    assert!(
        out.status.success(),
        "ffprobe failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_like::Probe::parse(&String::from_utf8_lossy(&out.stdout))
}

/// `key=value` lines into a struct, without a JSON dependency.
mod serde_like {
    #[derive(Debug)]
    pub struct Probe {
        pub fields: std::collections::BTreeMap<String, String>,
    }
    impl Probe {
        pub fn parse(s: &str) -> Probe {
            Probe {
                fields: s
                    .lines()
                    .filter_map(|l| l.split_once('='))
                    .map(|(k, v)| (k.to_string(), v.to_string()))
                    .collect(),
            }
        }
        pub fn get(&self, k: &str) -> &str {
            self.fields.get(k).map_or("", String::as_str)
        }
        pub fn num(&self, k: &str) -> f64 {
            self.get(k).parse().unwrap_or(f64::NAN)
        }
    }
}

fn out_dir() -> std::path::PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("twin-render");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 30 Hz log of `steps` steps rendered at `fps` through the frame schedule.
fn render_log(steps: u32, fps: f64, name: &str) -> (std::path::PathBuf, u64) {
    let step_s = 1.0 / 30.0;
    let log = demo::circling_robots(20, steps, step_s);
    let times: Vec<f64> = log.iter().map(|f| f.time_s).collect();
    let schedule = timing::frame_schedule(&times, step_s, fps);
    let (w, h) = (320, 180);
    let opts = RenderOptions::new(w, h, View::top());
    let mut r = Renderer::new(&SceneStatic::robotarium(), &opts).unwrap();
    let path = out_dir().join(name);
    let mut enc = VideoEncoder::create(&path, VideoSettings::h264(w, h, fps)).unwrap();
    let mut last = 0;
    let stats = r
        .render_sequence(schedule.iter().map(|&i| &log[i]), &mut enc, &mut |done| {
            assert_eq!(done, last + 1);
            last = done;
        })
        .unwrap();
    let summary = enc.finish().unwrap();
    assert_eq!(summary.frames, stats.frames);
    assert_eq!(stats.frames, schedule.len() as u64);
    (path, stats.frames)
}

#[test]
fn mp4_has_the_logs_steps_at_30_fps() {
    let steps = 75;
    let (path, frames) = render_log(steps, 30.0, "steps75_30fps.mp4");
    assert_eq!(frames, u64::from(steps));
    let p = ffprobe(&path);
    assert_eq!(p.get("codec_name"), "h264", "{p:?}");
    assert_eq!(p.get("pix_fmt"), "yuv420p");
    assert!(p.get("format_name").contains("mp4"), "{p:?}");
    assert_eq!((p.num("width"), p.num("height")), (320.0, 180.0));
    assert_eq!(p.num("nb_read_frames"), f64::from(steps));
    assert_eq!(p.get("avg_frame_rate"), "30/1");
    assert!(
        (p.num("duration") - f64::from(steps) / 30.0).abs() < 0.05,
        "{p:?}"
    );
}

#[test]
fn mp4_at_15_fps_has_half_the_frames_and_the_same_duration() {
    let steps = 60;
    let (path, frames) = render_log(steps, 15.0, "steps60_15fps.mp4");
    assert_eq!(frames, 30);
    let p = ffprobe(&path);
    assert_eq!(p.get("codec_name"), "h264");
    assert_eq!(p.num("nb_read_frames"), 30.0);
    assert!((p.num("duration") - 2.0).abs() < 0.1, "{p:?}");
}

#[test]
fn png_frames_and_memory_frames_agree() {
    let log = demo::circling_robots(5, 4, 1.0 / 30.0);
    let opts = RenderOptions::new(160, 96, View::camera()).with_overlays(Overlays::all());
    let mut r = Renderer::new(&SceneStatic::robotarium(), &opts).unwrap();
    let dir = out_dir().join("png_frames");
    let _ = std::fs::remove_dir_all(&dir);
    let mut pngs = PngSequence::create(&dir, 160, 96).unwrap();
    r.render_sequence(&log, &mut pngs, &mut |_| {}).unwrap();
    assert_eq!(pngs.finish().unwrap(), 4);
    let mut mem = CollectFrames::default();
    r.render_sequence(&log, &mut mem, &mut |_| {}).unwrap();
    for (k, frame) in mem.frames.iter().enumerate() {
        let png = image::open(dir.join(format!("frame_{k:06}.png")))
            .unwrap()
            .to_rgba8();
        assert!(png.as_raw() == frame, "PNG frame {k} differs");
        // Pipelined frames equal one-at-a-time frames.
        assert!(
            &r.render(&log[k]).unwrap().rgba == frame,
            "pipelined frame {k} differs"
        );
    }
}

#[test]
fn encoder_errors_are_typed() {
    let missing = VideoSettings {
        ffmpeg: "/nonexistent/ffmpeg".into(),
        ..VideoSettings::h264(64, 64, 30.0)
    };
    let path = out_dir().join("never.mp4");
    assert!(matches!(
        VideoEncoder::create(&path, missing),
        Err(RenderError::FfmpegMissing { .. })
    ));
    assert!(matches!(
        VideoEncoder::create(&path, VideoSettings::h264(63, 64, 30.0)),
        Err(RenderError::InvalidOption { .. })
    ));
    assert!(matches!(
        VideoEncoder::create(&path, VideoSettings::h264(64, 64, 0.0)),
        Err(RenderError::InvalidOption { field: "fps", .. })
    ));
    let mut enc = VideoEncoder::create(&path, VideoSettings::h264(64, 64, 30.0)).unwrap();
    use twin_render::FrameSink;
    assert!(matches!(
        enc.push_frame(vec![0; 10]),
        Err(RenderError::FrameSize { .. })
    ));
    // An unwritable output: ffmpeg fails and finish says so.
    let bad = VideoEncoder::create(
        "/nonexistent/dir/x.mp4".as_ref(),
        VideoSettings::h264(64, 64, 30.0),
    )
    .unwrap();
    let err = bad.finish().unwrap_err();
    assert!(matches!(err, RenderError::Encode { .. }), "{err}");
    // Dropped unfinished: ffmpeg is stopped, nothing hangs.
    let mut abandoned = VideoEncoder::create(
        &out_dir().join("abandoned.mp4"),
        VideoSettings::h264(64, 64, 30.0),
    )
    .unwrap();
    abandoned.push_frame(vec![0; 64 * 64 * 3 / 2]).unwrap();
    drop(abandoned);
    drop(enc.finish());
}

/// BT.709 limited range from 8-bit sRGB, the reference for the GPU's NV12.
fn nv12_reference(rgba: &[u8], w: usize, h: usize) -> Vec<u8> {
    let px = |x: usize, y: usize| {
        let i = (y * w + x) * 4;
        [0, 1, 2].map(|k| f64::from(rgba[i + k]) / 255.0)
    };
    let mut out = Vec::with_capacity(w * h * 3 / 2);
    for y in 0..h {
        for x in 0..w {
            let [r, g, b] = px(x, y);
            out.push((16.0 + 219.0 * (0.2126 * r + 0.7152 * g + 0.0722 * b)).round() as u8);
        }
    }
    for y in (0..h).step_by(2) {
        for x in (0..w).step_by(2) {
            let mut c = [0.0; 3];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let p = px(x + dx, y + dy);
                (0..3).for_each(|k| c[k] += 0.25 * p[k]);
            }
            let [r, g, b] = c;
            out.push((128.0 + 224.0 * (-0.114572 * r - 0.385428 * g + 0.5 * b)).round() as u8);
            out.push((128.0 + 224.0 * (0.5 * r - 0.454153 * g - 0.045847 * b)).round() as u8);
        }
    }
    out
}

#[test]
fn gpu_nv12_matches_the_bt709_formula() {
    let log = demo::circling_robots(20, 3, 1.0 / 30.0);
    // 320 wide takes the packed path (RGBA8 targets a quarter wide), 322 the planar one.
    for (w, h) in [(320u32, 180u32), (322, 180)] {
        let mut r = Renderer::new(
            &SceneStatic::robotarium(),
            &RenderOptions::new(w, h, View::top()),
        )
        .unwrap();
        let rgba = r.render(&log[2]).unwrap().rgba;
        let nv12 = r.render_as(&log[2], PixelFormat::Nv12).unwrap();
        let want = nv12_reference(&rgba, w as usize, h as usize);
        assert_eq!(nv12.len(), want.len());
        let worst = nv12
            .iter()
            .zip(&want)
            .map(|(a, b)| a.abs_diff(*b))
            .max()
            .unwrap();
        assert!(
            worst <= 2,
            "{w}x{h}: NV12 differs from the BT.709 reference by up to {worst}"
        );
    }
    // Odd sizes cannot be NV12.
    let mut odd = Renderer::new(
        &SceneStatic::robotarium(),
        &RenderOptions::new(321, 180, View::top()),
    )
    .unwrap();
    assert!(matches!(
        odd.render_as(&log[0], PixelFormat::Nv12),
        Err(RenderError::InvalidOption { .. })
    ));
}

/// Decodes frame `k` of a video to RGB24 with ffmpeg.
fn decode_frame(path: &std::path::Path, k: u32) -> Vec<u8> {
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(path)
        .args([
            "-vf",
            &format!("select=eq(n\\,{k}),scale=in_color_matrix=bt709:in_range=tv"),
        ])
        .args([
            "-frames:v",
            "1",
            "-f",
            "rawvideo",
            "-pix_fmt",
            "rgb24",
            "pipe:1",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// The arena covered by saturated colour bars, so a wrong YUV matrix shows: decoded as
/// BT.709 (right) the mean channel error is about 4.7 here, as BT.601 about 6.9.
fn colour_bars() -> SceneStatic {
    let mut scene = SceneStatic::robotarium();
    let bars: [[u8; 4]; 8] = [
        [255, 255, 255, 255],
        [255, 255, 0, 255],
        [0, 255, 255, 255],
        [0, 255, 0, 255],
        [255, 0, 255, 255],
        [255, 0, 0, 255],
        [0, 0, 255, 255],
        [0, 0, 0, 255],
    ];
    scene.floor_image = Some(twin_render::FloorImage {
        width_px: 8,
        height_px: 1,
        rgba: bars.concat(),
        world_rect: twin_render::RectM::ROBOTARIUM,
    });
    scene
}

#[test]
fn decoded_video_looks_like_the_rendered_frames() {
    let log = demo::circling_robots(20, 10, 1.0 / 30.0);
    let (w, h) = (320u32, 180u32);
    let mut r = Renderer::new(&colour_bars(), &RenderOptions::new(w, h, View::top())).unwrap();
    for input in [PixelFormat::Nv12, PixelFormat::Rgba8] {
        let path = out_dir().join(format!("colour_{input:?}.mp4"));
        let settings = VideoSettings {
            crf: 12,
            input,
            ..VideoSettings::h264(w, h, 30.0)
        };
        let mut enc = VideoEncoder::create(&path, settings).unwrap();
        r.render_sequence(&log, &mut enc, &mut |_| {}).unwrap();
        enc.finish().unwrap();
        for k in [0u32, 9] {
            let rendered = r.render(&log[k as usize]).unwrap().rgba;
            let decoded = decode_frame(&path, k);
            assert_eq!(decoded.len(), (w * h * 3) as usize);
            let sum: u64 = rendered
                .chunks_exact(4)
                .zip(decoded.chunks_exact(3))
                .map(|(a, b)| (0..3).map(|c| u64::from(a[c].abs_diff(b[c]))).sum::<u64>())
                .sum();
            let mean = sum as f64 / f64::from(w * h * 3);
            assert!(
                mean < 6.0,
                "{input:?} frame {k}: mean channel error {mean:.2}"
            );
        }
    }
}
