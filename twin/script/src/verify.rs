//! Monte Carlo verification of a script: the script run many times under
//! the world's noise model, each run in its own process with its own seed,
//! aggregated as `twin verify` aggregates a scene's runs.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use twin_core::noise::derive_seed;
use twin_core::pipeline::RunSummary;
use twin_core::scene::Scene;
use twin_core::verify::{Basis, RunRow, Verification, VerifyOptions, aggregate_rows};

use crate::child::{ScriptJob, run};
use crate::session::{Quiet, describe};

/// Runs `job` `options.runs` times (run `k` with the seed
/// `derive_seed(job.options.seed, k)`, barriers as `options.barriers`) on
/// `options.jobs` workers. `hash` names the experiment's content (its
/// certificate). A run that does not end normally fails the verification
/// with its reason.
pub fn verify(
    job: &ScriptJob,
    hash: &str,
    options: &VerifyOptions,
    on_run: &(dyn Fn(usize) + Sync),
) -> Result<Verification, String> {
    let (basis, rows) = verify_runs(job, hash, options, 0..options.runs.max(1), on_run)?;
    Ok(aggregate_rows(&basis, options.barriers, &rows))
}

/// Makes the runs `indices` of a verification of `job` (a shard of it), in
/// index order, with what their aggregate needs of the experiment.
pub fn verify_runs(
    job: &ScriptJob,
    hash: &str,
    options: &VerifyOptions,
    indices: std::ops::Range<usize>,
    on_run: &(dyn Fn(usize) + Sync),
) -> Result<(Basis, Vec<RunRow>), String> {
    let runs = indices.len();
    let base = job.options.seed;
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    type Slot = Option<Result<(Scene, RunSummary), String>>;
    let results: Mutex<Vec<Slot>> = Mutex::new((0..runs).map(|_| None).collect());
    let cpus = crate::child::allowed_cpus();
    std::thread::scope(|s| {
        for worker in 0..options.jobs.clamp(1, runs) {
            let cpu = (!cpus.is_empty()).then(|| cpus[worker % cpus.len()]);
            let (next, done, results) = (&next, &done, &results);
            s.spawn(move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= runs {
                        break;
                    }
                    let k = indices.start + i;
                    let mut one = job.clone();
                    one.options.seed = derive_seed(base, k as u64);
                    one.options.barriers = Some(options.barriers);
                    one.log_path = None;
                    one.data_dir = None;
                    one.cpu = cpu;
                    let result = run_one(&one).map_err(|e| format!("run {k}: {e}"));
                    results.lock().expect("no worker panicked")[i] = Some(result);
                    on_run(done.fetch_add(1, Ordering::Relaxed) + 1);
                }
            });
        }
    });
    let mut rows = Vec::with_capacity(runs);
    let mut scene: Option<Scene> = None;
    for (i, r) in results
        .into_inner()
        .expect("no worker panicked")
        .into_iter()
        .enumerate()
    {
        let (s, summary) = r.expect("every run ran")?;
        if let Some(first) = &scene
            && first.robots.len() != s.robots.len()
        {
            return Err(format!(
                "the script created {} robots in one run and {} in another: a verification needs the same robots every run",
                first.robots.len(),
                s.robots.len()
            ));
        }
        scene.get_or_insert(s);
        rows.push(RunRow::of(indices.start + i, &summary));
    }
    let scene = scene.ok_or("a shard without runs")?;
    let mut basis = Basis::of(&scene);
    basis.name.clone_from(&job.options.name);
    basis.content_hash = hash.to_string();
    basis.seed = base;
    basis.api = job.options.api;
    Ok((basis, rows))
}

fn run_one(job: &ScriptJob) -> Result<(Scene, RunSummary), String> {
    let out = run(job, &mut Quiet).map_err(|e| e.to_string())?;
    let o = out.outcome;
    if !o.ending.is_normal() || out.exit.code != Some(0) {
        return Err(format!("{} ({})", describe(&o.ending), out.exit.describe()));
    }
    match (o.scene, o.twin) {
        (Some(scene), Some(twin)) => Ok((scene, twin.summary())),
        _ => Err("the script never created its Robotarium".into()),
    }
}
