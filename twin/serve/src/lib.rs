//! `twin-serve`: the remotely accessible testbed. Users submit experiments
//! (a testbed-style Python script with its files, or a scene) over HTTP or
//! the web page; each is verified by Monte Carlo simulation, waits in a
//! first-come-first-served queue, runs in the twin (or the mixed world
//! through hwbridge), and its owner downloads the data, the logs, the
//! recordings and the video.
//!
//! ```text
//! POST /api/experiments --validate--> blobs/<id>/upload + row (submitted)
//!   verifier: twin verify --json  --> verification/ (verifying -> queued | rejected | failed)
//!   runner:   twin run --rrd --video --> result/      (queued -> running -> done | failed)
//! GET /api/experiments/{id}[/files/..|/archive|/events]   the web page at /
//! ```
//!
//! Every state change is a row in SQLite (`transitions`); every result is
//! written to a temporary folder and renamed into place; on start the
//! service puts back what a stopped or killed process held.
//!
//! # Layout
//!
//! - [`config`]: the TOML settings, validated once.
//! - [`clock`]: injected time (rate limits, time stamps).
//! - [`db`]: the SQLite file, its pragmas and schema migrations.
//! - [`state`]: the pipeline's states and the transitions allowed.
//! - [`experiments`]: experiment rows, transitions, the queue, recovery.
//! - [`users`]: accounts, API tokens hashed with Argon2id, authentication.
//! - [`ratelimit`]: per-user token buckets for submissions.
//! - [`blobs`]: the blob store on disk, safe names, atomic publishing, zips.
//! - [`submit`]: validation of a submission (fields, script, scene, bundle).
//! - [`verdict`]: the decision on a verification (the testbed's limits).
//! - [`process`]: the workers' child processes (groups, limits, kill).
//! - [`runner`]: the verifier and run workers.
//! - [`service`]: the shared state and the one place transitions are made.
//! - [`http`]: the router, authentication, handlers, the web page.
//! - `client` (feature `client`): a blocking client of the API and a
//!   harness that starts the real `twin serve` (tests and the load bench).

pub mod blobs;
pub mod clock;
pub mod config;
pub mod db;
pub mod error;
pub mod experiments;
pub mod http;
pub mod process;
pub mod ratelimit;
pub mod runner;
pub mod service;
pub mod state;
pub mod submit;
pub mod users;
pub mod verdict;

#[cfg(feature = "client")]
pub mod client;

use std::sync::Arc;

pub use config::{Config, Overrides};
pub use error::ServeError;
pub use service::Service;

/// Runs the service until SIGINT or SIGTERM: opens the data folder (and
/// puts back what a previous process left), starts the workers, listens,
/// and prints `listening on http://ADDR` on stdout once it accepts
/// connections. On a stop, the workers put back what they hold.
pub fn run(config: Config) -> Result<(), ServeError> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("twin-serve")
        .build()
        .map_err(|e| ServeError::io("tokio runtime", e))?;
    let svc = Service::open(config, Arc::new(clock::SystemClock))?;
    if !users::any(&svc.db)? {
        let (user, users::NewToken(token)) =
            users::add(&svc.db, svc.clock.as_ref(), "admin", users::Role::Admin)?;
        println!(
            "created the first user, {} (admin); its token, shown only now:\n  {token}",
            user.name
        );
    }
    let workers = runner::start(&svc);
    let result = rt.block_on(serve(Arc::clone(&svc)));
    svc.stop();
    for w in workers {
        let _ = w.join();
    }
    result
}

async fn serve(svc: Arc<Service>) -> Result<(), ServeError> {
    let addr = svc.config.listen;
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|source| ServeError::Listen { addr, source })?;
    let bound = listener
        .local_addr()
        .map_err(|source| ServeError::Listen { addr, source })?;
    println!("listening on http://{bound}");
    use std::io::Write;
    let _ = std::io::stdout().flush();
    let app = http::router(Arc::clone(&svc));
    let stopping = Arc::clone(&svc);
    axum::serve(listener, app)
        .with_graceful_shutdown(async move {
            stop_signal().await;
            eprintln!("twin serve: stopping");
            stopping.stop();
        })
        .await
        .map_err(|e| ServeError::io("http server", e))
}

async fn stop_signal() {
    use tokio::signal::unix::{SignalKind, signal};
    let (Ok(mut term), Ok(mut int)) = (
        signal(SignalKind::terminate()),
        signal(SignalKind::interrupt()),
    ) else {
        return std::future::pending().await;
    };
    tokio::select! {
        _ = term.recv() => {}
        _ = int.recv() => {}
    }
}
