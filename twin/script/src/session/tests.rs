use std::os::unix::net::UnixStream;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use super::*;
use crate::client::{Client, Reply};
use crate::protocol::{BarrierRequest, Step};

fn options() -> SessionOptions {
    let mut o = SessionOptions::new(
        ApiGeneration::V2,
        World::testbed(ApiGeneration::V2),
        "test",
        7,
        10.0,
    );
    o.wall_clock_limit = Some(Duration::from_secs(20));
    o
}

/// Runs a session against `script` (the client side) on another thread.
fn session(
    options: SessionOptions,
    script: impl FnOnce(&mut Client<UnixStream>) + Send,
) -> SessionOutcome {
    let (twin_end, script_end) = UnixStream::pair().unwrap();
    std::thread::scope(|s| {
        let h = s.spawn(move || {
            let mut c = Client::new(script_end);
            script(&mut c);
        });
        let stop = AtomicBool::new(false);
        let out = serve(twin_end, &options, &mut Quiet, &stop);
        h.join().unwrap();
        out
    })
}

fn step(c: &mut Client<UnixStream>, k: u64, cmds: Vec<[f64; 2]>) -> Reply {
    c.call(&FromChild::Step(Step {
        iteration: k,
        initializing: false,
        commands: cmds,
    }))
    .unwrap()
}

const TWO: [[f64; 3]; 2] = [[-0.5, 0.0, 0.0], [0.5, 0.0, std::f64::consts::PI]];

#[test]
fn a_script_steps_the_twin_and_gets_the_verdict() {
    let out = session(options(), |c| {
        let Reply::Welcome(w) = c.hello("v2").unwrap() else {
            panic!("no welcome")
        };
        assert_eq!((w.dt_s, w.seed, w.max_robots), (0.033, 7, 50));
        assert_eq!(w.iteration_cap, Some(454));
        let (ready, obs) = c.init(&TWO).unwrap();
        assert!(matches!(
            ready,
            Reply::Ready(Ready {
                number_of_robots: 2,
                ..
            })
        ));
        let Some(Reply::Obs(o)) = obs else {
            panic!("no obs")
        };
        assert_eq!(o.step, 0);
        // The camera's view: within a few noise sigmas of the start.
        assert!(
            (o.robots[0].pose[0] + 0.5).abs() < 0.02,
            "{:?}",
            o.robots[0]
        );
        let mut last = o;
        for k in 1..=60 {
            let Reply::Obs(o) = step(c, k, vec![[0.1, 0.0], [0.1, 0.0]]) else {
                panic!("no obs at {k}")
            };
            assert_eq!(o.step, k);
            last = o;
        }
        // Both drove towards each other for 2 s at (gap-reduced) 0.1 m/s.
        assert!(last.robots[0].pose[0] > -0.45, "{:?}", last.robots[0]);
        assert!(last.robots[0].speed[0] > 0.05, "{:?}", last.robots[0]);
        let Reply::Verdict(v) = c.call(&FromChild::Verdict).unwrap() else {
            panic!("no verdict")
        };
        assert_eq!(v["iterations"], 60);
        let text = v["text"].as_str().unwrap();
        assert!(
            text.starts_with("Your simulation took approximately 1.98 real seconds"),
            "{text}"
        );
        assert!(text.contains("No errors or warnings"), "{text}");
        c.bye(true).unwrap();
    });
    assert_eq!(
        out.ending,
        Ending::Finished {
            reason: "exit".into(),
            message: String::new()
        }
    );
    assert_eq!(out.iterations, 60);
    assert!(out.verdict_requested);
    // The robots were still driving: the twin braked them after the script.
    assert!(out.stop_steps > 0 && out.stop_steps <= STOP_STEPS);
    let twin = out.twin.unwrap();
    assert_eq!(twin.steps_done(), 60 + out.stop_steps);
    assert_eq!(twin.check_counts().steps, 60);
    assert_eq!(twin.check_counts().iterations, 60);
    assert!((0..2).all(|i| twin.velocity(i)[0].hypot(twin.velocity(i)[1]) < 1e-3));
}

#[test]
fn drive_in_steps_are_not_checked() {
    let out = session(options(), |c| {
        c.hello("v2").unwrap();
        c.init(&TWO).unwrap();
        for k in 1..=5 {
            c.call(&FromChild::Step(Step {
                iteration: k,
                initializing: k <= 3,
                commands: vec![[0.0, 0.0]; 2],
            }))
            .unwrap();
        }
        c.bye(false).unwrap();
    });
    let k = out.twin.unwrap().check_counts();
    assert_eq!((k.iterations, k.steps), (5, 2));
}

#[test]
fn out_of_order_and_missized_steps_end_the_session() {
    let out = session(options(), |c| {
        c.hello("v2").unwrap();
        c.init(&TWO).unwrap();
        let r = step(c, 5, vec![[0.0, 0.0]; 2]);
        let Reply::End(e) = r else { panic!("{r:?}") };
        assert_eq!(e.reason, "protocol");
        assert!(e.message.contains("out of order"), "{}", e.message);
    });
    assert!(
        matches!(out.ending, Ending::Protocol { ref message } if message.contains("expected 1"))
    );

    let out = session(options(), |c| {
        c.hello("v2").unwrap();
        c.init(&TWO).unwrap();
        let r = step(c, 1, vec![[0.0, 0.0]; 3]);
        assert!(matches!(r, Reply::End(_)), "{r:?}");
    });
    assert!(
        matches!(out.ending, Ending::Protocol { ref message } if message.contains("3 commands for 2 robots"))
    );
}

#[test]
fn garbage_on_the_socket_ends_the_session_with_a_message() {
    let out = session(options(), |c| {
        c.hello("v2").unwrap();
        c.send_raw(&[3, 0, 0, 0, 0x77, 1, 2]).unwrap();
        let r = c.recv().unwrap();
        assert!(matches!(r, Some(Reply::End(_))), "{r:?}");
    });
    assert!(
        matches!(out.ending, Ending::Protocol { ref message } if message.contains("0x77")),
        "{:?}",
        out.ending
    );
    // Before HELLO.
    let out = session(options(), |c| {
        let r = step(c, 1, vec![]);
        assert!(matches!(r, Reply::End(_)));
    });
    assert!(
        matches!(out.ending, Ending::Protocol { ref message } if message.contains("before HELLO"))
    );
}

#[test]
fn too_many_or_mismatched_robots_are_refused() {
    let out = session(options(), |c| {
        c.hello("v2").unwrap();
        let poses: Vec<[f64; 3]> = (0..51)
            .map(|i| {
                [
                    -1.5 + 0.2 * (i % 15) as f64,
                    -0.8 + 0.3 * (i / 15) as f64,
                    0.0,
                ]
            })
            .collect();
        let (r, _) = c.init(&poses).unwrap();
        let Reply::Error(m) = r else { panic!("{r:?}") };
        assert!(m.contains("1 to 50 robots") && m.contains("51"), "{m}");
        c.bye(false).unwrap();
    });
    assert!(out.twin.is_none());
    assert_eq!(out.refusals.len(), 1);

    let mut o = options();
    o.declared_robots = Some(3);
    let out = session(o, |c| {
        c.hello("v2").unwrap();
        let (r, _) = c.init(&TWO).unwrap();
        let Reply::Error(m) = r else { panic!("{r:?}") };
        assert!(m.starts_with("MismatchingNumbers"), "{m}");
    });
    assert!(out.twin.is_none());
}

#[test]
fn robots_outside_the_arena_are_refused_with_the_reason() {
    let out = session(options(), |c| {
        c.hello("v2").unwrap();
        let (r, _) = c.init(&[[2.0, 0.0, 0.0]]).unwrap();
        let Reply::Error(m) = r else { panic!("{r:?}") };
        assert!(m.contains("outside the arena"), "{m}");
    });
    assert!(out.twin.is_none());
}

#[test]
fn the_iteration_cap_ends_the_run() {
    let mut o = options();
    o.iteration_cap = Some(10);
    let out = session(o, |c| {
        c.hello("v2").unwrap();
        c.init(&TWO).unwrap();
        for k in 1..=10 {
            assert!(matches!(step(c, k, vec![[0.0, 0.0]; 2]), Reply::Obs(_)));
        }
        let Reply::End(e) = step(c, 11, vec![[0.0, 0.0]; 2]) else {
            panic!("no end")
        };
        assert_eq!(e.reason, "iteration_cap");
        assert!(e.message.starts_with("ExceededDuration"), "{}", e.message);
    });
    assert_eq!(out.ending, Ending::IterationCap { iterations: 11 });
}

#[test]
fn a_silent_script_meets_the_wall_clock_limit() {
    let mut o = options();
    o.wall_clock_limit = Some(Duration::from_millis(300));
    let out = session(o, |c| {
        c.hello("v2").unwrap();
        // Hangs: waits for the twin, which gives up and says so.
        let r = c.recv().unwrap();
        let Some(Reply::End(e)) = r else {
            panic!("{r:?}")
        };
        assert_eq!(e.reason, "wall_clock");
    });
    assert!(matches!(out.ending, Ending::WallClock { .. }));
}

#[test]
fn a_closed_link_is_a_crash() {
    let out = session(options(), |c| {
        c.hello("v2").unwrap();
        c.init(&TWO).unwrap();
        step(c, 1, vec![[0.1, 0.0]; 2]);
        // Dropping the client closes the socket: no BYE.
    });
    assert_eq!(out.ending, Ending::Closed);
    assert_eq!(out.iterations, 1);
}

/// The filter's answer to a barrier request with the octagon equals a
/// dense solve of the same rows by clarabel (no pruning, no clusters).
#[test]
fn barrier_requests_equal_a_dense_solve() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let c8 = 0.2 * (std::f64::consts::PI / 8.0).cos();
    for case in 0..40 {
        let n = 2 + case % 9;
        let points: Vec<[f64; 2]> = (0..n)
            .map(|_| [rng.random_range(-0.6..0.6), rng.random_range(-0.4..0.4)])
            .collect();
        let nominal: Vec<[f64; 2]> = (0..n)
            .map(|_| [rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)])
            .collect();
        let walls = case % 2 == 0;
        let mut faces = [c8; 8];
        if !walls {
            faces[0] = 0.2; // rps V2's first face without walls
        }
        let req = BarrierRequest {
            walls,
            speed_set: true,
            safety_distance_m: 0.1,
            gain: 100.0,
            boundary: [-0.7, 0.7, -0.5, 0.5],
            faces_mps: faces,
            points,
            nominal,
        };
        let got = crate::solve::Solver::default().barrier(&req);
        let mut dense = crate::solve::barrier_qp(&req);
        let nv = dense.n;
        for k in 0..n {
            for (f, b) in faces.iter().enumerate() {
                let (s, c) = (f as f64 * std::f64::consts::FRAC_PI_4).sin_cos();
                let mut row = vec![0.0; nv];
                row[2 * k] = c;
                row[2 * k + 1] = s;
                dense.a.extend(row);
                dense.b.push(*b);
            }
        }
        let want = crate::solve::qp(&dense);
        assert_eq!(got.status, want.status, "case {case}");
        if want.status == crate::protocol::SolveStatus::Solved {
            for (a, b) in got.x.iter().zip(&want.x) {
                assert!((a - b).abs() < 1e-6, "case {case}: {a} vs {b}");
            }
        }
    }
}
