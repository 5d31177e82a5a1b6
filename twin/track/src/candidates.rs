//! From candidate outlines to markers: which outlines are read, and how.
//!
//! OpenCV's markers (a band's or a window's search) keep OpenCV's id, on sub-pixel corners
//! from the marker's edges (`refine`; one whose edges do not fit is read as a rejected
//! outline). Every other outline (OpenCV's rejected ones, and all of a full search's,
//! `Detector::outlines`) is read quickly if its cells are clear (`Codes::read_sharp`, on
//! sub-pixel corners), else by the model of the blurred marker (`decode`, which also fits
//! the outline), as the marker's own outline or as its quiet zone's (a cell wider each
//! side: under blur the white margin is often the only closed outline; one brighter just
//! inside than just outside is read as a quiet zone's first), each scaled outline from its
//! sub-pixel edges where they fit; outlines of neither size are read again at the side of
//! the markers found. An outline is skipped where a marker was already read.

use crate::config::TrackerConfig;
use crate::decode::Hint;
use crate::detect::{Detections, Detector, RawMarker};
use crate::refine::{GrayView, refine_corners};

/// A marker read from a candidate, whether its corners are sub-pixel, and the model's fit
/// where the model read it (the start of the next frame's, `Codes::follow`).
pub type Read = (RawMarker, bool, Option<Hint>);

/// Reads the candidates `found` in `view`, adding to `out` (markers already read, skipped
/// over); only robot and reference ids are kept.
pub fn read_candidates(
    view: &GrayView<'_>,
    detector: &Detector,
    config: &TrackerConfig,
    found: Detections,
    out: &mut Vec<Read>,
) {
    let wanted =
        |id: u32| config.is_robot_id(id) || config.reference_markers.iter().any(|r| r.id == id);
    let mut sides: Vec<f64> = found
        .accepted
        .iter()
        .map(|(_, m)| mean_side(&m.corners_px))
        .chain(out.iter().map(|(m, _, _)| mean_side(&m.corners_px)))
        .collect();
    sides.sort_by(f64::total_cmp);
    let typical = sides.get(sides.len() / 2).copied();
    let candidates = found
        .accepted
        .into_iter()
        .map(|(pass, m)| (pass, m.corners_px, Some(m.id)))
        .chain(
            found
                .rejected
                .into_iter()
                .filter(|(_, q)| plausible(q, typical))
                .map(|(pass, q)| (pass, q, None)),
        );
    let mut unread = Vec::new();
    for (pass, quad, opencv_id) in candidates {
        if taken(out, &quad) {
            continue;
        }
        let cells = detector.codes(pass).cells() as f64;
        let marker = match opencv_id.map(|id| (id, refine_corners(view, &quad))) {
            Some((id, Some(corners_px))) => Some((RawMarker { id, corners_px }, true, None)),
            // An outline OpenCV read whose edges do not fit is not taken on OpenCV's word:
            // on blurred frames these are quiet zones read in the negative (a quarter turn
            // off, 87 degrees wrong, seen on the independent frames). It is read as a
            // rejected one is.
            Some((_, None)) | None => {
                read_outline(view, detector, pass, &quad, &[1.0, cells / (cells + 2.0)])
            }
        };
        match marker {
            Some(read) if wanted(read.0.id) => out.push(read),
            Some(_) => {}
            None => unread.push((pass, quad)),
        }
    }
    // Outlines of neither size (blur merges the white margin with what is around it):
    // read again at the side of the markers found.
    let mut sides: Vec<f64> = out
        .iter()
        .map(|(m, _, _)| mean_side(&m.corners_px))
        .collect();
    sides.sort_by(f64::total_cmp);
    if let Some(&typical) = sides.get(sides.len() / 2) {
        for (pass, quad) in unread {
            if taken(out, &quad) {
                continue;
            }
            let scale = typical / mean_side(&quad);
            if let Some(read) = read_outline(view, detector, pass, &quad, &[scale])
                && wanted(read.0.id)
            {
                out.push(read);
            }
        }
    }
}

/// Square-ish and, once the side of markers is known, from 0.6 of it up to a quiet
/// zone's outline (8 / 6 of it) 60 % too big.
fn plausible(q: &[[f64; 2]; 4], typical: Option<f64>) -> bool {
    let s: [f64; 4] = std::array::from_fn(|i| {
        let (a, b) = (q[i], q[(i + 1) % 4]);
        (a[0] - b[0]).hypot(a[1] - b[1])
    });
    let (lo, hi) = (
        s.iter().copied().fold(f64::INFINITY, f64::min),
        s.iter().copied().fold(0.0, f64::max),
    );
    let mean = s.iter().sum::<f64>() / 4.0;
    hi <= 1.6 * lo && typical.is_none_or(|t| (0.6 * t..=2.1 * t).contains(&mean))
}

/// Whether a marker was read within half its side of the outline's centre.
fn taken(out: &[Read], quad: &[[f64; 2]; 4]) -> bool {
    let centre = mean4(quad);
    out.iter().any(|(m, _, _)| {
        let c = mean4(&m.corners_px);
        (c[0] - centre[0]).hypot(c[1] - centre[1]) < 0.5 * mean_side(&m.corners_px)
    })
}

/// Reads an outline scaled about its centre by each of `scales` in turn, until one reads:
/// each scaled outline on sub-pixel edges where they fit (the quick reading of a sharp
/// marker first, then the model from there; the model from the outline itself if the
/// edges do not fit or the reading from them fails). An outline brighter just inside than
/// just outside (a quiet zone's, traced on what is around it) is read at its other scales
/// first: as it is, no code explains it.
fn read_outline(
    view: &GrayView<'_>,
    detector: &Detector,
    pass: usize,
    quad: &[[f64; 2]; 4],
    scales: &[f64],
) -> Option<Read> {
    let codes = detector.codes(pass);
    let centre = mean4(quad);
    let cells = codes.cells() as f64;
    let mut order: Vec<f64> = scales.to_vec();
    if order.len() > 1 && order[0] == 1.0 && brighter_inside(view, quad, cells) {
        order.rotate_left(1);
    }
    order.into_iter().find_map(|k| {
        let outline = if k == 1.0 {
            *quad
        } else {
            quad.map(|p| {
                [
                    centre[0] + k * (p[0] - centre[0]),
                    centre[1] + k * (p[1] - centre[1]),
                ]
            })
        };
        let edges = refine_corners(view, &outline);
        if let Some(corners_px) = edges
            && let Some((id, corners_px)) = codes.read_sharp(view, &corners_px)
        {
            return Some((RawMarker { id, corners_px }, true, None));
        }
        let r = edges
            .and_then(|e| codes.read(view, &e))
            .or_else(|| codes.read(view, &outline))?;
        Some((
            RawMarker {
                id: r.id,
                corners_px: r.corners_px,
            },
            true,
            Some(r.hint),
        ))
    })
}

/// Whether the band just inside the outline (its outermost cell: a marker's black border)
/// is brighter, in the mean, than the band just outside (a marker's white quiet zone):
/// then the outline is not a marker's own (a quiet zone's, traced on what is around it).
/// 96 samples, a few hundredths of a reading's cost.
fn brighter_inside(view: &GrayView<'_>, quad: &[[f64; 2]; 4], cells: f64) -> bool {
    let centre = mean4(quad);
    let (mut inside, mut outside, mut count) = (0.0f64, 0.0f64, 0usize);
    for i in 0..4 {
        let (a, b) = (quad[i], quad[(i + 1) % 4]);
        for t in [1.5, 2.5, 3.5, 4.5] {
            let f = t / cells;
            let edge = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
            let out = [edge[0] - centre[0], edge[1] - centre[1]];
            let half = 0.5 * cells;
            for d in [0.25, 0.5, 0.75] {
                let (ki, ko) = (1.0 - d / half, 1.0 + d / half);
                let pi = [centre[0] + ki * out[0], centre[1] + ki * out[1]];
                let po = [centre[0] + ko * out[0], centre[1] + ko * out[1]];
                if let (Some(vi), Some(vo)) = (view.sample(pi[0], pi[1]), view.sample(po[0], po[1]))
                {
                    inside += f64::from(vi);
                    outside += f64::from(vo);
                    count += 1;
                }
            }
        }
    }
    count > 0 && inside > outside
}

pub fn mean4(c: &[[f64; 2]; 4]) -> [f64; 2] {
    [
        0.25 * (c[0][0] + c[1][0] + c[2][0] + c[3][0]),
        0.25 * (c[0][1] + c[1][1] + c[2][1] + c[3][1]),
    ]
}

pub fn mean_side(c: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|i| {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            (a[0] - b[0]).hypot(a[1] - b[1])
        })
        .sum::<f64>()
        / 4.0
}
