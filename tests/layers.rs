//! The layer rules of ARCHITECTURE.md, checked on the sources: which workspace crates each
//! crate may depend on, no `anyhow` and no file or process I/O in a library crate.

use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The `[dependencies]` table of a crate's manifest (names only).
fn dependencies(krate: &str) -> Vec<String> {
    let text = std::fs::read_to_string(root().join(krate).join("Cargo.toml")).unwrap();
    let mut deps = Vec::new();
    let mut inside = false;
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            inside = line == "[dependencies]";
            continue;
        }
        if inside {
            if let Some((name, _)) = line.split_once('=') {
                deps.push(name.trim().split('.').next().unwrap().to_string());
            }
        }
    }
    deps
}

fn sources(dir: &Path, out: &mut Vec<(String, String)>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push((
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            ));
        }
    }
}

#[test]
fn crates_depend_only_downwards() {
    let ours = ["hb-core", "floquet", "cont", "sim", "xtask"];
    let allowed: [(&str, &[&str]); 4] = [
        ("crates/hb-core", &[]),
        ("crates/floquet", &[]),
        ("crates/cont", &["hb-core", "floquet"]),
        ("crates/sim", &["hb-core"]),
    ];
    for (krate, may) in allowed {
        for d in dependencies(krate) {
            if ours.contains(&d.as_str()) {
                assert!(may.contains(&d.as_str()), "{krate} must not depend on {d}");
            }
            assert_ne!(d, "anyhow", "{krate}: library crates return typed errors");
        }
    }
}

#[test]
fn library_crates_do_no_io() {
    for krate in [
        "crates/hb-core/src",
        "crates/floquet/src",
        "crates/cont/src",
        "crates/sim/src",
    ] {
        let mut files = Vec::new();
        sources(&root().join(krate), &mut files);
        for (path, text) in files {
            for bad in [
                "std::fs",
                "File::",
                "println!",
                "eprintln!",
                "process::exit",
            ] {
                // Test modules may print; the check is on the library code above them.
                let code = text.split("#[cfg(test)]").next().unwrap();
                assert!(!code.contains(bad), "{path} uses `{bad}`");
            }
        }
    }
}
