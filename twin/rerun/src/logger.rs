//! The conversion at the heart of both recordings: run info, frames and
//! the run's end, logged to a rerun stream. The live recorder and the
//! replay of a log call the same [`FrameLogger`] with the same values, so
//! their recordings are the same.

use std::time::Duration;

use re_sdk::RecordingStream;
use re_sdk_types::archetypes::{Arrows2D, Ellipses2D, LineStrips2D, Points2D, Scalars, TextLog};
use re_sdk_types::components::Color;
use twin_record::Frame;
use twin_record::schema::{Log, LogLevel, RunEnd, RunInfo};

use crate::error::RerunError;
use crate::statics::log_statics;
use crate::{paths, style};

fn f2(x: f64, y: f64) -> [f32; 2] {
    [x as f32, y as f32]
}

/// Logs a run to a rerun stream, frame by frame.
pub struct FrameLogger {
    rec: RecordingStream,
    info: RunInfo,
    radius_m: f64,
    /// True positions since the current trajectory segment began.
    trail: Vec<Vec<[f32; 2]>>,
    trail_steps: usize,
    segment: u64,
    violations: [bool; 3],
    active_shown: bool,
    frames: u64,
    centres: Vec<[f32; 2]>,
    scratch_a: Vec<[f32; 2]>,
    scratch_b: Vec<[f32; 2]>,
}

impl FrameLogger {
    /// Starts the recording of the run `info` on `rec`, logging what is
    /// static (arena, obstacles, chargers, the scene file, styles).
    ///
    /// # Errors
    /// rerun refuses a log call.
    pub fn new(rec: RecordingStream, info: &RunInfo, scene_text: &str) -> Result<Self, RerunError> {
        log_statics(&rec, info, scene_text)?;
        let n = info.robots.len();
        Ok(Self {
            rec,
            radius_m: 0.5 * info.model.diameter_m,
            trail: vec![Vec::new(); n],
            trail_steps: (style::TRAIL_SEGMENT_S / info.dt_s).round().max(1.0) as usize,
            segment: 0,
            violations: [false; 3],
            active_shown: false,
            frames: 0,
            centres: Vec::with_capacity(n),
            scratch_a: Vec::with_capacity(n),
            scratch_b: Vec::with_capacity(n),
            info: info.clone(),
        })
    }

    /// The stream (to flush or inspect it).
    #[must_use]
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Logs one step at `step = k` and `sim_time = t_k`.
    ///
    /// # Errors
    /// rerun refuses a log call.
    pub fn log_frame(&mut self, f: &Frame<'_>) -> Result<(), RerunError> {
        let rec = &self.rec;
        rec.set_time_sequence(paths::STEP_TIMELINE, f.step as i64);
        rec.set_duration_secs(paths::TIME_TIMELINE, f.time_s);
        self.frames += 1;

        self.centres.clear();
        self.centres
            .extend(f.true_poses.iter().map(|p| f2(p[0], p[1])));
        rec.log(
            paths::ROBOTS,
            &Points2D::update_fields().with_positions(self.centres.iter().copied()),
        )?;
        let r = self.radius_m;
        rec.log(
            paths::HEADINGS,
            &Arrows2D::from_vectors(
                f.true_poses
                    .iter()
                    .map(|p| f2(r * p[2].cos(), r * p[2].sin())),
            )
            .with_origins(self.centres.iter().copied()),
        )?;
        rec.log(
            paths::OBSERVED,
            &Points2D::update_fields()
                .with_positions(f.observed_poses.iter().map(|p| f2(p[0], p[1]))),
        )?;
        rec.log(
            paths::SAFETY,
            &Ellipses2D::update_fields().with_centers(self.centres.iter().copied()),
        )?;
        self.log_commands(f)?;
        self.log_contacts(f)?;
        self.log_metrics(f)?;
        self.log_violations(f)?;
        self.log_trail()?;
        Ok(())
    }

    /// Nominal and safe commands as projection-point velocities.
    fn log_commands(&mut self, f: &Frame<'_>) -> Result<(), RerunError> {
        let d = self.info.safety.projection_distance_m;
        let k = style::VELOCITY_SCALE_M_PER_MPS;
        let origins: Vec<[f32; 2]> = f
            .true_poses
            .iter()
            .map(|p| f2(p[0] + d * p[2].cos(), p[1] + d * p[2].sin()))
            .collect();
        let si = |u: &[f64; 2], p: &[f64; 3]| {
            if !(u[0].is_finite() && u[1].is_finite()) {
                return [0.0, 0.0];
            }
            let (s, c) = p[2].sin_cos();
            f2(k * (u[0] * c - d * u[1] * s), k * (u[0] * s + d * u[1] * c))
        };
        self.scratch_a.clear();
        self.scratch_a.extend(
            f.commands
                .nominal
                .iter()
                .zip(&f.true_poses)
                .map(|(u, p)| si(u, p)),
        );
        self.scratch_b.clear();
        self.scratch_b.extend(
            f.commands
                .safe
                .iter()
                .zip(&f.true_poses)
                .map(|(u, p)| si(u, p)),
        );
        let rec = &self.rec;
        rec.log(
            paths::NOMINAL,
            &Arrows2D::from_vectors(self.scratch_a.iter().copied())
                .with_origins(origins.iter().copied()),
        )?;
        rec.log(
            paths::SAFE,
            &Arrows2D::from_vectors(self.scratch_b.iter().copied()).with_origins(origins),
        )?;
        let pairs: Vec<[[f32; 2]; 2]> = f
            .barrier
            .active
            .iter()
            .filter_map(|a| {
                let j = a.j? as usize;
                let (pi, pj) = (self.centres.get(a.i as usize)?, self.centres.get(j)?);
                (a.kind == "pair").then_some([*pi, *pj])
            })
            .collect();
        if !pairs.is_empty() || self.active_shown {
            rec.log(
                paths::ACTIVE,
                &LineStrips2D::update_fields().with_strips(pairs.clone()),
            )?;
            self.active_shown = !pairs.is_empty();
        }
        Ok(())
    }

    fn log_contacts(&self, f: &Frame<'_>) -> Result<(), RerunError> {
        let c = &f.contacts.contacts;
        let k = style::IMPULSE_SCALE_M_PER_NS;
        let points: Vec<[f32; 2]> = c.iter().map(|c| f2(c.point_m[0], c.point_m[1])).collect();
        self.rec.log(
            paths::CONTACTS,
            &Points2D::update_fields().with_positions(points.iter().copied()),
        )?;
        self.rec.log(
            paths::IMPULSES,
            &Arrows2D::from_vectors(c.iter().map(|c| {
                f2(
                    k * c.impulse_ns * c.normal[0],
                    k * c.impulse_ns * c.normal[1],
                )
            }))
            .with_origins(points),
        )?;
        Ok(())
    }

    fn log_metrics(&self, f: &Frame<'_>) -> Result<(), RerunError> {
        let rec = &self.rec;
        let d = &f.damage;
        rec.log(paths::DAMAGE, &Scalars::new(d.damage_j.iter().copied()))?;
        rec.log(
            paths::SAFETY_SCORE,
            &Scalars::new(d.safety_score.iter().copied()),
        )?;
        rec.log(
            paths::DEVIATION,
            &Scalars::new(f.barrier.deviation_mps.iter().copied()),
        )?;
        let modified = f.barrier.modified.iter().filter(|m| **m).count();
        rec.log(paths::MODIFIED, &Scalars::single(modified as f64))?;
        rec.log(
            paths::ACTIVE_COUNT,
            &Scalars::single(f.barrier.active.len() as f64),
        )?;
        rec.log(paths::TOTAL_DAMAGE, &Scalars::single(d.total_damage_j))?;
        rec.log(
            paths::EXPERIMENT_SCORE,
            &Scalars::single(d.experiment_safety_score),
        )?;
        if let Some(m) = f.checks.min_pair_distance_m {
            rec.log(paths::MIN_DISTANCE, &Scalars::single(m))?;
        }
        rec.log(
            paths::CONTACT_COUNT,
            &Scalars::single(f.contacts.contacts.len() as f64),
        )?;
        if let Some(b) = &f.battery {
            rec.log(paths::BATTERY_SOC, &Scalars::new(b.soc.iter().copied()))?;
            rec.log(
                paths::BATTERY_VOLTAGE,
                &Scalars::new(b.voltage_v.iter().copied()),
            )?;
            for e in b.events.iter() {
                // The event names the robot by its index (scene order).
                let robot = self
                    .info
                    .robots
                    .get(e.robot as usize)
                    .map_or_else(|| format!("#{}", e.robot), |r| r.id.to_string());
                let level = match e.text.as_str() {
                    "charging failed" | "cut off" => "ERROR",
                    "battery warning" => "WARN",
                    _ => "INFO",
                };
                rec.log(
                    paths::POWER_EVENTS,
                    &TextLog::new(format!(
                        "t = {:.1} s: robot {robot}: {} ({:.2} V)",
                        b.time_s, e.text, e.voltage_v
                    ))
                    .with_level(level),
                )?;
            }
        }
        if let Some(t) = &f.stage_times {
            rec.log(
                paths::STAGE_TIMES,
                &Scalars::new([
                    t.sense_s,
                    t.control_s,
                    t.safety_s,
                    t.actuate_s,
                    t.physics_s,
                    t.score_s,
                ]),
            )?;
        }
        Ok(())
    }

    /// A text event when a check starts or stops failing.
    fn log_violations(&mut self, f: &Frame<'_>) -> Result<(), RerunError> {
        let c = &f.checks;
        let now = [c.outside_boundaries, c.too_close, c.actuator_limit];
        const WHAT: [&str; 3] = [
            "a robot is outside the boundaries",
            "robots are too close to each other (collision check)",
            "a command exceeds the wheel limits",
        ];
        for (i, (was, is)) in self.violations.iter().zip(now).enumerate() {
            if *was != is {
                let (text, level) = if is {
                    (
                        format!("step {}: {} (from here on)", f.step, WHAT[i]),
                        "WARN",
                    )
                } else {
                    (format!("step {}: no longer: {}", f.step, WHAT[i]), "INFO")
                };
                self.rec
                    .log(paths::CHECKS, &TextLog::new(text).with_level(level))?;
            }
        }
        self.violations = now;
        Ok(())
    }

    /// Adds the current centres to the trail; logs a segment when it is full.
    fn log_trail(&mut self) -> Result<(), RerunError> {
        for (t, c) in self.trail.iter_mut().zip(&self.centres) {
            t.push(*c);
        }
        if self
            .trail
            .first()
            .is_some_and(|t| t.len() > self.trail_steps)
        {
            self.flush_trail()?;
        }
        Ok(())
    }

    fn flush_trail(&mut self) -> Result<(), RerunError> {
        if self.trail.first().is_none_or(|t| t.len() < 2) {
            return Ok(());
        }
        let colors: Vec<Color> = self
            .info
            .robots
            .iter()
            .map(|r| style::robot(r.id))
            .collect();
        self.rec.log(
            format!("{}/{}", paths::TRAJECTORIES, self.segment),
            &LineStrips2D::new(self.trail.iter().map(|t| t.iter().copied()))
                .with_colors(colors)
                .with_radii([0.003]),
        )?;
        self.segment += 1;
        for t in &mut self.trail {
            let last = t.last().copied();
            t.clear();
            t.extend(last);
        }
        Ok(())
    }

    /// Logs the end of the run: the check events and the verdict.
    ///
    /// # Errors
    /// rerun refuses a log call.
    pub fn log_end(&mut self, end: &RunEnd, events: &[Log]) -> Result<(), RerunError> {
        self.flush_trail()?;
        let rec = &self.rec;
        rec.set_time_sequence(paths::STEP_TIMELINE, end.steps as i64);
        rec.set_duration_secs(paths::TIME_TIMELINE, end.sim_time_s);
        for e in events {
            let level = match e.level {
                LogLevel::Debug => "DEBUG",
                LogLevel::Info => "INFO",
                LogLevel::Warning => "WARN",
                LogLevel::Error | LogLevel::Fatal => "ERROR",
            };
            rec.log(
                paths::CHECKS,
                &TextLog::new(e.message.as_str()).with_level(level),
            )?;
        }
        rec.log(
            paths::CHECKS,
            &TextLog::new(format!(
                "end of run: {} steps, D = {:.6} J, S = {:.4}, may run without barriers: {}",
                end.steps, end.damage_j, end.safety_score, end.may_run_without_barriers
            ))
            .with_level("INFO"),
        )?;
        Ok(())
    }

    /// Logs what is left of the trajectories and flushes the stream.
    ///
    /// # Errors
    /// The stream cannot be flushed within `timeout`.
    pub fn finish(mut self, timeout: Duration) -> Result<u64, RerunError> {
        self.flush_trail()?;
        self.rec
            .flush_with_timeout(timeout)
            .map_err(|e| RerunError::Flush(e.to_string()))?;
        Ok(self.frames)
    }
}
