//! What stylfab exposes and where it writes, against hostile requests and bundles:
//! `watch --serve` listens on loopback only (by default and with `--serve=PORT`), answers
//! only loopback `Host` names, serves only the report page's own files (no traversal with
//! plain, encoded or double-encoded `..`, backslashes, absolute paths or URLs, no listing)
//! and refuses writes; `verify` of a crafted bundle (`..` and absolute names, backslashes,
//! symlinks out of the bundle, a recipe reading outside) writes nothing outside its own
//! temporary folder and the store it was given.

use std::collections::BTreeMap;
use std::net::{TcpStream, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Duration;

use serde_json::Value;

mod common;

use common::{demo, output_text, read_json, request_with_host, Served};

/// This machine's address on its network (not loopback), if it has one.
fn network_address() -> Option<std::net::IpAddr> {
    // connecting a UDP socket sends nothing; it only picks the outgoing interface
    let s = UdpSocket::bind("0.0.0.0:0").ok()?;
    s.connect("192.0.2.1:9").ok()?;
    let ip = s.local_addr().ok()?.ip();
    (!ip.is_loopback() && !ip.is_unspecified()).then_some(ip)
}

fn port(addr: &str) -> u16 {
    addr.rsplit(':').next().unwrap().parse().unwrap()
}

#[test]
fn serve_listens_on_loopback_only_by_default_and_with_a_port() {
    let tmp = tempfile::tempdir().unwrap();
    let served = Served::demo(&tmp.path().join("a"), "--serve", &[]);
    assert!(served.addr.starts_with("127.0.0.1:"), "{}", served.addr);
    // a free port, given as a bare number: still loopback
    let free = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let by_port = Served::demo(&tmp.path().join("b"), &format!("--serve={free}"), &[]);
    assert_eq!(by_port.addr, format!("127.0.0.1:{free}"));
    for s in [&served, &by_port] {
        assert_eq!(request_with_host(&s.addr, "GET", "/", &s.addr).0, 200);
        match network_address() {
            Some(ip) => {
                let outside = std::net::SocketAddr::new(ip, port(&s.addr));
                let r = TcpStream::connect_timeout(&outside, Duration::from_secs(2));
                assert!(r.is_err(), "the page is reachable from the network at {outside}");
            }
            None => eprintln!("skipped the network check: this machine has no non-loopback address"),
        }
    }
}

#[test]
fn serve_gives_only_the_pages_files_to_loopback_hosts() {
    let tmp = tempfile::tempdir().unwrap();
    let served = Served::demo(tmp.path(), "--serve", &[]);
    let addr = served.addr.as_str();
    let (status, _, page) = request_with_host(addr, "GET", "/", addr);
    assert_eq!(status, 200);
    let page = String::from_utf8(page).unwrap();
    assert!(page.contains("<html"), "{page}");
    let (status, _, png) = request_with_host(addr, "GET", "/carve.png", addr);
    assert_eq!(status, 200);
    assert!(png.starts_with(b"\x89PNG"));
    assert_eq!(request_with_host(addr, "HEAD", "/carve.png", addr).0, 200);
    assert_eq!(
        request_with_host(addr, "GET", "/carve.png", &format!("localhost:{}", port(addr))).0,
        200
    );
    // files beside the recipe, the store, the repository, the system: none of them
    let secrets = ["Cargo.toml", "demo.toml", "etc/passwd", "skimage_chelsea_cat.png"];
    let targets = [
        "/../Cargo.toml",
        "/../../../../../../etc/passwd",
        "/%2e%2e/demo.toml",
        "/%2E%2E%2Fdemo.toml",
        "/..%2fdemo.toml",
        "/%252e%252e%252fdemo.toml",
        "/..%5cdemo.toml",
        "/..\\demo.toml",
        "/\\..\\demo.toml",
        "/assets/skimage_chelsea_cat.png",
        "/assets%2fskimage_chelsea_cat.png",
        "/./demo.toml",
        "/carve.png/../demo.toml",
        "/carve.png/",
        "//etc/passwd",
        "/%2fetc%2fpasswd",
        "/etc/passwd",
        "/C:\\Windows\\win.ini",
        "/demo.toml",
        "/cache/",
        "/assets/",
        "/index.html/",
        "/index.html%00.png",
        "http://127.0.0.1/../demo.toml",
        "file:///etc/passwd",
        "demo.toml",
        "*",
    ];
    for target in targets {
        let (status, _, body) = request_with_host(addr, "GET", target, addr);
        assert!(status == 404 || status == 400, "{target}: {status}");
        let body = String::from_utf8_lossy(&body);
        assert!(
            !secrets.iter().any(|s| body.contains(s)) && !body.contains("root:") && !body.contains("[nodes"),
            "{target}: {body}"
        );
    }
    // no listing anywhere: a folder-like path is not found, the root is the page itself
    assert_eq!(request_with_host(addr, "GET", "/?C=N;O=D", addr).0, 200);
    for method in ["POST", "PUT", "DELETE", "PATCH"] {
        assert_eq!(
            request_with_host(addr, method, "/index.html", addr).0,
            405,
            "{method}"
        );
    }
    // another site's name pointed at 127.0.0.1 (DNS rebinding) gets nothing
    for host in [
        "evil.example",
        &format!("evil.example:{}", port(addr)),
        "127.0.0.1.evil.example",
    ] {
        let (status, _, body) = request_with_host(addr, "GET", "/", host);
        assert_eq!(status, 403, "{host}");
        assert!(!String::from_utf8_lossy(&body).contains("<html"));
    }
}

fn stylfab(cache: &Path, args: &[&str], tmpdir: &Path) -> Output {
    common::command(common::bin(), cache)
        .args(args)
        .env("TMPDIR", tmpdir)
        .env_remove("STYLFAB_CACHE")
        .current_dir(tmpdir)
        .output()
        .expect("stylfab runs")
}

/// Every file and link under `root` (not following links) with its content hash, skipping
/// `skip`.
fn snapshot(root: &Path, skip: &Path) -> BTreeMap<PathBuf, String> {
    fn walk(d: &Path, skip: &Path, out: &mut BTreeMap<PathBuf, String>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.starts_with(skip) {
                continue;
            }
            let meta = std::fs::symlink_metadata(&p).unwrap();
            if meta.file_type().is_symlink() {
                out.insert(
                    p.clone(),
                    format!("-> {}", std::fs::read_link(&p).unwrap().display()),
                );
            } else if meta.is_dir() {
                out.insert(p.clone(), "dir".into());
                walk(&p, skip, out);
            } else {
                out.insert(
                    p.clone(),
                    blake3::hash(&std::fs::read(&p).unwrap()).to_hex().to_string(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(root, skip, &mut out);
    out
}

#[test]
fn a_crafted_bundle_cannot_make_verify_write_outside_its_folders() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    // where stylfab may write: the store it is given and its own temp folder (TMPDIR)
    let cache = root.join("store");
    let tmpdir = root.join("tmp");
    let victim = root.join("victim");
    std::fs::create_dir_all(&tmpdir).unwrap();
    std::fs::create_dir_all(victim.join("inputs")).unwrap();
    std::fs::write(victim.join("secret.txt"), "do not touch").unwrap();
    std::fs::write(victim.join("evil.toml"), "[nodes.x]\nkind = \"grayscale\"\n").unwrap();
    let bundle = root.join("bundle");
    let out = stylfab(
        &root.join("maker-store"),
        &[
            "bundle",
            demo().to_str().unwrap(),
            "--out",
            bundle.to_str().unwrap(),
        ],
        &tmpdir,
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let manifest = read_json(&bundle.join("manifest.json"));
    let pristine = std::fs::read(bundle.join("manifest.json")).unwrap();
    let verify = |label: &str| -> (bool, String) {
        let before = snapshot(root, &cache);
        let o = stylfab(&cache, &["verify", bundle.to_str().unwrap()], &tmpdir);
        let text = output_text(&o);
        let after = snapshot(root, &cache);
        let changed: Vec<_> = after
            .iter()
            .filter(|(p, h)| before.get(*p) != Some(h))
            .map(|(p, _)| p.display().to_string())
            .chain(
                before
                    .keys()
                    .filter(|p| !after.contains_key(*p))
                    .map(|p| p.display().to_string()),
            )
            .collect();
        assert!(
            changed.is_empty(),
            "{label}: verify wrote outside its folders: {changed:?}\n{text}"
        );
        (o.status.success(), text)
    };
    let (ok, text) = verify("the genuine bundle");
    assert!(ok, "{text}");

    // names that leave the bundle, in every field that names a file
    let recipe = manifest["recipe"].as_str().unwrap().to_string();
    let bad_names = [
        "../victim/evil.toml",
        "inputs/../../victim/secret.txt",
        "/tmp/evil.toml",
        "..\\victim\\evil.toml",
        "./demo.toml",
        "",
    ];
    for bad in bad_names {
        for field in ["recipes", "inputs", "outputs"] {
            let mut evil = manifest.clone();
            match field {
                "recipes" => {
                    evil["recipes"][0]["path"] = Value::from(bad);
                    evil["recipe"] = Value::from(bad);
                }
                "inputs" => evil["inputs"][0]["path"] = Value::from(bad),
                _ => evil["outputs"][0]["files"][0]["path"] = Value::from(bad),
            }
            std::fs::write(bundle.join("manifest.json"), serde_json::to_vec(&evil).unwrap()).unwrap();
            let (ok, text) = verify(&format!("{field} named {bad:?}"));
            assert!(!ok && text.contains("refusing"), "{field} {bad:?}: {text}");
        }
    }
    std::fs::write(bundle.join("manifest.json"), &pristine).unwrap();

    // symlinks out of the bundle: an input and an output pointing at the victim's files,
    // the whole inputs folder pointing at the victim's folder. verify reads through them,
    // reports the differences and writes nothing there.
    let input = bundle
        .join("inputs")
        .join(manifest["inputs"][0]["path"].as_str().unwrap());
    let output = bundle.join(manifest["outputs"][0]["files"][0]["path"].as_str().unwrap());
    let (input_bytes, output_bytes) = (std::fs::read(&input).unwrap(), std::fs::read(&output).unwrap());
    std::fs::remove_file(&input).unwrap();
    std::os::unix::fs::symlink(victim.join("secret.txt"), &input).unwrap();
    std::fs::remove_file(&output).unwrap();
    std::os::unix::fs::symlink(victim.join("secret.txt"), &output).unwrap();
    let (ok, text) = verify("symlinked input and output");
    assert!(!ok, "{text}");
    assert!(text.contains("differs"), "{text}");
    std::fs::rename(bundle.join("inputs"), root.join("inputs-moved")).unwrap();
    std::os::unix::fs::symlink(victim.join("inputs"), bundle.join("inputs")).unwrap();
    let (ok, text) = verify("symlinked inputs folder");
    assert!(!ok, "{text}");
    std::fs::remove_file(bundle.join("inputs")).unwrap();
    std::fs::rename(root.join("inputs-moved"), bundle.join("inputs")).unwrap();
    std::fs::remove_file(&input).unwrap();
    std::fs::write(&input, &input_bytes).unwrap();
    std::fs::remove_file(&output).unwrap();
    std::fs::write(&output, &output_bytes).unwrap();

    // a recipe whose text (consistently hashed) extends and reads files outside the bundle
    let mut evil = manifest.clone();
    let text = format!(
        "extends = {:?}\n[nodes.photo]\nkind = \"load-image\"\npath = {:?}\n",
        victim.join("evil.toml").to_str().unwrap(),
        victim.join("secret.txt").to_str().unwrap()
    );
    evil["recipes"] = serde_json::json!([{
        "path": recipe,
        "blake3": blake3::hash(text.as_bytes()).to_hex().to_string(),
        "text": text,
    }]);
    std::fs::write(bundle.join("manifest.json"), serde_json::to_vec(&evil).unwrap()).unwrap();
    let (ok, text) = verify("a recipe reading outside");
    assert!(!ok, "{text}");
    std::fs::write(bundle.join("manifest.json"), &pristine).unwrap();
    let (ok, text) = verify("the restored bundle");
    assert!(ok, "{text}");
    // and the temporary folders are gone
    assert_eq!(std::fs::read_dir(&tmpdir).unwrap().count(), 0);
}
