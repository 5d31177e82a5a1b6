//! The web page in a real headless browser (Debian's Chromium, driven by
//! chromedriver over WebDriver with `fantoccini`): log in with a token,
//! upload a script and its extra file, watch it reach done, play the video
//! in the page and read the rendered summary. The results page's screenshot
//! is kept at `<target>/serve-artifacts/results-page.png`.

#[path = "common.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::*;
use fantoccini::{ClientBuilder, Locator};
use serde_json::{Value, json};

fn which(names: &[&str]) -> Option<PathBuf> {
    names.iter().find_map(|n| {
        std::env::var_os("PATH").and_then(|p| {
            std::env::split_paths(&p)
                .map(|d| d.join(n))
                .find(|c| c.is_file())
        })
    })
}

struct Driver(Child);

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// chromedriver on a free port; returns it and its URL.
fn chromedriver(log: &Path) -> (Driver, String) {
    let bin = which(&["chromedriver"]).expect(
        "no chromedriver on PATH: scripts/deps.sh installs Debian's chromium and chromium-driver",
    );
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let child = Command::new(bin)
        .arg(format!("--port={port}"))
        .arg(format!("--log-path={}", log.display()))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let driver = Driver(child);
    let t = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "chromedriver did not listen"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    (driver, format!("http://127.0.0.1:{port}"))
}

/// Where test artifacts go: `<target>/serve-artifacts`.
fn artifacts() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    // <target>/<profile>/deps/<test>
    let target = exe.ancestors().nth(3).unwrap().to_path_buf();
    let d = target.join("serve-artifacts");
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn log_in_upload_watch_play_and_read_the_summary() {
    let s = TestServer::start("serve-browser", "workers = 1\nverifiers = 1\n");
    // The upload's files, as a user has them on disk.
    let files = s.dir.join("my-experiment");
    std::fs::create_dir_all(&files).unwrap();
    let main = files.join("serve_experiment.py");
    std::fs::write(&main, script("serve_experiment.py")).unwrap();
    let goals = files.join("goals.csv");
    std::fs::write(&goals, script("serve_goals.csv")).unwrap();

    let (_driver, driver_url) = chromedriver(&s.dir.join("chromedriver.log"));
    let profile = s.dir.join("chromium-profile");
    let binary =
        which(&["chromium", "chromium-browser"]).expect("no chromium on PATH (scripts/deps.sh)");
    let caps = json!({
        "browserName": "chrome",
        "goog:chromeOptions": {
            "binary": binary,
            "args": [
                "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--disable-dev-shm-usage", "--autoplay-policy=no-user-gesture-required",
                "--window-size=1280,1700", format!("--user-data-dir={}", profile.display()),
            ]
        }
    });
    let caps = match caps {
        Value::Object(m) => m,
        _ => unreachable!(),
    };
    let connector = hyper_util::client::legacy::connect::HttpConnector::new();
    let c = ClientBuilder::new(connector)
        .capabilities(caps)
        .connect(&driver_url)
        .await
        .expect("a WebDriver session with Chromium");

    let result = async {
        c.goto(&s.process.url).await?;
        // Log in.
        c.find(Locator::Id("token"))
            .await?
            .send_keys(&s.alice)
            .await?;
        c.find(Locator::Id("login-button")).await?.click().await?;
        c.wait()
            .at_most(Duration::from_secs(30))
            .for_element(Locator::Css("#whoami:not([hidden])"))
            .await?;
        let who = c.find(Locator::Id("user-name")).await?.text().await?;
        assert_eq!(who, "alice");
        // Upload the script, its extra file and its declarations.
        c.find(Locator::Id("main-file"))
            .await?
            .send_keys(main.to_str().unwrap())
            .await?;
        c.find(Locator::Id("extra-files"))
            .await?
            .send_keys(goals.to_str().unwrap())
            .await?;
        let robots = c.find(Locator::Id("robots")).await?;
        robots.clear().await?;
        robots.send_keys("3").await?;
        let duration = c.find(Locator::Id("duration")).await?;
        duration.clear().await?;
        duration.send_keys("10").await?;
        c.find(Locator::Id("submit-button")).await?.click().await?;
        // The page follows it live to done.
        let t = Instant::now();
        let mut seen = Vec::new();
        loop {
            let state = c
                .execute(
                    "return document.getElementById('detail-state').textContent",
                    vec![],
                )
                .await?;
            let state = state.as_str().unwrap_or("").to_string();
            if seen.last() != Some(&state) {
                seen.push(state.clone());
            }
            if ["done", "failed", "rejected", "cancelled"].contains(&state.as_str()) {
                break;
            }
            assert!(
                t.elapsed() < Duration::from_secs(900),
                "still {state}: {}",
                s.log()
            );
            tokio::time::sleep(Duration::from_millis(200)).await;
        }
        assert_eq!(
            seen.last().map(String::as_str),
            Some("done"),
            "{seen:?}\n{}",
            s.log()
        );
        assert!(seen.len() >= 2, "the page saw the state change: {seen:?}");
        // Let the page load the video, then play it.
        c.wait()
            .at_most(Duration::from_secs(30))
            .for_element(Locator::Css("#video:not([hidden])"))
            .await?;
        let played = c
            .execute_async(
                "const done = arguments[arguments.length - 1];
                 const v = document.getElementById('video');
                 v.muted = true;
                 v.play().then(() => setTimeout(() => done({t: v.currentTime, paused: v.paused,
                     w: v.videoWidth, h: v.videoHeight, d: v.duration}), 2000))
                  .catch(e => done({error: String(e), code: v.error && v.error.code}));",
                vec![],
            )
            .await?;
        assert!(
            played["error"].is_null(),
            "the video does not play: {played}"
        );
        assert!(played["t"].as_f64().unwrap() > 0.2, "{played}");
        assert_eq!(played["paused"], false, "{played}");
        assert_eq!(
            (played["w"].as_u64(), played["h"].as_u64()),
            (Some(1280), Some(720)),
            "{played}"
        );
        // The summary: damage, S, each s_i, the checks.
        let summary = c.find(Locator::Id("summary")).await?.text().await?;
        for words in [
            "damage D (J)",
            "safety S",
            "outside boundaries (steps)",
            "too close (steps)",
            "s_i",
        ] {
            assert!(summary.contains(words), "{words:?} not in {summary}");
        }
        let rows = c.find_all(Locator::Css("#summary table.robots tr")).await?;
        assert_eq!(rows.len(), 4, "a header and one row per robot");
        let files = c.find(Locator::Id("files")).await?.text().await?;
        for f in [
            "result/run.mp4",
            "result/run.mcap",
            "result/summary.json",
            "result/log.txt",
            "upload/goals.csv",
        ] {
            assert!(files.contains(f), "{f} not listed: {files}");
        }
        // Pause at a frame with robots on it for the picture.
        c.execute(
            "const v = document.getElementById('video'); v.pause(); v.currentTime = 2.0;",
            vec![],
        )
        .await?;
        tokio::time::sleep(Duration::from_millis(800)).await;
        let png = c.screenshot().await?;
        Ok::<Vec<u8>, fantoccini::error::CmdError>(png)
    }
    .await;
    let png = match result {
        Ok(png) => png,
        Err(e) => {
            let _ = std::fs::write(
                artifacts().join("results-page-failed.png"),
                c.screenshot().await.unwrap_or_default(),
            );
            panic!("{e}\nserver log:\n{}", s.log());
        }
    };
    c.close().await.unwrap();
    assert!(png.starts_with(b"\x89PNG"), "a PNG screenshot");
    let shot = artifacts().join("results-page.png");
    std::fs::write(&shot, &png).unwrap();
    eprintln!("screenshot of the results page: {}", shot.display());
}
