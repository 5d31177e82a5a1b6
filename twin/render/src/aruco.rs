//! ArUco DICT_4X4_100 (whose first 50 markers are DICT_4X4_50): the real bit patterns,
//! read from `data/aruco_4x4_100.txt` (dumped from OpenCV; the file says how). Robots'
//! markers should use ids below 50 for the C++ tracker's DICT_4X4_50; the arena's
//! reference marker 50 needs DICT_4X4_100.
//!
//! Marker layout: 6 x 6 cells, a black one-cell border around 4 x 4 data bits; row 0 is the
//! top of the marker image, 1 = white. On a robot the marker is placed as the testbed's
//! tracker reads it (ROBOTARIUM.md section 4): the robot faces the marker's right-hand edge
//! as printed, so OpenCV's corners 0, 1, 2, 3 (top-left, top-right, bottom-right,
//! bottom-left) are the back-left, front-left, front-right and back-right corners, a
//! tracker's heading is `(c1 + c2 - c0 - c3) / 2`, and the marker's top edge faces the
//! robot's left ([`marker_up_rad`]).

use std::sync::OnceLock;

use crate::error::{RenderError, Result};

/// Number of markers in DICT_4X4_50.
pub const DICT_4X4_50_LEN: u32 = 50;
/// Number of markers in DICT_4X4_100 (the ids this crate can draw).
pub const DICT_4X4_100_LEN: u32 = 100;

const DATA: &str = include_str!("../data/aruco_4x4_100.txt");

type Table = [u16; DICT_4X4_100_LEN as usize];

fn table() -> &'static Table {
    static TABLE: OnceLock<Table> = OnceLock::new();
    TABLE.get_or_init(|| {
        parse(DATA).expect("data/aruco_4x4_100.txt is malformed (a build-time bug)")
    })
}

fn parse(text: &str) -> std::result::Result<Table, String> {
    let mut out = [0u16; DICT_4X4_100_LEN as usize];
    let mut seen = 0u128;
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (id, bits) = line
            .split_once(' ')
            .ok_or_else(|| format!("line {}: expected `<id> <bits>`", n + 1))?;
        let id: usize = id.parse().map_err(|e| format!("line {}: id: {e}", n + 1))?;
        if id >= out.len() || bits.len() != 16 || !bits.bytes().all(|b| b == b'0' || b == b'1') {
            return Err(format!("line {}: bad id or bits", n + 1));
        }
        out[id] = u16::from_str_radix(bits, 2).map_err(|e| format!("line {}: {e}", n + 1))?;
        seen |= 1 << id;
    }
    if seen != (1u128 << out.len()) - 1 {
        return Err("not every id 0..100 is present".into());
    }
    Ok(out)
}

/// The world angle of a robot's marker's printed top edge (bottom -> top) for a robot
/// heading `heading_rad`: a quarter turn counter-clockwise from the heading, so the printed
/// right-hand edge faces forward (the testbed's convention).
#[must_use]
pub fn marker_up_rad(heading_rad: f64) -> f64 {
    heading_rad + std::f64::consts::FRAC_PI_2
}

/// The 16 data bits of marker `id` packed MSB-first: bit 15 is row 0 column 0, bit 0 is
/// row 3 column 3 (1 = white).
pub fn marker_code(id: u32) -> Result<u16> {
    table()
        .get(id as usize)
        .copied()
        .ok_or(RenderError::UnknownMarker { id })
}

/// The data bits as a 4 x 4 grid, `[row][col]`, row 0 at the top, true = white.
pub fn marker_bits(id: u32) -> Result<[[bool; 4]; 4]> {
    let code = marker_code(id)?;
    Ok(std::array::from_fn(|r| {
        std::array::from_fn(|c| code >> (15 - (r * 4 + c)) & 1 == 1)
    }))
}

/// The whole 6 x 6 marker (border included), `[row][col]`, true = white.
pub fn marker_cells(id: u32) -> Result<[[bool; 6]; 6]> {
    let bits = marker_bits(id)?;
    Ok(std::array::from_fn(|r| {
        std::array::from_fn(|c| (1..5).contains(&r) && (1..5).contains(&c) && bits[r - 1][c - 1])
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_parses_and_is_distinct() {
        let t = table();
        let mut v = t.to_vec();
        v.sort_unstable();
        v.dedup();
        assert_eq!(v.len(), 100);
    }

    #[test]
    fn known_markers_match_opencv() {
        // id 0 of DICT_4X4_50 as cv2.aruco.generateImageMarker draws it (rows of 4 bits).
        assert_eq!(marker_code(0).unwrap(), 0b1011_0101_0011_0010);
        assert_eq!(marker_code(47).unwrap(), 0b0100_1011_0110_0100);
        let bits = marker_bits(0).unwrap();
        assert_eq!(bits[0], [true, false, true, true]);
        let cells = marker_cells(0).unwrap();
        assert!(cells[0].iter().all(|w| !w) && !cells[3][0] && cells[1][1]);
        assert_eq!(marker_code(50).unwrap(), 0b0101_0001_1001_0100);
        assert_eq!(marker_code(99).unwrap(), 0b0111_0000_1100_0111);
        assert!(matches!(
            marker_code(100),
            Err(RenderError::UnknownMarker { id: 100 })
        ));
    }

    #[test]
    fn malformed_tables_are_rejected() {
        assert!(parse("0 101").is_err());
        assert!(parse("0 1011010100110010").is_err()); // ids missing
    }
}
