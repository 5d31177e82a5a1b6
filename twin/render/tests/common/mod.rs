//! Shared by the integration tests: test scenes, golden-image comparison and a small
//! independent ArUco decoder.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use twin_render::{
    Charger, Color, FloorImage, FrameImage, FrameState, Obstacle, Pose2, RectM, RobotState,
    SceneStatic, demo,
};

/// The Robotarium plus one of each static thing and a coverage-like floor image.
pub fn busy_scene() -> SceneStatic {
    let mut scene = SceneStatic::robotarium();
    scene.obstacles = vec![
        Obstacle::Polygon {
            vertices_m: vec![
                [0.2, -0.95],
                [0.6, -0.95],
                [0.6, -0.85],
                [0.3, -0.85],
                [0.3, -0.65],
                [0.2, -0.65],
            ],
        },
        Obstacle::Circle {
            centre_m: [1.45, 0.85],
            radius_m: 0.08,
        },
        Obstacle::Segment {
            a_m: [-1.5, 0.0],
            b_m: [-1.4, 0.3],
            thickness_m: 0.02,
        },
    ];
    scene.chargers = vec![
        Charger {
            centre_m: [1.45, -0.85],
            side_m: 0.12,
        },
        Charger {
            centre_m: [1.45, -0.6],
            side_m: 0.12,
        },
    ];
    let (w, h) = (64u32, 40u32);
    let mut rgba = Vec::with_capacity((w * h * 4) as usize);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (
                f64::from(x) / f64::from(w) - 0.3,
                f64::from(y) / f64::from(h) - 0.6,
            );
            let d = (-(fx * fx + fy * fy) * 8.0).exp();
            rgba.extend_from_slice(&[40, 90, 200, (d * 150.0) as u8]);
        }
    }
    scene.floor_image = Some(FloorImage {
        width_px: w,
        height_px: h,
        rgba,
        world_rect: RectM::ROBOTARIUM,
    });
    scene
}

/// Frame 59 of the 20-robot demo, with robot 0 in contact and LEDs on robot 1.
pub fn busy_frame() -> FrameState {
    let mut f = demo::circling_robots(20, 60, 1.0 / 30.0).swap_remove(59);
    let r0 = &mut f.robots[0];
    r0.in_contact = true;
    r0.contact_points_m = vec![r0.pose.world_from_robot([0.055, 0.0])];
    f.robots[1].leds = [Color::rgb(0, 120, 255), Color::rgb(255, 200, 0)];
    f
}

/// Robots with known markers at assorted headings, for decoding.
pub fn marker_frame() -> FrameState {
    let robots = (0..12u32)
        .map(|i| {
            let x = -1.3 + 0.5 * f64::from(i % 6);
            let y = if i < 6 { -0.4 } else { 0.45 };
            let mut r = RobotState::new(i, Pose2::new(x, y, -3.0 + 0.53 * f64::from(i)));
            r.marker_id = Some([0, 7, 13, 23, 31, 42, 47, 48, 49, 11, 3, 36][i as usize]);
            r
        })
        .collect();
    FrameState {
        time_s: 1.0,
        robots,
    }
}

pub fn target_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("twin-render")
}

/// The environment variable that rewrites goldens from the current output.
pub const BLESS_VAR: &str = "TWIN_RENDER_BLESS";

/// Channel difference above which a pixel counts as different.
pub const PIXEL_TOLERANCE: u8 = 24;
/// Fraction of pixels allowed to differ.
pub const MAX_DIFF_FRACTION: f64 = 0.002;

/// Compares `img` with `tests/golden/<name>.png`. On failure writes
/// `<target>/tmp/twin-render/<name>.actual.png` and `.diff.png` and panics with their paths.
pub fn check_golden(name: &str, img: &FrameImage) {
    let golden_path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("{name}.png"));
    if std::env::var_os(BLESS_VAR).is_some() {
        img.save_png(&golden_path).unwrap();
        eprintln!("blessed {}", golden_path.display());
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; run with {BLESS_VAR}=1 to create it",
                golden_path.display()
            )
        })
        .to_rgba8();
    let out = target_dir();
    std::fs::create_dir_all(&out).unwrap();
    let actual_path = out.join(format!("{name}.actual.png"));
    let diff_path = out.join(format!("{name}.diff.png"));
    if golden.dimensions() != (img.width_px, img.height_px) {
        img.save_png(&actual_path).unwrap();
        panic!(
            "{name}: size {:?} vs golden {:?}; actual: {}",
            (img.width_px, img.height_px),
            golden.dimensions(),
            actual_path.display()
        );
    }
    let mut diff = vec![0u8; img.rgba.len()];
    let mut bad = 0usize;
    let mut worst = 0u8;
    for (i, (a, g)) in img
        .rgba
        .chunks_exact(4)
        .zip(golden.as_raw().chunks_exact(4))
        .enumerate()
    {
        let d = (0..4).map(|k| a[k].abs_diff(g[k])).max().unwrap_or(0);
        worst = worst.max(d);
        let px = &mut diff[i * 4..i * 4 + 4];
        if d > PIXEL_TOLERANCE {
            bad += 1;
            px.copy_from_slice(&[255, 0, 255, 255]);
        } else {
            // Faint copy of the golden so differences can be placed.
            let l = ((u32::from(g[0]) + u32::from(g[1]) + u32::from(g[2])) / 12) as u8;
            px.copy_from_slice(&[l, l, l.saturating_add(d * 8), 255]);
        }
    }
    let n = img.rgba.len() / 4;
    let frac = bad as f64 / n as f64;
    if frac > MAX_DIFF_FRACTION {
        img.save_png(&actual_path).unwrap();
        twin_render::frames::write_png(&diff_path, &diff, img.width_px, img.height_px).unwrap();
        panic!(
            "{name}: {bad} of {n} pixels ({:.3} %) differ by more than {PIXEL_TOLERANCE} (allowed {:.3} %, worst {worst}).\n  actual: {}\n  diff:   {}\n  (re-bless with {BLESS_VAR}=1 if the change is intended)",
            100.0 * frac,
            100.0 * MAX_DIFF_FRACTION,
            actual_path.display(),
            diff_path.display()
        );
    }
}

/// DICT_4X4_100 read straight from the data file (independently of the crate's parser).
pub fn dictionary() -> Vec<u16> {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("data/aruco_4x4_100.txt"),
    )
    .unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| u16::from_str_radix(l.split_whitespace().nth(1).unwrap(), 2).unwrap())
        .collect()
}

fn luminance(img: &FrameImage, u: f64, v: f64) -> f64 {
    // Nearest pixel (OpenCV convention: integer coordinates are pixel centres).
    let (x, y) = (u.round(), v.round());
    if x < 0.0 || y < 0.0 {
        return f64::NAN;
    }
    img.pixel(x as u32, y as u32).map_or(f64::NAN, |p| {
        0.299 * f64::from(p[0]) + 0.587 * f64::from(p[1]) + 0.114 * f64::from(p[2])
    })
}

/// What the decoder found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decoded {
    pub id: u32,
    /// Quarter turns (counter-clockwise in the image) between the expected and the found
    /// orientation; 0 means the marker's top edge is where the caller said.
    pub rotation: u32,
}

/// Samples the 6x6 cells of a marker whose cell centres land at `to_pixel(cell_local)`,
/// where `cell_local` = (right, down) in units of the marker side, in [-0.5, 0.5], checks the
/// black border and matches the bits against the dictionary in all four rotations.
pub fn decode(
    img: &FrameImage,
    to_pixel: impl Fn([f64; 2]) -> [f64; 2],
) -> Result<Decoded, String> {
    let mut lum = [[0.0f64; 6]; 6];
    for (r, row) in lum.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            let p = to_pixel([(c as f64 + 0.5) / 6.0 - 0.5, (r as f64 + 0.5) / 6.0 - 0.5]);
            *v = luminance(img, p[0], p[1]);
        }
    }
    let flat: Vec<f64> = lum.iter().flatten().copied().collect();
    if flat.iter().any(|v| v.is_nan()) {
        return Err("marker outside the image".into());
    }
    let (lo, hi) = flat
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    if hi - lo < 60.0 {
        return Err(format!("no contrast: {lo:.0}..{hi:.0}"));
    }
    let t = 0.5 * (lo + hi);
    let white = |r: usize, c: usize| lum[r][c] > t;
    for k in 0..6 {
        if white(0, k) || white(5, k) || white(k, 0) || white(k, 5) {
            return Err(format!("border cell not black: {lum:?}"));
        }
    }
    let mut bits = [[false; 4]; 4];
    for (r, row) in bits.iter_mut().enumerate() {
        for (c, b) in row.iter_mut().enumerate() {
            *b = white(r + 1, c + 1);
        }
    }
    let dict = dictionary();
    for rotation in 0..4 {
        let code = bits
            .iter()
            .flatten()
            .fold(0u16, |acc, &b| (acc << 1) | u16::from(b));
        if let Some(id) = dict.iter().position(|&d| d == code) {
            return Ok(Decoded {
                id: id as u32,
                rotation,
            });
        }
        // Rotate the sampled grid a quarter turn clockwise.
        bits = std::array::from_fn(|r| std::array::from_fn(|c| bits[3 - c][r]));
    }
    Err(format!("bits {bits:?} match no marker"))
}
