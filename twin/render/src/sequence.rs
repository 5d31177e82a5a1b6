//! Many frames, pipelined: while frame i renders on the GPU (or lavapipe's threads), frame
//! i-1's staging buffer is read back and frame i-2 is being encoded on the sink's thread.
//! Three staging buffers rotate.

use std::time::{Duration, Instant};

use crate::draw::Skipped;
use crate::error::Result;
use crate::frames::FrameSink;
use crate::renderer::Renderer;
use crate::scene::FrameState;

/// Totals of one [`Renderer::render_sequence`] call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SequenceStats {
    pub frames: u64,
    pub wall: Duration,
    /// Robots and markers that could not be drawn, summed over frames.
    pub skipped_items: Skipped,
}

impl SequenceStats {
    #[must_use]
    pub fn frames_per_s(&self) -> f64 {
        self.frames as f64 / self.wall.as_secs_f64().max(1e-9)
    }
}

impl Renderer {
    /// Renders every frame in order into `sink`; `progress(done)` is called after each frame
    /// has been handed to the sink.
    pub fn render_sequence<'a, I>(
        &mut self,
        frames: I,
        sink: &mut dyn FrameSink,
        progress: &mut dyn FnMut(u64),
    ) -> Result<SequenceStats>
    where
        I: IntoIterator<Item = &'a FrameState>,
    {
        let start = Instant::now();
        let slots = self.staging.len();
        let mut stats = SequenceStats::default();
        // Frames submitted but not yet read back, oldest first, by slot.
        let mut in_flight = std::collections::VecDeque::with_capacity(slots);
        let mut next_slot = 0usize;
        let format = sink.pixel_format();
        for frame in frames {
            if in_flight.len() == slots {
                self.drain_one(&mut in_flight, sink, &mut stats, progress)?;
            }
            let mut encoder = self.encode(frame)?;
            add_skipped(&mut stats.skipped_items, self.last_skipped);
            self.copy_to_staging(&mut encoder, next_slot, format)?;
            let idx = self.gpu.queue.submit([encoder.finish()]);
            self.map_staging(next_slot, idx);
            in_flight.push_back(next_slot);
            next_slot = (next_slot + 1) % slots;
        }
        while !in_flight.is_empty() {
            self.drain_one(&mut in_flight, sink, &mut stats, progress)?;
        }
        stats.wall = start.elapsed();
        Ok(stats)
    }

    fn drain_one(
        &mut self,
        in_flight: &mut std::collections::VecDeque<usize>,
        sink: &mut dyn FrameSink,
        stats: &mut SequenceStats,
        progress: &mut dyn FnMut(u64),
    ) -> Result<()> {
        let Some(slot) = in_flight.pop_front() else {
            return Ok(());
        };
        let mut buf = sink.spare_buffer().unwrap_or_default();
        self.take_staging(slot, &mut buf)?;
        sink.push_frame(buf)?;
        stats.frames += 1;
        progress(stats.frames);
        Ok(())
    }
}

fn add_skipped(total: &mut Skipped, s: Skipped) {
    total.robots += s.robots;
    total.markers += s.markers;
}
