//! The testbed's charger slots: where robots live between experiments.
//!
//! The layout is the testbed simulator's (rps V2 `generate_initial_poses`,
//! as `Robotarium(...)` calls it): 11 columns `x = linspace(-w/2, w/2, 11)`
//! by two rows `y = -h/2` (facing the arena, heading `pi/2`) and `y = +h/2`
//! (heading `-pi/2`), with `w` and `h` the arena's width and height less one
//! robot diameter, so a robot on a slot touches the wall behind it. Slot
//! `2 k + r` is column `k`, row `r` (0 bottom, 1 top). In the default
//! 3.2 x 2 m arena with 0.11 m robots the slots are 0.309 m apart at
//! `y = -+0.945 m`.

use std::f64::consts::FRAC_PI_2;

use twin_core::scene::{Charger, DEFAULT_CHARGER_TOLERANCE_M};

/// Columns of the slot layout.
pub const COLUMNS: usize = 11;
/// Slots of the layout (two rows).
pub const SLOTS: usize = 2 * COLUMNS;

/// The 22 slot poses `[x_m, y_m, theta_rad]` of an arena `boundary`
/// (`[x_min, x_max, y_min, y_max]`) for robots of `diameter_m`, in slot
/// order (`2 k + r`).
#[must_use]
pub fn charger_slots(boundary: [f64; 4], diameter_m: f64) -> Vec<[f64; 3]> {
    let width = boundary[1] - boundary[0] - diameter_m;
    let height = boundary[3] - boundary[2] - diameter_m;
    let cx = 0.5 * (boundary[0] + boundary[1]);
    let cy = 0.5 * (boundary[2] + boundary[3]);
    let mut out = Vec::with_capacity(SLOTS);
    for k in 0..COLUMNS {
        // numpy's linspace: start + k * step, the last point exactly the end.
        let x = if k == COLUMNS - 1 {
            cx + 0.5 * width
        } else {
            cx - 0.5 * width + k as f64 * width / (COLUMNS - 1) as f64
        };
        out.push([x, cy - 0.5 * height, FRAC_PI_2]);
        out.push([x, cy + 0.5 * height, -FRAC_PI_2]);
    }
    out
}

/// Pads on the first `count` slots (at most [`SLOTS`]), each with the
/// default alignment tolerance, facing the arena.
#[must_use]
pub fn slot_chargers(boundary: [f64; 4], diameter_m: f64, count: usize) -> Vec<Charger> {
    charger_slots(boundary, diameter_m)
        .into_iter()
        .take(count)
        .map(|s| Charger {
            position: [s[0], s[1]],
            heading_rad: s[2],
            tolerance_m: DEFAULT_CHARGER_TOLERANCE_M,
            faulty: false,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_v2_layout() {
        let s = charger_slots([-1.6, 1.6, -1.0, 1.0], 0.11);
        assert_eq!(s.len(), 22);
        // Column 0: bottom then top; the last column at +w/2 exactly.
        let near = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(near(s[0], [-1.545, -0.945, FRAC_PI_2]), "{:?}", s[0]);
        assert!(near(s[1], [-1.545, 0.945, -FRAC_PI_2]), "{:?}", s[1]);
        assert!(near(s[21], [1.545, 0.945, -FRAC_PI_2]), "{:?}", s[21]);
        assert!((s[2][0] - s[0][0] - 0.309).abs() < 1e-12);
        // Centre column at x = 0 (up to linspace's rounding).
        assert!(s[10][0].abs() < 1e-12);
    }
}
