//! The GPU's drawing vocabulary: one instanced quad per shape, its signed distance
//! evaluated in the fragment shader for analytic antialiasing (see `shaders/shapes.wgsl`),
//! plus plain triangles for polygon fills.

use bytemuck::{Pod, Zeroable};

use crate::scene::Color;

/// Shape kinds; must match the `K_*` constants in `shaders/shapes.wgsl`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Kind {
    Disc = 0,
    Ring = 1,
    Box = 2,
    Capsule = 3,
    Triangle = 4,
    Marker = 5,
    Glyph = 6,
    Image = 7,
    Glow = 8,
}

impl Kind {
    /// Every kind, in discriminant order.
    pub const ALL: [Kind; 9] = [
        Kind::Disc,
        Kind::Ring,
        Kind::Box,
        Kind::Capsule,
        Kind::Triangle,
        Kind::Marker,
        Kind::Glyph,
        Kind::Image,
        Kind::Glow,
    ];

    /// The kind's fragment entry point in `shaders/shapes.wgsl`.
    #[must_use]
    pub fn fragment_entry(self) -> &'static str {
        match self {
            Kind::Disc => "fs_disc",
            Kind::Ring => "fs_ring",
            Kind::Box => "fs_box",
            Kind::Capsule => "fs_capsule",
            Kind::Triangle => "fs_triangle",
            Kind::Marker => "fs_marker",
            Kind::Glyph => "fs_glyph",
            Kind::Image => "fs_image",
            Kind::Glow => "fs_glow",
        }
    }
}

/// Maximal runs of consecutive shapes of one kind, as (kind index, instance range): each
/// run is one draw with that kind's pipeline, so painter's order is kept exactly.
pub fn kind_runs(shapes: &[Shape]) -> Vec<(usize, std::ops::Range<u32>)> {
    let mut runs: Vec<(usize, std::ops::Range<u32>)> = Vec::new();
    for (i, s) in shapes.iter().enumerate() {
        let k = (s.kind & 0xff) as usize;
        let i = i as u32;
        match runs.last_mut() {
            Some((last, r)) if *last == k => r.end = i + 1,
            _ => runs.push((k, i..i + 1)),
        }
    }
    runs
}

/// One shape instance (64 bytes). Local frame: `axis` is the unit local x direction in the
/// layer's frame (world metres, or pixels in the screen layer), local y is `axis` turned
/// by +90 degrees.
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct Shape {
    pub centre: [f32; 2],
    pub axis: [f32; 2],
    pub half: [f32; 2],
    pub z: f32,
    /// Kind in the low 8 bits, marker code in the high 16.
    pub kind: u32,
    /// Linear RGB, straight alpha.
    pub color: [f32; 4],
    pub params: [f32; 4],
}

/// A polygon-fill vertex (32 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
pub struct MeshVertex {
    pub pos: [f32; 3],
    pub _pad: f32,
    pub color: [f32; 4],
}

fn f2(p: [f64; 2]) -> [f32; 2] {
    [p[0] as f32, p[1] as f32]
}

/// A list of shapes for one layer, built in drawing order (later ones on top).
#[derive(Debug, Default, Clone)]
pub struct ShapeList {
    pub shapes: Vec<Shape>,
    /// Height (z, metres) given to shapes pushed from now on.
    pub z_m: f64,
}

impl ShapeList {
    pub fn clear(&mut self) {
        self.shapes.clear();
        self.z_m = 0.0;
    }

    fn push(
        &mut self,
        kind: Kind,
        centre: [f64; 2],
        angle_rad: f64,
        half: [f64; 2],
        color: Color,
        params: [f32; 4],
    ) {
        let (s, c) = angle_rad.sin_cos();
        self.shapes.push(Shape {
            centre: f2(centre),
            axis: [c as f32, s as f32],
            half: f2(half),
            z: self.z_m as f32,
            kind: kind as u32,
            color: color.to_linear(),
            params,
        });
    }

    pub fn disc(&mut self, centre: [f64; 2], radius: f64, color: Color) {
        self.push(Kind::Disc, centre, 0.0, [radius, radius], color, [0.0; 4]);
    }

    /// A circle line of `thickness` centred on `radius`; `dashes > 0` dashes it,
    /// `feather > 0` softens its edges over that width (a glow).
    pub fn ring(
        &mut self,
        centre: [f64; 2],
        radius: f64,
        thickness: f64,
        color: Color,
        dashes: u32,
        feather: f64,
    ) {
        let outer = radius + 0.5 * thickness + feather;
        let p = [
            radius as f32,
            thickness as f32,
            dashes as f32,
            feather as f32,
        ];
        self.push(Kind::Ring, centre, 0.0, [outer, outer], color, p);
    }

    /// A rectangle of half sizes `half` turned by `angle_rad`, corners rounded by `corner`.
    pub fn rect(
        &mut self,
        centre: [f64; 2],
        angle_rad: f64,
        half: [f64; 2],
        corner: f64,
        color: Color,
    ) {
        self.push(
            Kind::Box,
            centre,
            angle_rad,
            half,
            color,
            [corner as f32, 0.0, 0.0, 0.0],
        );
    }

    /// A thick segment with round caps.
    pub fn segment(&mut self, a: [f64; 2], b: [f64; 2], thickness: f64, color: Color) {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let half_len = 0.5 * dx.hypot(dy);
        let r = 0.5 * thickness;
        let centre = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let p = [half_len as f32, r as f32, 0.0, 0.0];
        self.push(
            Kind::Capsule,
            centre,
            dy.atan2(dx),
            [half_len + r, r],
            color,
            p,
        );
    }

    /// An isosceles triangle pointing along `angle_rad`: length `2 half[0]`, base `2 half[1]`.
    pub fn triangle(&mut self, centre: [f64; 2], angle_rad: f64, half: [f64; 2], color: Color) {
        self.push(Kind::Triangle, centre, angle_rad, half, color, [0.0; 4]);
    }

    /// An ArUco marker (6 x 6 cells of side `side / 6`) whose top edge faces `up_rad`.
    pub fn marker(&mut self, centre: [f64; 2], up_rad: f64, side: f64, code: u16, alpha: f64) {
        let h = 0.5 * side;
        self.push(
            Kind::Marker,
            centre,
            up_rad,
            [h, h],
            Color::WHITE.fade(alpha),
            [0.0; 4],
        );
        if let Some(last) = self.shapes.last_mut() {
            last.kind |= u32::from(code) << 16;
        }
    }

    /// A glow: a soft disc fading to nothing at `radius`.
    pub fn glow(&mut self, centre: [f64; 2], radius: f64, color: Color) {
        self.push(Kind::Glow, centre, 0.0, [radius, radius], color, [0.0; 4]);
    }

    /// The floor image stretched over an axis-aligned rectangle (image top at +y).
    pub fn image(&mut self, centre: [f64; 2], half: [f64; 2]) {
        self.push(Kind::Image, centre, 0.0, half, Color::WHITE, [0.0; 4]);
    }

    /// A glyph quad in the screen layer: top-left pixel edge `top_left_px`, `size_px`, atlas
    /// texture coordinates `uv` = [u0, v0, u1, v1].
    pub fn glyph(&mut self, top_left_px: [f64; 2], size_px: [f64; 2], uv: [f32; 4], color: Color) {
        let half = [0.5 * size_px[0], 0.5 * size_px[1]];
        let centre = [top_left_px[0] + half[0], top_left_px[1] + half[1]];
        self.push(Kind::Glyph, centre, 0.0, half, color, uv);
    }
}

/// Triangulates a simple polygon by ear clipping (either winding); pushes its triangles.
/// Returns false (and pushes nothing) for fewer than 3 vertices, non-finite input or a
/// polygon that is not simple.
pub fn fill_polygon(
    out: &mut Vec<MeshVertex>,
    vertices_m: &[[f64; 2]],
    z_m: f64,
    color: Color,
) -> bool {
    let n = vertices_m.len();
    if n < 3 || vertices_m.iter().flatten().any(|v| !v.is_finite()) {
        return false;
    }
    let area2: f64 = (0..n)
        .map(|i| {
            let (a, b) = (vertices_m[i], vertices_m[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum();
    let sign = if area2 >= 0.0 { 1.0 } else { -1.0 };
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut idx: Vec<usize> = (0..n).collect();
    let mut tris = Vec::with_capacity(3 * (n - 2));
    let mut guard = 0;
    while idx.len() > 3 {
        guard += 1;
        if guard > 4 * n * n {
            return false;
        }
        let m = idx.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (
                vertices_m[idx[(i + m - 1) % m]],
                vertices_m[idx[i]],
                vertices_m[idx[(i + 1) % m]],
            );
            if sign * cross(a, b, c) <= 0.0 {
                return false;
            }
            idx.iter().all(|&j| {
                let p = vertices_m[j];
                p == a
                    || p == b
                    || p == c
                    || !(sign * cross(a, b, p) >= 0.0
                        && sign * cross(b, c, p) >= 0.0
                        && sign * cross(c, a, p) >= 0.0)
            })
        });
        let Some(i) = ear else { return false };
        tris.extend([idx[(i + m - 1) % m], idx[i], idx[(i + 1) % m]]);
        idx.remove(i);
    }
    tris.extend([idx[0], idx[1], idx[2]]);
    let color = color.to_linear();
    out.extend(tris.into_iter().map(|i| MeshVertex {
        pos: [vertices_m[i][0] as f32, vertices_m[i][1] as f32, z_m as f32],
        _pad: 0.0,
        color,
    }));
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ear_clipping_covers_the_area() {
        // An L shape of area 3.
        let l = [
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 2.0],
            [0.0, 2.0],
        ];
        for poly in [l.to_vec(), l.iter().rev().copied().collect()] {
            let mut out = Vec::new();
            assert!(fill_polygon(&mut out, &poly, 0.0, Color::BLACK));
            let area: f64 = out
                .chunks(3)
                .map(|t| {
                    let p = |k: usize| [f64::from(t[k].pos[0]), f64::from(t[k].pos[1])];
                    let (a, b, c) = (p(0), p(1), p(2));
                    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs()
                })
                .sum();
            assert!((area - 3.0).abs() < 1e-9, "area {area}");
        }
        assert!(!fill_polygon(
            &mut Vec::new(),
            &[[0.0, 0.0], [1.0, 0.0]],
            0.0,
            Color::BLACK
        ));
        assert!(!fill_polygon(
            &mut Vec::new(),
            &[[0.0, 0.0], [1.0, f64::NAN], [1.0, 1.0]],
            0.0,
            Color::BLACK
        ));
    }
}
