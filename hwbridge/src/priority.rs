//! Real-time scheduling for the command path (config `realtime_priority`): the
//! thread that starts the bridge (the one that calls `command`) and the I/O thread
//! run under `SCHED_FIFO` at the given priority, so the step's batch and the
//! failsafes do not wait behind other work for a core. It needs the right to (root,
//! `CAP_SYS_NICE`, or an `rtprio` limit); where it is refused the bridge runs at
//! normal priority and says so in its events.

/// Puts the calling thread under `SCHED_FIFO` at `priority` (1 to 99).
#[cfg(target_os = "linux")]
pub fn raise_current_thread(priority: u8) -> Result<(), String> {
    use thread_priority::{
        RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let value = ThreadPriorityValue::try_from(priority)?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| match e {
        thread_priority::Error::OS(code) => std::io::Error::from_raw_os_error(code).to_string(),
        other => format!("{other:?}"),
    })
}

/// A thread raised by [`raise_current_thread`], to put back under the normal
/// policy (from any thread of the process).
#[derive(Debug, Clone, Copy)]
pub struct Raised {
    #[cfg(target_os = "linux")]
    thread: thread_priority::ThreadId,
}

impl Raised {
    /// Raises the calling thread as [`raise_current_thread`] does.
    pub fn current_thread(priority: u8) -> Result<Raised, String> {
        raise_current_thread(priority)?;
        Ok(Raised {
            #[cfg(target_os = "linux")]
            thread: thread_priority::thread_native_id(),
        })
    }

    /// Puts the thread back under the normal policy (`SCHED_OTHER`, nice 0).
    pub fn restore(self) {
        #[cfg(target_os = "linux")]
        {
            use thread_priority::{
                NormalThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue,
                ThreadSchedulePolicy,
            };
            let _ = thread_priority::set_thread_priority_and_policy(
                self.thread,
                ThreadPriority::Crossplatform(
                    ThreadPriorityValue::try_from(50u8).unwrap_or_default(),
                ),
                ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other),
            );
        }
    }
}

/// Elsewhere: refused.
#[cfg(not(target_os = "linux"))]
pub fn raise_current_thread(_priority: u8) -> Result<(), String> {
    Err("real-time priority is supported on Linux only".into())
}

/// Whether the calling thread runs under `SCHED_FIFO`, and at what priority
/// (`None`: it does not, or that cannot be read).
#[cfg(target_os = "linux")]
#[must_use]
pub fn current_fifo_priority() -> Option<i32> {
    use thread_priority::{RealtimeThreadSchedulePolicy, ThreadSchedulePolicy};
    let (policy, param) =
        thread_priority::thread_schedule_policy_param(thread_priority::thread_native_id()).ok()?;
    (policy == ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo))
        .then_some(param.sched_priority)
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;

    #[test]
    fn raises_a_thread_where_allowed_and_says_why_not_elsewhere() {
        // A thread of its own: the test harness's threads keep their policy.
        std::thread::spawn(|| {
            assert_eq!(current_fifo_priority(), None, "a normal thread");
            match raise_current_thread(20) {
                Ok(()) => assert_eq!(current_fifo_priority(), Some(20)),
                Err(why) => {
                    assert!(!why.is_empty());
                    assert_eq!(current_fifo_priority(), None, "unchanged");
                }
            }
            assert!(raise_current_thread(0).is_err(), "0 is not a FIFO priority");
            assert!(raise_current_thread(100).is_err());
        })
        .join()
        .unwrap();
    }
}
