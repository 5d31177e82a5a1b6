//! `twin serve`'s doors, each tried against the real binary: no token, a
//! wrong token, another user's experiment, file names with `../` (in the
//! form, in a bundle, in a download path), an oversized upload, a request
//! over the body limit, a zip bomb, a flood of submissions, a forged
//! cookie request. Each is refused with the right status and nothing is
//! written outside the store (nor left inside it).

#[path = "common.rs"]
mod common;

use std::io::{Read, Write};

use common::*;
use serde_json::Value;

const LIMITS: &str = "[limits]\nmax_file_bytes = 1048576\nmax_request_bytes = 4194304\nmax_bundle_bytes = 2097152\nsubmission_burst = 100\nsubmissions_per_minute = 600\n";

/// Files under the scratch folder, but the server's own changing ones.
fn outside_files(s: &TestServer) -> Vec<String> {
    tree(&s.dir)
        .into_iter()
        .filter(|p| !p.starts_with("data/twin-serve.sqlite") && p != "server.log")
        .collect()
}

fn assert_refused(r: &Reply, status: u16, field: Option<&str>) {
    assert_eq!(r.status, status, "{}", r.text());
    let v = r.json();
    assert!(
        v["message"].as_str().is_some_and(|m| !m.is_empty()),
        "{}",
        r.text()
    );
    if let Some(f) = field {
        assert_eq!(v["field"], f, "{}", r.text());
    }
}

#[test]
fn every_door_is_locked() {
    let s = TestServer::start("serve-security", &format!("verifiers = 1\n{LIMITS}"));
    let alice = s.client(&s.alice);
    let bob = s.client(&s.bob);
    let root = s.client(&s.root);
    let scene = tiny_scene(1, 1.0, true);
    let id = submit(&alice, &scene_form(&scene));

    // No token, a malformed one, a wrong secret for a real id, garbage.
    let anon = s.anonymous();
    let r = anon.get("/api/experiments").unwrap();
    assert_refused(&r, 401, None);
    assert!(
        r.header("www-authenticate")
            .is_some_and(|h| h.starts_with("Bearer"))
    );
    assert_refused(&anon.submit(&scene_form(&scene)).unwrap(), 401, None);
    assert_refused(
        &anon
            .get(&format!("/api/experiments/{id}/files/settings.json"))
            .unwrap(),
        401,
        None,
    );
    let forged = format!("{}{}", &s.alice[..s.alice.len() - 4], "0000");
    for bad in [
        forged.as_str(),
        "twin_0123456789abcdef_00",
        "Bearer",
        "nonsense",
    ] {
        let c = s.client(bad);
        assert_refused(&c.get("/api/experiments").unwrap(), 401, None);
        assert_refused(&c.submit(&scene_form(&scene)).unwrap(), 401, None);
    }
    assert_refused(
        &anon
            .post_json("/api/login", &serde_json::json!({"token": forged}), &[])
            .unwrap(),
        401,
        None,
    );

    // Another user's experiment: not found, whatever is asked of it.
    for path in [
        format!("/api/experiments/{id}"),
        format!("/api/experiments/{id}/files"),
        format!("/api/experiments/{id}/files/settings.json"),
        format!("/api/experiments/{id}/archive"),
        format!("/api/experiments/{id}/events"),
    ] {
        assert_refused(&bob.get(&path).unwrap(), 404, None);
    }
    assert_refused(
        &bob.post_json(&format!("/api/experiments/{id}/cancel"), &Value::Null, &[])
            .unwrap(),
        404,
        None,
    );
    let mine = bob.get("/api/experiments").unwrap().json();
    assert_eq!(mine["experiments"], serde_json::json!([]));
    // The admin sees it, and the queue; users do not see the queue.
    assert_eq!(
        root.get(&format!("/api/experiments/{id}")).unwrap().status,
        200
    );
    assert_eq!(root.get("/api/queue").unwrap().status, 200);
    assert_refused(&alice.get("/api/queue").unwrap(), 403, None);

    // The one accepted experiment finishes first, so that every file
    // written after this point would be the attacks' doing.
    let done = wait_final(&s, &alice, &id, 180);
    assert_eq!(done["state"], "done", "{done}");
    let before = outside_files(&s);
    let evil = b"open('/tmp/pwned', 'w')\n".to_vec();
    // File names with folders in them, in every field that takes a file.
    for (parts, field) in [
        (script_form("../evil.py", &evil, 1, 5.0, &[]), "script"),
        (script_form("..", &evil, 1, 5.0, &[]), "script"),
        (script_form("/etc/evil.py", &evil, 1, 5.0, &[]), "script"),
        (
            script_form(
                "ok.py",
                b"print(1)\n",
                1,
                5.0,
                &[Part::file("files", "../../evil.txt", b"x".to_vec())],
            ),
            "files",
        ),
        (
            script_form(
                "ok.py",
                b"print(1)\n",
                1,
                5.0,
                &[Part::file("files", "sub\\evil.txt", b"x".to_vec())],
            ),
            "files",
        ),
        (
            vec![Part::file(
                "scene",
                "../evil.toml",
                scene.as_bytes().to_vec(),
            )],
            "scene",
        ),
    ] {
        assert_refused(&alice.submit(&parts).unwrap(), 400, Some(field));
    }
    // ... and in a bundle.
    let bundle = zip_of(&[("../evil.txt", b"x".as_slice())]);
    assert_refused(
        &alice
            .submit(&script_form(
                "ok.py",
                b"print(1)\n",
                1,
                5.0,
                &[Part::file("bundle", "b.zip", bundle)],
            ))
            .unwrap(),
        400,
        Some("bundle"),
    );
    // A download path that climbs out.
    for p in [
        "files/../../twin-serve.sqlite",
        "files/%2e%2e/%2e%2e/twin-serve.sqlite",
        "files/upload/..%2f..%2fsettings.json",
        "files/work",
    ] {
        let r = alice.get(&format!("/api/experiments/{id}/{p}")).unwrap();
        assert!(
            r.status == 404 || r.status == 400,
            "{p}: {} {}",
            r.status,
            r.text()
        );
        assert!(!r.body.starts_with(b"SQLite"), "{p} gave the database");
    }

    // One file over the 1 MiB a file: 413, the rest of the request read.
    let big = vec![b'#'; (1 << 20) + 1];
    assert_refused(
        &alice
            .submit(&script_form("big.py", &big, 1, 5.0, &[]))
            .unwrap(),
        413,
        Some("script"),
    );
    assert_refused(
        &alice
            .submit(&script_form(
                "ok.py",
                b"print(1)\n",
                1,
                5.0,
                &[Part::file("files", "huge.bin", big.clone())],
            ))
            .unwrap(),
        413,
        Some("files"),
    );
    // A zip bomb: 64 MiB of zeros in 64 KiB.
    let bomb = zip_of(&[("zeros.bin", vec![0u8; 64 << 20].as_slice())]);
    assert!(bomb.len() < 1 << 20, "{}", bomb.len());
    assert_refused(
        &alice
            .submit(&script_form(
                "ok.py",
                b"print(1)\n",
                1,
                5.0,
                &[Part::file("bundle", "bomb.zip", bomb)],
            ))
            .unwrap(),
        413,
        Some("bundle"),
    );
    // A request over the 4 MiB limit, refused on its Content-Length before
    // any of it is sent.
    let addr = s.process.url.trim_start_matches("http://").to_string();
    let mut tcp = std::net::TcpStream::connect(&addr).unwrap();
    write!(
        tcp,
        "POST /api/experiments HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {}\r\nContent-Type: multipart/form-data; boundary=x\r\nContent-Length: {}\r\n\r\n",
        s.alice,
        100u64 << 20
    )
    .unwrap();
    tcp.set_read_timeout(Some(std::time::Duration::from_secs(30)))
        .unwrap();
    let mut head = vec![0u8; 4096];
    let n = tcp.read(&mut head).unwrap();
    let head = String::from_utf8_lossy(&head[..n]);
    assert!(head.starts_with("HTTP/1.1 413"), "{head}");
    // A cookie alone does not change anything (no cross-site forgery).
    let cookie = format!("twin_token={}", s.alice);
    let r = anon
        .post_json(
            &format!("/api/experiments/{id}/cancel"),
            &Value::Null,
            &[("Cookie", &cookie)],
        )
        .unwrap();
    assert_refused(&r, 403, None);
    assert_eq!(
        anon.get_with("/api/me", &[("Cookie", &cookie)])
            .unwrap()
            .status,
        200
    );

    // Nothing was written: no new file anywhere under the scratch folder,
    // none in the staging area, no new experiment, no /tmp/pwned.
    assert_eq!(outside_files(&s), before);
    assert_eq!(tree(&s.data().join("staging")), Vec::<String>::new());
    let all = root.get("/api/experiments").unwrap().json();
    assert_eq!(all["experiments"].as_array().unwrap().len(), 1);
    assert!(!std::path::Path::new("/tmp/pwned").exists());
    assert!(!s.dir.parent().unwrap().join("evil.txt").exists());
}

#[test]
fn submissions_are_rate_limited_per_user() {
    let s = TestServer::start(
        "serve-rate",
        "[limits]\nsubmission_burst = 3\nsubmissions_per_minute = 1\n",
    );
    let alice = s.client(&s.alice);
    let scene = scene_form(&tiny_scene(1, 1.0, true));
    for _ in 0..3 {
        submit(&alice, &scene);
    }
    let r = alice.submit(&scene).unwrap();
    assert_refused(&r, 429, None);
    let wait: u64 = r.header("retry-after").unwrap().parse().unwrap();
    assert!((1..=60).contains(&wait), "{wait}");
    // Bob has his own allowance.
    submit(&s.client(&s.bob), &scene);
}

/// A zip of `entries` (deflated), written by Python's zipfile with the
/// names exactly as given.
fn zip_of(entries: &[(&str, &[u8])]) -> Vec<u8> {
    let dir = std::env::temp_dir().join(format!("twin-serve-zip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut args: Vec<std::ffi::OsString> = vec![
        "-c".into(),
        "import zipfile, sys\n\
         out = sys.argv[1]; pairs = sys.argv[2:]\n\
         with zipfile.ZipFile(out, 'w', zipfile.ZIP_DEFLATED) as z:\n\
         \x20   for name, path in zip(pairs[::2], pairs[1::2]):\n\
         \x20       z.writestr(zipfile.ZipInfo(name), open(path, 'rb').read(), zipfile.ZIP_DEFLATED)\n"
            .into(),
    ];
    let out = dir.join(format!("{}.zip", twin_serve::users::random_id(4)));
    args.push(out.clone().into());
    for (i, (name, bytes)) in entries.iter().enumerate() {
        let p = dir.join(format!("entry-{i}"));
        std::fs::write(&p, bytes).unwrap();
        args.push(name.into());
        args.push(p.into());
    }
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    py(&refs);
    std::fs::read(out).unwrap()
}
