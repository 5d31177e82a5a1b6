//! The driver against a simulated cluster whose time the tests move: tasks
//! wait 1 s, run 2 s, then end as their fate says.

use std::cell::{Cell, RefCell};

use super::*;
use crate::scheduler::TaskRecord;

#[derive(Debug, Clone, Copy, PartialEq)]
enum Fate {
    Succeed,
    /// Cancelled while pending: gone from the listing.
    VanishWhilePending,
    /// Ends with this state and no output.
    Fail(&'static str),
    /// Completes without writing its output.
    NoOutput,
    /// Writes another job's output.
    Foreign,
    /// Its command exits with this status, without output (it says why).
    Exit(i32),
}

struct Submitted {
    job: JobId,
    task: usize,
    at: Duration,
    fate: Fate,
    applied: bool,
}

struct Cluster {
    now: Cell<Duration>,
    submitted: RefCell<Vec<Submitted>>,
    outputs: RefCell<Vec<Output>>,
    fate: Box<dyn Fn(usize, u32) -> Fate>,
    /// Queries fail before this time.
    down_until: Cell<Duration>,
    cancelled: RefCell<Vec<JobId>>,
    discarded: RefCell<Vec<usize>>,
    next_job: Cell<u64>,
}

impl Cluster {
    fn new(tasks: usize, fate: impl Fn(usize, u32) -> Fate + 'static) -> Self {
        Self {
            now: Cell::new(Duration::ZERO),
            submitted: RefCell::new(Vec::new()),
            outputs: RefCell::new(vec![Output::Missing; tasks]),
            fate: Box::new(fate),
            down_until: Cell::new(Duration::ZERO),
            cancelled: RefCell::new(Vec::new()),
            discarded: RefCell::new(Vec::new()),
            next_job: Cell::new(100),
        }
    }

    fn attempts(&self, task: usize) -> usize {
        self.submitted
            .borrow()
            .iter()
            .filter(|s| s.task == task)
            .count()
    }

    fn state(&self, s: &Submitted) -> Option<TaskState> {
        let t = self.now.get().saturating_sub(s.at);
        if s.fate == Fate::VanishWhilePending {
            return (t < Duration::from_millis(500)).then_some(TaskState::Pending);
        }
        Some(if t < Duration::from_secs(1) {
            TaskState::Pending
        } else if t < Duration::from_secs(3) {
            TaskState::Running
        } else {
            match s.fate {
                Fate::Fail(w) => TaskState::Failed(w.to_string()),
                _ => TaskState::Completed,
            }
        })
    }
}

impl Clock for Cluster {
    fn now(&self) -> Duration {
        self.now.get()
    }
    fn sleep(&self, d: Duration) {
        self.now.set(self.now.get() + d);
        let now = self.now.get();
        for s in self.submitted.borrow_mut().iter_mut() {
            if !s.applied && now >= s.at + Duration::from_secs(3) {
                s.applied = true;
                let out = match s.fate {
                    Fate::Succeed => Output::Done,
                    Fate::Foreign => Output::Foreign("content b, not a".into()),
                    Fate::Exit(status) => Output::Exited(status),
                    _ => continue,
                };
                self.outputs.borrow_mut()[s.task] = out;
            }
        }
    }
}

impl Scheduler for Cluster {
    fn submit(&self, _script: &Path, tasks: &[usize]) -> Result<JobId, SchedulerError> {
        let job = JobId(self.next_job.get());
        self.next_job.set(job.0 + 1);
        for &task in tasks {
            let attempt = self.attempts(task) as u32 + 1;
            let fate = (self.fate)(task, attempt);
            self.submitted.borrow_mut().push(Submitted {
                job,
                task,
                at: self.now.get(),
                fate,
                applied: false,
            });
        }
        Ok(job)
    }

    fn tasks(&self, jobs: &[JobId]) -> Result<Vec<TaskRecord>, SchedulerError> {
        if self.now.get() < self.down_until.get() {
            return Err(SchedulerError::Command {
                command: "squeue".into(),
                status: "exit status: 1".into(),
                stderr: "slurm_load_jobs error: Unable to contact slurm controller".into(),
            });
        }
        Ok(self
            .submitted
            .borrow()
            .iter()
            .filter(|s| jobs.contains(&s.job))
            .filter_map(|s| {
                self.state(s).map(|state| TaskRecord {
                    job: s.job,
                    task: s.task,
                    state,
                })
            })
            .collect())
    }

    fn cancel(&self, jobs: &[JobId]) -> Result<(), SchedulerError> {
        self.cancelled.borrow_mut().extend_from_slice(jobs);
        Ok(())
    }
}

impl Outputs for Cluster {
    fn check(&self, task: usize) -> Output {
        self.outputs.borrow()[task].clone()
    }
    fn discard(&self, task: usize) -> std::io::Result<()> {
        self.discarded.borrow_mut().push(task);
        self.outputs.borrow_mut()[task] = Output::Missing;
        Ok(())
    }
}

fn opts() -> FollowOptions {
    FollowOptions {
        poll: Duration::from_secs(2),
        watch: Duration::from_millis(500),
        retries: 2,
        settle: 2,
        unreachable: 5,
    }
}

fn run(c: &Cluster, tasks: usize) -> (Result<Report, DriverError>, Vec<Event>) {
    let mut events = Vec::new();
    let r = run_array(Path::new("job.sbatch"), tasks, c, c, c, &opts(), &mut |e| {
        events.push(e.clone())
    });
    (r, events)
}

#[test]
fn every_task_succeeds_in_one_submission() {
    let c = Cluster::new(8, |_, _| Fate::Succeed);
    let (r, events) = run(&c, 8);
    let r = r.unwrap();
    assert_eq!(r.jobs, [JobId(100)]);
    assert!(r.resubmitted.is_empty());
    assert_eq!(
        events
            .iter()
            .filter(|e| matches!(e, Event::Done { .. }))
            .count(),
        8
    );
    // Done as soon as the outputs are there (3 s), not at the next query.
    assert!(c.now() <= Duration::from_millis(3500), "{:?}", c.now());
    match events.last() {
        Some(Event::Progress(p)) => assert_eq!((p.done, p.total), (8, 8)),
        e => panic!("{e:?}"),
    }
}

#[test]
fn cancelled_failed_and_silent_tasks_are_resubmitted() {
    // Task 2 is cancelled while pending, task 5 fails, task 6 completes
    // without its output; all on their first attempt only.
    let c = Cluster::new(8, |k, attempt| match (k, attempt) {
        (2, 1) => Fate::VanishWhilePending,
        (5, 1) => Fate::Fail("NODE_FAIL"),
        (6, 1) => Fate::NoOutput,
        _ => Fate::Succeed,
    });
    let (r, events) = run(&c, 8);
    let r = r.unwrap();
    let mut again: Vec<usize> = r.resubmitted.iter().map(|(k, _)| *k).collect();
    again.sort_unstable();
    assert_eq!(again, [2, 5, 6]);
    let why = |k| &r.resubmitted.iter().find(|(t, _)| *t == k).unwrap().1;
    assert!(why(2).contains("no longer known"), "{}", why(2));
    assert!(why(5).contains("NODE_FAIL"), "{}", why(5));
    assert!(why(6).contains("completed without"), "{}", why(6));
    assert!(r.jobs.len() >= 2);
    assert!(events.iter().any(|e| matches!(
        e,
        Event::Resubmitting {
            task: 5,
            attempt: 2,
            of: 3,
            ..
        }
    )));
    assert_eq!(c.attempts(2), 2);
    assert_eq!(c.attempts(0), 1);
}

#[test]
fn retries_are_bounded_and_the_other_tasks_finish() {
    let c = Cluster::new(4, |k, _| {
        if k == 1 {
            Fate::Fail("FAILED")
        } else {
            Fate::Succeed
        }
    });
    let (r, events) = run(&c, 4);
    match r {
        Err(DriverError::Failed { failed, .. }) => {
            assert_eq!(failed.len(), 1);
            assert_eq!(failed[0].0, 1);
            assert!(failed[0].1.contains("FAILED"));
        }
        other => panic!("{other:?}"),
    }
    // One submission and two retries.
    assert_eq!(c.attempts(1), 3);
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::GaveUp { task: 1, .. }))
    );
    for k in [0, 2, 3] {
        assert_eq!(c.check(k), Output::Done);
    }
}

#[test]
fn a_foreign_output_stops_the_job() {
    let c = Cluster::new(4, |k, _| if k == 3 { Fate::Foreign } else { Fate::Succeed });
    let (r, _) = run(&c, 4);
    match r {
        Err(e @ DriverError::Foreign { task: 3, .. }) => {
            assert!(e.to_string().contains("edited"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(*c.cancelled.borrow(), [JobId(100)]);
}

#[test]
fn a_task_whose_command_fails_is_an_answer_not_retried() {
    // Task 1's command fails (a script that raises): the array stops at
    // once, with the task's status; nothing is resubmitted.
    let c = Cluster::new(3, |k, _| if k == 1 { Fate::Exit(3) } else { Fate::Succeed });
    let (r, events) = run(&c, 3);
    match r.unwrap_err() {
        DriverError::Exited { task, job, status } => {
            assert_eq!((task, job, status), (1, JobId(100), 3));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(c.attempts(1), 1);
    assert!(
        !events
            .iter()
            .any(|e| matches!(e, Event::Resubmitting { .. }))
    );
    assert_eq!(*c.cancelled.borrow(), [JobId(100)]);
    // A status an earlier job left is no answer for this one: it runs.
    let c = Cluster::new(1, |_, _| Fate::Succeed);
    c.outputs.borrow_mut()[0] = Output::Exited(3);
    assert_eq!(run(&c, 1).0.unwrap().jobs, [JobId(100)]);
}

#[test]
fn outputs_already_there_are_kept_and_stale_ones_discarded() {
    let c = Cluster::new(4, |_, _| Fate::Succeed);
    c.outputs.borrow_mut()[0] = Output::Done;
    c.outputs.borrow_mut()[2] = Output::Foreign("content b, not a".into());
    let (r, events) = run(&c, 4);
    let r = r.unwrap();
    assert_eq!(r.kept, [0]);
    assert_eq!(*c.discarded.borrow(), [2]);
    assert!(events.contains(&Event::Submitted {
        job: JobId(100),
        tasks: vec![1, 2, 3]
    }));
    assert_eq!(c.attempts(0), 0);
    // Nothing to run at all: no submission.
    let c = Cluster::new(2, |_, _| Fate::Succeed);
    c.outputs.borrow_mut().fill(Output::Done);
    assert!(run(&c, 2).0.unwrap().jobs.is_empty());
}

#[test]
fn a_scheduler_down_for_a_while_is_waited_for_and_too_long_is_an_error() {
    // Down for 5 s (2 failed queries), then up: tasks that ended meanwhile
    // are found by their outputs.
    let c = Cluster::new(3, |_, _| Fate::Succeed);
    c.down_until.set(Duration::from_secs(5));
    let (r, events) = run(&c, 3);
    r.unwrap();
    assert!(
        events
            .iter()
            .any(|e| matches!(e, Event::Unreachable { .. }))
    );
    // Down for good, with tasks that never end: the driver gives up after
    // `unreachable` queries in a row.
    let c = Cluster::new(3, |_, _| Fate::VanishWhilePending);
    c.down_until.set(Duration::from_secs(3600));
    match run(&c, 3).0 {
        Err(DriverError::Unreachable { polls: 5, .. }) => {}
        other => panic!("{other:?}"),
    }
}
