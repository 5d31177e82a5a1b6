//! `twin verify --slurm` against a real Slurm: a single-node cluster started
//! here (scripts/slurm-cluster.sh: generated munge key, proctrack/linuxproc,
//! task/none, everything in a temporary folder), a 200-run verification in
//! 8 shards whose merge must equal `twin verify` on one machine byte for
//! byte; an array task cancelled with scancel must be seen, resubmitted and
//! the merge still equal; a shard from an edited scene must be refused.
//!
//! Needs root and the packages slurmctld, slurmd, slurm-client and munge
//! (scripts/deps.sh installs them). Without them the test fails, saying so;
//! `TWIN_SKIP_SLURM=1` skips it explicitly.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use twin_tests::{root, scratch, twin_bin};

/// A short scene: 3 robots, 4 s.
const SCENE: &str = r#"name = "slurm3"
duration_s = 4.0
seed = 5
[safety]
enabled = false
[[robots]]
id = 0
pose = [-0.6, 0.0, 0.0]
[[robots]]
id = 1
pose = [0.6, 0.1, 3.14159]
[[robots]]
id = 2
pose = [0.0, -0.5, 1.5708]
[controller.go_to]
goals = [[0.6, 0.0], [-0.6, 0.1], [0.0, 0.5]]
max_speed_mps = 0.15
"#;

mod slurm_cluster;
use slurm_cluster::Cluster;

fn twin_cmd(cluster: &Cluster, cache: &Path, args: &[&str]) -> Command {
    let mut c = cluster.cmd(twin_bin().to_str().unwrap());
    c.current_dir(root())
        .args(args)
        .env("TWIN_CACHE_DIR", cache);
    c
}

fn ok(o: &Output, what: &str) -> String {
    assert!(
        o.status.success(),
        "{what} failed ({}):\n{}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn slurm_verify(scene: &Path, out: &Path) -> Vec<String> {
    [
        "verify",
        scene.to_str().unwrap(),
        "--runs",
        "200",
        "--slurm",
        "--shards",
        "8",
        "--poll-secs",
        "0.5",
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

#[test]
fn slurm_verification_equals_one_machine_survives_scancel_and_refuses_edited_shards() {
    let dir = scratch("slurm");
    let Some(cluster) = Cluster::start(&dir.join("cluster")) else {
        return;
    };
    let cache = dir.join("cache");
    let scene = dir.join("slurm3.toml");
    std::fs::write(&scene, SCENE).unwrap();

    // One machine.
    let local = dir.join("local");
    let o = twin_cmd(
        &cluster,
        &cache,
        &[
            "verify",
            scene.to_str().unwrap(),
            "--runs",
            "200",
            "--out",
            local.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    ok(&o, "twin verify (one machine)");
    let want = std::fs::read(local.join("verification.json")).unwrap();

    // Slurm, 8 shards.
    let t = Instant::now();
    let a = dir.join("slurm-a");
    let args = slurm_verify(&scene, &a);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = twin_cmd(&cluster, &cache, &args).output().unwrap();
    let log = ok(&o, "twin verify --slurm");
    eprintln!("--slurm took {:.1} s:\n{log}", t.elapsed().as_secs_f64());
    assert_eq!(
        std::fs::read(a.join("verification.json")).unwrap(),
        want,
        "the Slurm verification differs from one machine's"
    );
    let script = std::fs::read_to_string(a.join("twin-verify-slurm3.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --job-name=twin-verify-slurm3"));
    assert!(log.contains("8/8 tasks done"), "{log}");

    // A shard from an edited scene does not merge.
    let edited = dir.join("edited.toml");
    std::fs::write(
        &edited,
        SCENE.replace("max_speed_mps = 0.15", "max_speed_mps = 0.14"),
    )
    .unwrap();
    let e = dir.join("edited-shard");
    let o = twin_cmd(
        &cluster,
        &cache,
        &[
            "verify",
            edited.to_str().unwrap(),
            "--runs",
            "200",
            "--shard",
            "3/8",
            "--out",
            e.to_str().unwrap(),
        ],
    )
    .output()
    .unwrap();
    ok(&o, "twin verify --shard 3/8 of the edited scene");
    let mixed = dir.join("mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    for k in 0..8 {
        let name = format!("shard-{k}-of-8.json");
        let from = if k == 3 { e.join(&name) } else { a.join(&name) };
        std::fs::copy(from, mixed.join(&name)).unwrap();
    }
    let o = twin_cmd(
        &cluster,
        &cache,
        &["verify", "merge", mixed.to_str().unwrap()],
    )
    .output()
    .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a shard of an edited scene was merged");
    assert!(
        err.contains("shard-3-of-8.json") && err.contains("content"),
        "the refusal does not name the shard and its content: {err}"
    );

    // The same edited shard planted in a --slurm output folder is replaced,
    // and an array task cancelled with scancel is resubmitted; the merge
    // still equals one machine's.
    let b = dir.join("slurm-b");
    std::fs::create_dir_all(&b).unwrap();
    std::fs::copy(e.join("shard-3-of-8.json"), b.join("shard-3-of-8.json")).unwrap();
    let args = slurm_verify(&scene, &b);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let child = twin_cmd(&cluster, &cache, &args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Cancel the last task as soon as squeue lists it (with 8 tasks on a
    // few CPUs it is still pending or just started).
    let deadline = Instant::now() + Duration::from_secs(60);
    let cancelled = loop {
        assert!(
            Instant::now() < deadline,
            "the array never showed in squeue"
        );
        let q = cluster
            .cmd("squeue")
            .args([
                "--noheader",
                "--array",
                "--states=all",
                "--format=%F|%K|%T|%j",
            ])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&q.stdout).into_owned();
        let job = text.lines().find_map(|l| {
            let f: Vec<&str> = l.trim().split('|').collect();
            (f.len() == 4 && f[1] == "7" && f[3] == "twin-verify-slurm3" && f[2] != "COMPLETED")
                .then(|| f[0].to_string())
        });
        // Only a job of this run: the first array's tasks are all completed.
        if let Some(job) = job {
            let s = cluster
                .cmd("scancel")
                .arg(format!("{job}_7"))
                .status()
                .unwrap();
            assert!(s.success(), "scancel failed");
            break job;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let o = child.wait_with_output().unwrap();
    let log = ok(&o, "twin verify --slurm with a task cancelled");
    eprintln!("cancelled {cancelled}_7:\n{log}");
    assert!(
        log.contains("removed a stale output of task 3"),
        "the edited shard was not replaced: {log}"
    );
    assert!(
        log.contains("task 7 ") && log.contains("resubmitting"),
        "the cancelled task was not resubmitted: {log}"
    );
    assert_eq!(
        std::fs::read(b.join("verification.json")).unwrap(),
        want,
        "after a cancelled task, the Slurm verification differs from one machine's"
    );
    drop(cluster);
    let _ = std::fs::remove_dir_all(&dir);
}
