//! PNG plots (plotters, its bitmap backend; the renderer's DejaVu font).

use std::path::Path;

use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use crate::Failure;
use crate::sweep::{PointRow, SweepShard};

const FONT: &[u8] = include_bytes!("../../render/assets/DejaVuSansMono-Bold.ttf");

fn font() {
    // Registering twice is harmless; the first call wins.
    let _ = register_font("sans-serif", FontStyle::Normal, FONT);
}

fn failure(e: impl std::fmt::Display) -> Failure {
    Failure::run(format!("cannot draw the plot: {e}"))
}

/// The verdict metrics over a sweep's grid: `E[S]` and the lowest robot's
/// `E[s_i]` per point, points that may run without barriers marked green.
pub fn sweep(path: &Path, head: &SweepShard, rows: &[PointRow]) -> Result<(), Failure> {
    font();
    let root = BitMapBackend::new(path, (1000, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(failure)?;
    let lowest = rows
        .iter()
        .flat_map(|r| [r.mean_safety_score, r.min_robot_safety_score])
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::min);
    let n = rows.len().max(1) as f64;
    let keys: Vec<&str> = head.axes.iter().map(|a| a.key.as_str()).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("{}: safety over the grid ({})", head.scene, keys.join(", ")),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(70)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5f64..n - 0.5, (lowest - 0.1).min(-0.1)..1.1f64)
        .map_err(failure)?;
    let labels: Vec<String> = rows.iter().map(|r| r.values.join(" ")).collect();
    chart
        .configure_mesh()
        .x_labels(rows.len().min(20))
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .x_desc("grid point")
        .y_desc("safety score")
        .draw()
        .map_err(failure)?;
    chart
        .draw_series(LineSeries::new(
            [(-0.5, 0.0), (n - 0.5, 0.0)],
            ShapeStyle::from(&BLACK).stroke_width(1),
        ))
        .map_err(failure)?;
    let s: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| (i as f64, r.mean_safety_score))
        .collect();
    chart
        .draw_series(LineSeries::new(
            s.clone(),
            ShapeStyle::from(&BLUE).stroke_width(2),
        ))
        .map_err(failure)?
        .label("E[S]")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
    let si: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| (i as f64, r.min_robot_safety_score))
        .collect();
    chart
        .draw_series(LineSeries::new(si, ShapeStyle::from(&RED).stroke_width(2)))
        .map_err(failure)?
        .label("lowest E[s_i]")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
    chart
        .draw_series(rows.iter().zip(&s).map(|(r, &(x, y))| {
            let c = if r.may_run_without_barriers {
                GREEN
            } else {
                RED
            };
            Circle::new((x, y), 6, c.filled())
        }))
        .map_err(failure)?;
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(failure)?;
    root.present().map_err(failure)?;
    Ok(())
}

/// Every robot's state of charge over an operation (`twin operate`), in
/// hours of simulated time, one line per robot in its colour.
pub fn soc(
    path: &Path,
    name: &str,
    report: &twin_maint::operate::OperateReport,
) -> Result<(), Failure> {
    font();
    let root = BitMapBackend::new(path, (1000, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(failure)?;
    let hours = (report.duration_s / 3600.0).max(1e-3);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{name}: state of charge, {} robots, {:.1} h",
                report.robots.len(),
                hours
            ),
            ("sans-serif", 20),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0f64..hours, 0.0f64..100.0)
        .map_err(failure)?;
    chart
        .configure_mesh()
        .x_desc("simulated time (h)")
        .y_desc("state of charge (%)")
        .draw()
        .map_err(failure)?;
    for (i, robot) in report.robots.iter().enumerate() {
        let c = twin_style::robot_rgb(robot.id.get());
        let colour = RGBColor(c[0], c[1], c[2]);
        let points: Vec<(f64, f64)> = report
            .trace
            .iter()
            .filter_map(|(t, soc)| soc.get(i).map(|s| (t / 3600.0, 100.0 * s)))
            .collect();
        chart
            .draw_series(LineSeries::new(
                points,
                ShapeStyle::from(&colour).stroke_width(2),
            ))
            .map_err(failure)?
            .label(format!("robot {}", robot.id))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
    }
    if report.robots.len() <= 12 {
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()
            .map_err(failure)?;
    }
    root.present().map_err(failure)?;
    Ok(())
}
