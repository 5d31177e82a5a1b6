//! The sense stage beyond the camera: `[network]` neighbour sets and the
//! `[sensors]` distance sensors, as a controller sees them, and their scene
//! errors.

use std::sync::{Arc, Mutex};

use twin_core::control::{Commands, Controller, Observation};
use twin_core::pipeline::Twin;
use twin_core::scene::{Network, Scene};
use twin_core::sensors::{DISTANCE_SENSOR_LAYOUT, DISTANCE_SENSORS, DistanceSensors};

/// What the probe saw at each step.
#[derive(Default)]
struct Seen {
    neighbours: Vec<Vec<Vec<usize>>>,
    distances: Vec<Vec<[f64; DISTANCE_SENSORS]>>,
}

/// Stands still and remembers its observations.
struct Probe(Arc<Mutex<Seen>>);

impl Controller for Probe {
    fn command(&mut self, obs: &Observation<'_>) -> Commands {
        let mut s = self.0.lock().unwrap();
        s.neighbours.push(obs.neighbours.to_vec());
        s.distances.push(obs.distances_m.to_vec());
        Commands::unicycle(vec![[0.0, 0.0]; obs.poses.len()])
    }
}

fn scene(robots: &[[f64; 3]], extra: &str) -> String {
    let mut s = String::from(
        "duration_s = 0.1\nseed = 3\n[noise]\nenabled = false\n[safety]\nenabled = false\n",
    );
    for (i, p) in robots.iter().enumerate() {
        s += &format!(
            "[[robots]]\nid = {}\npose = [{}, {}, {}]\n",
            10 + i,
            p[0],
            p[1],
            p[2]
        );
    }
    s += "[controller.constant]\ncommands = [";
    s += &vec!["[0.0, 0.0]"; robots.len()].join(", ");
    s += "]\n";
    s + extra
}

fn observe(src: &str, steps: usize) -> Seen {
    let scene = Scene::parse(src, "senses.toml").unwrap_or_else(|e| panic!("{e}"));
    let seen = Arc::new(Mutex::new(Seen::default()));
    let mut twin =
        Twin::with_controller(&scene, Box::new(Probe(seen.clone())), scene.seed).unwrap();
    for _ in 0..steps {
        twin.step();
    }
    drop(twin);
    Arc::try_unwrap(seen).ok().unwrap().into_inner().unwrap()
}

const ROW: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [0.3, 0.0, 0.0],
    [0.6, 0.0, 0.0],
    [0.9, 0.0, 0.0],
];

#[test]
fn network_kinds_give_their_neighbours() {
    let n = |extra: &str| observe(&scene(&ROW, extra), 1).neighbours.remove(0);
    assert_eq!(
        n(""),
        vec![Vec::<usize>::new(); 4],
        "no network: no neighbours"
    );
    assert_eq!(n("[network]\ngraph = \"complete\"\n")[1], vec![0, 2, 3]);
    assert_eq!(n("[network]\ngraph = \"cycle\"\n")[0], vec![1, 3]);
    assert_eq!(
        n("[network]\ngraph = \"line\"\n"),
        vec![vec![1], vec![0, 2], vec![1, 3], vec![2]]
    );
    let disk = n("[network]\ngraph = \"delta_disk\"\nradius_m = 0.35\n");
    assert_eq!(disk, vec![vec![1], vec![0, 2], vec![1, 3], vec![2]]);
    // Edges name robot ids (10..13), neighbours are scene indices.
    let e = n("[network]\ngraph = \"edges\"\nedges = [[10, 13], [11, 12]]\n");
    assert_eq!(e, vec![vec![3], vec![2], vec![1], vec![0]]);
    let r = n("[network]\ngraph = \"random\"\nextra_edges = 1\nseed = 5\n");
    assert_eq!(
        r.iter().map(Vec::len).sum::<usize>(),
        2 * (3 + 1),
        "a tree plus one edge"
    );
    assert_eq!(
        r,
        n("[network]\ngraph = \"random\"\nextra_edges = 1\nseed = 5\n")
    );
}

#[test]
fn network_mistakes_are_located() {
    let err = |extra: &str| Scene::parse(&scene(&ROW[..2], extra), "bad.toml").unwrap_err();
    let e = err("[network]\ngraph = \"cycle\"\n");
    assert!(e.message.contains("at least 3 robots"), "{e}");
    let e = err("[network]\ngraph = \"complete\"\nradius_m = 0.3\n");
    assert_eq!(e.field, "network.radius_m", "{e}");
    assert!(
        e.message.contains("does not apply to a `complete` graph"),
        "{e}"
    );
    let e = err("[network]\ngraph = \"delta_disk\"\n");
    assert!(e.message.contains("needs `radius_m`"), "{e}");
    let e = err("[network]\ngraph = \"edges\"\nedges = [[10, 99]]\n");
    assert_eq!(e.field, "network.edges", "{e}");
    assert!(e.message.contains("robot 99"), "{e}");
    let e = err("[network]\ngraph = \"star\"\n");
    assert_eq!(e.field, "network.graph", "{e}");
    let e = err("[network]\ngraph = \"delta_disk\"\nradius_m = -1.0\n");
    assert!(e.message.contains("greater than 0"), "{e}");
    let e = err("[sensors]\ndropout_prob = 1.5\n");
    assert_eq!(e.field, "sensors.dropout_prob", "{e}");
    let e = err("[sensors]\nrange = 1.0\n");
    assert!(e.message.contains("unknown field `range`"), "{e}");
}

/// Readings without noise: rays hit walls, robots and obstacles where the
/// geometry says.
#[test]
fn exact_readings_by_hand() {
    // Robot 0 at (0.5, 0) facing +x; robot 1 at (-0.5, 0) facing +y; a post
    // of radius 0.05 at (-0.5, 0.5).
    let extra = "[sensors]\n[[obstacles]]\npoint = [-0.5, 0.5]\nradius_m = 0.05\n";
    let robots = [[0.5, 0.0, 0.0], [-0.5, 0.0, std::f64::consts::FRAC_PI_2]];
    let seen = observe(&scene(&robots, extra), 1);
    let d = &seen.distances[0];
    assert_eq!(d.len(), 2);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-5;
    // Robot 0's forward sensor (at x + 0.05) sees the wall at x = 1.6.
    assert!(close(d[0][3], 1.6 - 0.55), "{:?}", d[0]);
    // Its side sensors (0.06 m to each side) see the walls at y = +-1.
    assert!(
        close(d[0][1], 1.0 - 0.06) && close(d[0][5], 1.0 - 0.06),
        "{:?}",
        d[0]
    );
    // Its backward sensors, at (x - 0.04, +-0.04), see robot 1's disc
    // (radius 0.055) off its centre line.
    let want = 0.46 + 0.5 - (0.055f64 * 0.055 - 0.04 * 0.04).sqrt();
    assert!(close(d[0][0], want) && close(d[0][6], want), "{:?}", d[0]);
    // Robot 1's forward sensor (at y = 0.05) sees the post at 0.45 - 0.05.
    assert!(close(d[1][3], 0.4), "{:?}", d[1]);
    // Its left sensor (at x = -0.56, looking along -x) sees the wall at -1.6.
    assert!(close(d[1][1], 1.6 - 0.56), "{:?}", d[1]);
    // Its right sensor (at x = -0.44, looking along +x) sees robot 0.
    assert!(close(d[1][5], 0.5 - 0.055 + 0.44), "{:?}", d[1]);
}

#[test]
fn out_of_range_is_nan_and_sensors_off_is_empty() {
    // No walls, nothing around: every reading is NaN.
    let extra = "[sensors]\n[arena]\nwalls = false\n";
    let seen = observe(&scene(&[[0.0, 0.0, 0.0]], extra), 1);
    assert!(seen.distances[0][0].iter().all(|d| d.is_nan()));
    let off = observe(
        &scene(&[[0.0, 0.0, 0.0]], "[sensors]\nenabled = false\n"),
        1,
    );
    assert!(off.distances[0].is_empty());
    assert!(observe(&scene(&[[0.0, 0.0, 0.0]], ""), 1).distances[0].is_empty());
}

#[test]
fn noisy_readings_have_the_rps_rates_and_are_seeded() {
    // Facing a wall 0.55 m ahead for 3000 steps with rps V2's noise.
    let src = scene(&[[1.0, 0.0, 0.0]], "[sensors]\n").replace("[noise]\nenabled = false\n", "");
    let src = src.replace("duration_s = 0.1", "duration_s = 100.0");
    let seen = observe(&src, 3000);
    let forward: Vec<f64> = seen.distances.iter().map(|d| d[0][3]).collect();
    let dropped = forward.iter().filter(|d| d.is_nan()).count() as f64 / 3000.0;
    assert!((dropped - 0.035).abs() < 0.012, "dropout rate {dropped}");
    // Readings within 4 sigma (3 % of 0.55 m, plus the camera-free pose
    // noise of the start) are the noisy ones; the rest are outliers.
    let good: Vec<f64> = forward
        .iter()
        .copied()
        .filter(|d| (d - 0.55).abs() < 0.07)
        .collect();
    let outliers = (forward.len() - good.len()) as f64 / 3000.0 - dropped;
    assert!(
        outliers > 0.004 && outliers < 0.025,
        "outlier rate {outliers}"
    );
    let mean = good.iter().sum::<f64>() / good.len() as f64;
    let std = (good.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / good.len() as f64).sqrt();
    assert!((std - 0.03 * 0.55).abs() < 0.004, "std {std}");
    let again = observe(&src, 50);
    for (a, b) in again.distances.iter().zip(&seen.distances) {
        assert_eq!(
            format!("{a:?}"),
            format!("{b:?}"),
            "same seed, same readings"
        );
    }
}

#[test]
fn layout_is_rps_v2() {
    assert_eq!(DISTANCE_SENSOR_LAYOUT[3], [0.05, 0.0, 0.0]);
    assert_eq!(DISTANCE_SENSOR_LAYOUT.len(), 7);
    let s = Scene::parse(&scene(&ROW, "[sensors]\n"), "x.toml").unwrap();
    assert!(s.sensors.enabled && s.sensors.range_m == 1.2 && s.sensors.dropout_prob == 0.0);
    assert_eq!(s.network, Network::None);
    let sensors = DistanceSensors::new(&s, &s.model, 1);
    // Robot 0 sees robot 1 ahead: 0.3 - 0.05 - 0.055.
    let poses: Vec<[f64; 3]> = ROW.to_vec();
    let d = sensors.true_distance_m(&poses, 0, 3).unwrap();
    assert!((d - 0.195).abs() < 1e-5, "{d}");
}
