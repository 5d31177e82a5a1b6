//! Reading a log step by step: messages are gathered per step (their
//! sequence) into [`Frame`]s, checked against the run, and handed out in
//! order; the end messages are kept for after the last frame.

use std::collections::HashMap;

use mcap::read::RawMessageStream;

use crate::channels::{self, Cadence, Slot};
use crate::error::ReadError;
use crate::frame::{Frame, StepMessages, validate};
use crate::proto::WireError;
use crate::proto::codec;
use crate::reader::decode;
use crate::schema::{Log, RunEnd, RunInfo};

/// The parts of the step being read.
#[derive(Default)]
struct Pending {
    step: Option<u64>,
    log_time_ns: u64,
    true_poses: Option<crate::schema::PosesInFrame<'static>>,
    observed_poses: Option<crate::schema::PosesInFrame<'static>>,
    state: Option<crate::schema::RobotState<'static>>,
    commands: Option<crate::schema::Commands<'static>>,
    barrier: Option<crate::schema::Barrier<'static>>,
    contacts: Option<crate::schema::Contacts<'static>>,
    damage: Option<crate::schema::Damage<'static>>,
    checks: Option<crate::schema::StepChecks>,
    stage_times: Option<crate::schema::StageTimes>,
    battery: Option<crate::schema::Battery<'static>>,
}

macro_rules! step_of {
    ($m:expr) => {
        $m.as_ref().map(|m| m.step)
    };
}

impl Pending {
    fn is_empty(&self) -> bool {
        self.step.is_none()
    }

    fn insert(&mut self, slot: Slot, step: u64, data: &[u8]) -> Result<(), ReadError> {
        let bad = |e: WireError| ReadError::Message {
            topic: slot.spec().topic,
            step: Some(step),
            what: e.0,
        };
        match slot {
            Slot::TruePoses => self.true_poses = Some(codec::decode(data).map_err(bad)?),
            Slot::ObservedPoses => {
                self.observed_poses = Some(codec::decode(data).map_err(bad)?);
            }
            Slot::State => self.state = Some(codec::decode(data).map_err(bad)?),
            Slot::Commands => self.commands = Some(codec::decode(data).map_err(bad)?),
            Slot::Barrier => self.barrier = Some(codec::decode(data).map_err(bad)?),
            Slot::Contacts => self.contacts = Some(codec::decode(data).map_err(bad)?),
            Slot::Damage => self.damage = Some(codec::decode(data).map_err(bad)?),
            Slot::Checks => self.checks = Some(codec::decode(data).map_err(bad)?),
            Slot::Timing => self.stage_times = Some(codec::decode(data).map_err(bad)?),
            Slot::Battery => self.battery = Some(codec::decode(data).map_err(bad)?),
            _ => {}
        }
        Ok(())
    }

    /// The step's messages, if every required part is there.
    fn take(&mut self) -> Result<StepMessages<'static>, ReadError> {
        let p = std::mem::take(self);
        let step = p.step.unwrap_or(0);
        let missing = |topic: &str| ReadError::Inconsistent {
            step: Some(step),
            what: format!("no {topic} message"),
        };
        let m = StepMessages {
            step,
            log_time_ns: p.log_time_ns,
            true_poses: p
                .true_poses
                .ok_or_else(|| missing(channels::TRUE_POSES.topic))?,
            observed_poses: p
                .observed_poses
                .ok_or_else(|| missing(channels::OBSERVED_POSES.topic))?,
            state: p.state.ok_or_else(|| missing(channels::STATE.topic))?,
            commands: p
                .commands
                .ok_or_else(|| missing(channels::COMMANDS.topic))?,
            barrier: p.barrier.ok_or_else(|| missing(channels::BARRIER.topic))?,
            contacts: p
                .contacts
                .ok_or_else(|| missing(channels::CONTACTS.topic))?,
            damage: p.damage.ok_or_else(|| missing(channels::DAMAGE.topic))?,
            checks: p.checks.ok_or_else(|| missing(channels::CHECKS.topic))?,
            stage_times: p.stage_times,
            battery: p.battery,
        };
        let inner = [
            step_of!(Some(&m.state)),
            step_of!(Some(&m.commands)),
            step_of!(Some(&m.barrier)),
            step_of!(Some(&m.contacts)),
            step_of!(Some(&m.damage)),
            step_of!(Some(&m.checks)),
            step_of!(m.stage_times),
            step_of!(m.battery),
        ];
        if let Some(other) = inner.into_iter().flatten().find(|k| *k != step) {
            return Err(ReadError::Inconsistent {
                step: Some(step),
                what: format!("a message of step {other} has sequence {step}"),
            });
        }
        Ok(m)
    }
}

/// The frames of a log, in step order (see [`LogReader::frames`](crate::LogReader::frames)).
pub struct Frames<'r> {
    info: &'r RunInfo,
    complete: bool,
    /// Why the readable part ends before the file does.
    cut: Option<String>,
    stream: Option<RawMessageStream<'r>>,
    slots: HashMap<u16, Option<Slot>>,
    pending: Pending,
    next_step: u64,
    end: Option<RunEnd>,
    events: Vec<Log>,
    stopped: Option<String>,
    done: bool,
}

impl<'r> Frames<'r> {
    pub(crate) fn new(
        stream: Option<RawMessageStream<'r>>,
        info: &'r RunInfo,
        complete: bool,
        cut: Option<String>,
    ) -> Self {
        Self {
            info,
            complete,
            cut,
            stream,
            slots: HashMap::new(),
            pending: Pending::default(),
            next_step: 0,
            end: None,
            events: Vec::new(),
            stopped: None,
            done: false,
        }
    }

    /// The end of the run and the check events (after every frame).
    pub(crate) fn into_end(self) -> (Option<RunEnd>, Vec<Log>) {
        (self.end, self.events)
    }

    /// The end of the run, once every frame has been read (`None` before,
    /// or if the log was cut short).
    #[must_use]
    pub fn run_end(&self) -> Option<&RunEnd> {
        self.end.as_ref()
    }

    /// The end-of-run check events, once every frame has been read.
    #[must_use]
    pub fn check_events(&self) -> &[Log] {
        &self.events
    }

    /// Why reading stopped before the end of the file (a log cut short).
    #[must_use]
    pub fn stopped_early(&self) -> Option<&str> {
        self.stopped.as_deref()
    }

    fn finish_pending(&mut self) -> Result<Frame<'static>, ReadError> {
        let m = self.pending.take()?;
        if m.step != self.next_step {
            return Err(ReadError::Inconsistent {
                step: Some(m.step),
                what: format!("expected step {} next", self.next_step),
            });
        }
        validate(&m, self.info)?;
        self.next_step += 1;
        Ok(Frame::from_messages(m))
    }

    fn slot(&mut self, channel_id: u16) -> Option<Slot> {
        let stream = self.stream.as_ref()?;
        *self.slots.entry(channel_id).or_insert_with(|| {
            stream
                .get_channel(channel_id)
                .and_then(|c| Slot::of_topic(&c.topic))
        })
    }

    fn next_frame(&mut self) -> Option<Result<Frame<'static>, ReadError>> {
        loop {
            let message = match self.stream.as_mut()?.next() {
                Some(Ok(m)) => m,
                Some(Err(e)) => {
                    self.stream = None;
                    if self.complete {
                        return Some(Err(ReadError::Corrupt(e)));
                    }
                    // Cut short: the chunk being written when the run
                    // stopped is incomplete; everything before it is read.
                    self.stopped = Some(e.to_string());
                    continue;
                }
                None => {
                    self.stream = None;
                    if self.stopped.is_none() {
                        self.stopped = self.cut.take();
                    }
                    continue;
                }
            };
            let Some(slot) = self.slot(message.header.channel_id) else {
                continue;
            };
            let step = u64::from(message.header.sequence);
            match slot.spec().cadence {
                Cadence::Start => continue,
                Cadence::End => {
                    let r = match slot {
                        Slot::Summary => {
                            decode(slot, None, &message.data).map(|e| self.end = Some(e))
                        }
                        _ => decode(slot, None, &message.data).map(|e| self.events.push(e)),
                    };
                    if let Err(e) = r {
                        return Some(Err(e));
                    }
                    continue;
                }
                Cadence::Step => {}
            }
            let frame = if self.pending.step.is_some_and(|s| s != step) {
                Some(self.finish_pending())
            } else {
                None
            };
            if self.pending.is_empty() {
                self.pending.step = Some(step);
                self.pending.log_time_ns = message.header.log_time;
            }
            if let Err(e) = self.pending.insert(slot, step, &message.data) {
                return Some(Err(e));
            }
            if frame.is_some() {
                return frame;
            }
        }
    }
}

impl Iterator for Frames<'_> {
    type Item = Result<Frame<'static>, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        if let Some(f) = self.next_frame() {
            if f.is_err() {
                self.done = true;
            }
            return Some(f);
        }
        // The stream is over: the last step, if there is one.
        self.done = true;
        if self.pending.is_empty() {
            return None;
        }
        let f = self.finish_pending();
        match f {
            Err(_) if !self.complete => None,
            f => Some(f),
        }
    }
}
