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
    let ours = [
        "hb-core",
        "floquet",
        "cont",
        "sim",
        "hbcont",
        "xtask",
        "hbcont-py",
    ];
    let allowed: [(&str, &[&str]); 7] = [
        ("crates/hb-core", &[]),
        ("crates/floquet", &[]),
        ("crates/cont", &["hb-core", "floquet"]),
        ("crates/sim", &["hb-core"]),
        ("crates/hbcont", &["hb-core", "floquet", "cont", "sim"]),
        ("xtask", &["hbcont", "hb-core", "floquet", "cont", "sim"]),
        ("crates/hbcont-py", &["hbcont"]),
    ];
    for (krate, may) in allowed {
        for d in dependencies(krate) {
            if ours.contains(&d.as_str()) {
                assert!(may.contains(&d.as_str()), "{krate} must not depend on {d}");
            }
            // Only the repository's tool reports through anyhow; the application layer has its
            // own error, and the extension chooses exceptions from its kind.
            if krate.starts_with("crates/") {
                assert_ne!(d, "anyhow", "{krate}: library crates return typed errors");
            }
        }
    }
}

/// What only a repository tool needs (the JSON Schema validator) stays out of the application
/// layer and the Python extension.
#[test]
fn tool_dependencies_stay_in_xtask() {
    for krate in ["crates/hbcont", "crates/hbcont-py"] {
        assert!(
            !dependencies(krate).iter().any(|d| d == "jsonschema"),
            "{krate} must not depend on jsonschema"
        );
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
        // Test modules may print (`tests.rs` files hold a module's tests).
        for (path, text) in files.into_iter().filter(|(p, _)| !p.ends_with("/tests.rs")) {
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

/// The modules of the application layer a module's code (tests aside) refers to through
/// `crate::`.
fn crate_imports(text: &str) -> Vec<String> {
    let code = text.split("#[cfg(test)]").next().unwrap();
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let name: String = code[i + 7..]
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if !out.contains(&name) {
            out.push(name);
        }
    }
    out
}

/// The application layer (`crates/hbcont`) is layered commands -> jobs -> wire and plot: jobs compute typed results
/// and touch neither files nor the terminal; wire (JSON documents) and plot read the jobs'
/// results; nothing below the commands imports a command, so there is no import cycle.
#[test]
fn the_application_layer_is_layered() {
    let src = root().join("crates/hbcont/src");
    // `error` is the leaf every module reports through.
    let allowed: [(&str, &[&str]); 6] = [
        ("error.rs", &["error"]),
        ("memory.rs", &["error"]),
        ("jobs", &["jobs", "memory", "error"]),
        ("wire", &["wire", "jobs", "error"]),
        ("plot", &["plot", "jobs", "io", "error"]),
        ("io.rs", &["jobs", "error"]),
    ];
    for (module, may) in allowed {
        let path = src.join(module);
        let mut files = Vec::new();
        if path.is_dir() {
            sources(&path, &mut files);
        } else {
            files.push((
                path.display().to_string(),
                std::fs::read_to_string(&path).unwrap(),
            ));
        }
        assert!(!files.is_empty(), "{module} has no sources");
        for (file, text) in &files {
            for m in crate_imports(text) {
                assert!(
                    may.contains(&m.as_str()),
                    "{file} must not import crate::{m}"
                );
            }
            if module == "jobs" {
                let code = text.split("#[cfg(test)]").next().unwrap();
                for bad in ["std::fs", "println!", "eprintln!", "indicatif", "Staging"] {
                    assert!(!code.contains(bad), "{file} (a job) uses `{bad}`");
                }
            }
        }
    }
}

/// The command line's parser stays in the binary's layer: no module of the library below
/// `cmd` (requests, jobs, documents, plots, files) names clap, and the Python extension's
/// manifest has no clap (nor does it get it through `hbcont`, whose `cli` feature it leaves
/// off).
#[test]
fn clap_stays_in_the_command_line() {
    let src = root().join("crates/hbcont/src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    for (path, text) in &files {
        if path.contains("/cmd/") || path.ends_with("/main.rs") {
            continue;
        }
        assert!(!text.contains("clap"), "{path} names clap");
    }
    assert!(
        !dependencies("crates/hbcont-py").iter().any(|d| d == "clap"),
        "crates/hbcont-py must not depend on clap"
    );
    let manifest = std::fs::read_to_string(root().join("crates/hbcont/Cargo.toml")).unwrap();
    assert!(
        manifest.contains("clap = { workspace = true, optional = true }"),
        "clap is the `cli` feature's"
    );
    let workspace = std::fs::read_to_string(root().join("Cargo.toml")).unwrap();
    assert!(
        workspace.contains("hbcont = { path = \"crates/hbcont\", default-features = false }"),
        "the extension takes hbcont without its command line"
    );
}
