//! Same scene and seed, same run, bit for bit: golden digests of a fixed
//! scene with noise, collisions and walls, with the barriers off and with
//! each barrier profile on (the digest covers observed poses, nominal and
//! safe commands, the filter's status and contacts).
//!
//! If a deliberate change to the simulation changes the digest, re-bless it
//! with `TWIN_BLESS=1 cargo test --release -p twin-core --test determinism`
//! and say why in the commit.

use twin_core::control::ControllerRegistry;
use twin_core::digest::RunDigest;
use twin_core::pipeline::Twin;
use twin_core::scene::Scene;

const SCENE: &str = r#"
duration_s = 10.0
seed = 7
[safety]
enabled = false
[noise]
observation_std = [0.002, 0.002, 0.01]
velocity_std_frac = [0.05, 0.05]
gap_std = [0.02, 0.02, 0.02]
initial_position_std_m = 0.01
[[obstacles]]
segment = [[0.0, -0.4], [0.0, 0.4]]
[[robots]]
id = 0
pose = [-1.0, 0.0, 0.0]
[[robots]]
id = 1
pose = [1.0, 0.05, 3.14]
[[robots]]
id = 2
pose = [0.5, 0.6, -1.57]
[[robots]]
id = 3
pose = [-0.5, -0.6, 1.57]
[controller.go_to]
goals = [[1.0, 0.0], [-1.0, 0.0], [0.5, -0.9], [1.55, 0.95]]
"#;

/// The scene with its `[safety]` table replaced.
fn scene(safety: &str) -> Scene {
    let text = SCENE.replace("[safety]\nenabled = false", safety);
    Scene::parse(&text, "golden.toml").unwrap()
}

fn digest(scene: &Scene, seed: u64) -> String {
    let mut twin = Twin::new(scene, &ControllerRegistry::builtin(), seed).unwrap();
    let mut d = RunDigest::default();
    twin.run(|r| d.add(r));
    d.hex()
}

#[test]
fn same_seed_same_digest_and_golden() {
    check(&scene("[safety]\nenabled = false"), "determinism.digest");
}

#[test]
fn with_barriers_same_seed_same_digest_and_golden() {
    check(
        &scene("[safety]\nprofile = \"paper\""),
        "determinism-paper.digest",
    );
    check(
        &scene("[safety]\nprofile = \"rps\""),
        "determinism-rps.digest",
    );
}

fn check(scene: &Scene, file: &str) {
    let a = digest(scene, 7);
    assert_eq!(
        a,
        digest(scene, 7),
        "two runs of the same scene and seed differ"
    );
    assert_ne!(a, digest(scene, 8), "the seed does not change the run");
    let golden = format!("{}/tests/golden/{file}", env!("CARGO_MANIFEST_DIR"));
    if std::env::var_os("TWIN_BLESS").is_some() {
        std::fs::write(&golden, format!("{a}\n")).unwrap();
    }
    let want = std::fs::read_to_string(&golden).expect("golden digest (bless with TWIN_BLESS=1)");
    assert_eq!(
        a,
        want.trim(),
        "the run changed; if deliberate, re-bless (see the file's docs)"
    );
}
