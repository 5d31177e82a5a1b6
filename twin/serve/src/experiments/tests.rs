use super::*;
use crate::clock::ManualClock;
use crate::users::{Role, add};

fn setup(name: &str) -> (Db, ManualClock, i64) {
    let d = std::env::temp_dir().join(format!("twin-serve-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let db = Db::open(&d).unwrap();
    let clock = ManualClock::at(TimestampMs(1_000));
    let (u, _) = add(&db, &clock, "alice", Role::User).unwrap();
    (db, clock, u.id)
}

fn settings() -> Settings {
    Settings {
        kind: Kind::Scene,
        main: "s.toml".into(),
        files: vec![],
        robots: 2,
        duration_s: 1.0,
        api: ApiGeneration::V2,
        barriers: true,
        seed: None,
        mixed: false,
    }
}

fn submit(db: &Db, clock: &ManualClock, user: i64, id: &str) -> Experiment {
    clock.advance_ms(10);
    insert(db, clock, id, user, id, &settings()).unwrap()
}

fn verified(db: &Db, clock: &ManualClock) -> Experiment {
    let e = claim_next(db, clock, State::Submitted, State::Verifying)
        .unwrap()
        .unwrap();
    assert!(
        transition(
            db,
            clock,
            e.seq,
            State::Verifying,
            State::Queued,
            &Changes::default()
        )
        .unwrap()
    );
    get_by_seq(db, e.seq).unwrap().unwrap()
}

#[test]
fn first_come_first_served_with_every_transition_recorded() {
    let (db, clock, u) = setup("fcfs");
    let a = submit(&db, &clock, u, "a");
    let b = submit(&db, &clock, u, "b");
    assert_eq!(a.state, State::Submitted);
    assert_eq!(verified(&db, &clock).id, "a");
    assert_eq!(verified(&db, &clock).id, "b");
    assert_eq!(
        queue_position(&db, &get(&db, "a").unwrap().unwrap()).unwrap(),
        Some(1)
    );
    assert_eq!(
        queue_position(&db, &get(&db, "b").unwrap().unwrap()).unwrap(),
        Some(2)
    );
    let run = claim_next(&db, &clock, State::Queued, State::Running)
        .unwrap()
        .unwrap();
    assert_eq!((run.id.as_str(), run.attempts), ("a", 1));
    assert_eq!(
        queue_position(&db, &get(&db, "b").unwrap().unwrap()).unwrap(),
        Some(1)
    );
    assert!(
        transition(
            &db,
            &clock,
            a.seq,
            State::Running,
            State::Done,
            &Changes::default()
        )
        .unwrap()
    );
    let t = transitions(&db, a.seq).unwrap();
    let path: Vec<State> = t.iter().map(|t| t.to).collect();
    assert_eq!(
        path,
        [
            State::Submitted,
            State::Verifying,
            State::Queued,
            State::Running,
            State::Done
        ]
    );
    assert_eq!(t[0].from, None);
    assert!(
        t.windows(2)
            .all(|w| w[0].at <= w[1].at && w[1].from == Some(w[0].to))
    );
    let _ = b;
}

#[test]
fn a_state_changes_once_and_only_from_where_it_is() {
    let (db, clock, u) = setup("cas");
    let a = submit(&db, &clock, u, "a");
    assert!(
        claim_next(&db, &clock, State::Submitted, State::Verifying)
            .unwrap()
            .is_some()
    );
    // Nothing left to claim, and a stale transition does nothing.
    assert!(
        claim_next(&db, &clock, State::Submitted, State::Verifying)
            .unwrap()
            .is_none()
    );
    assert!(
        !transition(
            &db,
            &clock,
            a.seq,
            State::Submitted,
            State::Verifying,
            &Changes::default()
        )
        .unwrap()
    );
    assert_eq!(transitions(&db, a.seq).unwrap().len(), 2);
}

#[test]
fn cancel_waiting_at_once_working_by_request() {
    let (db, clock, u) = setup("cancel");
    let a = submit(&db, &clock, u, "a");
    let b = submit(&db, &clock, u, "b");
    assert_eq!(
        request_cancel(&db, &clock, a.seq, "alice").unwrap(),
        CancelOutcome::Cancelled(State::Submitted)
    );
    let e = claim_next(&db, &clock, State::Submitted, State::Verifying)
        .unwrap()
        .unwrap();
    assert_eq!(e.id, "b");
    assert_eq!(
        request_cancel(&db, &clock, b.seq, "root").unwrap(),
        CancelOutcome::Requested(State::Verifying)
    );
    assert!(get(&db, "b").unwrap().unwrap().cancel_requested);
    assert_eq!(
        request_cancel(&db, &clock, a.seq, "alice").unwrap(),
        CancelOutcome::Final(State::Cancelled)
    );
    let a = get(&db, "a").unwrap().unwrap();
    assert_eq!(a.reason.as_deref(), Some("cancelled by alice"));
}

#[test]
fn recovery_requeues_at_the_front_then_fails_after_the_limit() {
    let (db, clock, u) = setup("recover");
    let a = submit(&db, &clock, u, "a");
    let b = submit(&db, &clock, u, "b");
    let c = submit(&db, &clock, u, "c");
    verified(&db, &clock);
    verified(&db, &clock);
    claim_next(&db, &clock, State::Submitted, State::Verifying).unwrap();
    claim_next(&db, &clock, State::Queued, State::Running).unwrap();
    // a running, b queued, c verifying: the server dies.
    let moves = recover(&db, &clock, 2, "the server restarted").unwrap();
    assert_eq!(
        moves,
        [
            (a.seq, State::Running, State::Queued),
            (c.seq, State::Verifying, State::Submitted)
        ]
    );
    let a1 = get(&db, "a").unwrap().unwrap();
    assert_eq!(
        queue_position(&db, &a1).unwrap(),
        Some(1),
        "a keeps its place"
    );
    assert!(a1.reason.unwrap().contains("queued again"));
    assert_eq!(
        queue_position(&db, &get(&db, "b").unwrap().unwrap()).unwrap(),
        Some(2)
    );
    // Second run interrupted too: the limit of 2 attempts is reached.
    assert_eq!(
        claim_next(&db, &clock, State::Queued, State::Running)
            .unwrap()
            .unwrap()
            .attempts,
        2
    );
    let moves = recover(&db, &clock, 2, "the server restarted").unwrap();
    assert_eq!(moves, [(a.seq, State::Running, State::Failed)]);
    assert!(
        get(&db, "a")
            .unwrap()
            .unwrap()
            .reason
            .unwrap()
            .contains("interrupted 2 times")
    );
    let _ = b;
}
