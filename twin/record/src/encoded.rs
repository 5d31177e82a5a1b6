//! One step's messages encoded (protobuf), back to back in one buffer:
//! what the step loop hands to the writer, so that encoding and writing can
//! happen on different threads.

use crate::channels::Slot;
use crate::frame::StepMessages;
use crate::proto::codec;

/// The per-step channels, in the order they are written.
pub(crate) const STEP_SLOTS: [Slot; 10] = [
    Slot::TruePoses,
    Slot::ObservedPoses,
    Slot::State,
    Slot::Commands,
    Slot::Barrier,
    Slot::Contacts,
    Slot::Damage,
    Slot::Checks,
    Slot::Timing,
    Slot::Battery,
];

/// A step's encoded messages.
#[derive(Debug, Default)]
pub struct EncodedStep {
    pub(crate) step: u64,
    pub(crate) log_time_ns: u64,
    buf: Vec<u8>,
    /// `(start, end)` of each [`STEP_SLOTS`] message in the buffer; `None`
    /// when the step has none on that channel (no stage timings, no battery
    /// message this step).
    spans: [Option<(usize, usize)>; 10],
}

impl EncodedStep {
    /// Encodes `m` (reusing this buffer); stage timings only if
    /// `stage_times`.
    pub fn encode(&mut self, m: &StepMessages<'_>, stage_times: bool) {
        self.step = m.step;
        self.log_time_ns = m.log_time_ns;
        self.buf.clear();
        let e = &mut self.buf;
        let span = |e: &mut Vec<u8>, f: &dyn Fn(&mut Vec<u8>)| {
            let start = e.len();
            f(e);
            Some((start, e.len()))
        };
        self.spans = [
            span(e, &|e| codec::encode(e, &m.true_poses)),
            span(e, &|e| codec::encode(e, &m.observed_poses)),
            span(e, &|e| codec::encode(e, &m.state)),
            span(e, &|e| codec::encode(e, &m.commands)),
            span(e, &|e| codec::encode(e, &m.barrier)),
            span(e, &|e| codec::encode(e, &m.contacts)),
            span(e, &|e| codec::encode(e, &m.damage)),
            span(e, &|e| codec::encode(e, &m.checks)),
            match (&m.stage_times, stage_times) {
                (Some(st), true) => span(e, &|e| codec::encode(e, st)),
                _ => None,
            },
            m.battery
                .as_ref()
                .and_then(|b| span(e, &|e| codec::encode(e, b))),
        ];
    }

    /// The encoded messages: channel and bytes.
    pub(crate) fn messages(&self) -> impl Iterator<Item = (Slot, &[u8])> {
        STEP_SLOTS
            .iter()
            .zip(&self.spans)
            .filter_map(|(slot, span)| span.map(|(a, b)| (*slot, &self.buf[a..b])))
    }
}
