//! Code shared by the tests that build the library for C programs (`c_examples`, `petsc_host`).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The cargo profile directory of the running test binary (`target/<profile>`).
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>/deps")
        .to_path_buf()
}

/// `target/<name>/<profile>`: where [`build_c_libraries`] puts the libraries it builds for
/// `name`.
pub fn library_dir(name: &str) -> PathBuf {
    let profile_dir = profile_dir();
    profile_dir
        .parent()
        .unwrap()
        .join(name)
        .join(profile_dir.file_name().unwrap())
}

/// Builds the static and shared libraries with `features` (comma-separated, may be empty) and
/// returns `target/<name>/<profile>`, which then holds `libmdbc_isph.a` and `libmdbc_isph.so`.
///
/// The build runs in one target directory shared by every caller (`target/ffi-libs`), so the
/// dependencies are compiled once for all of them, and its libraries are copied out to the
/// caller's own directory. The test run's own target directory is not used: a crate with a
/// `cdylib` output has no hash in its file names, so a build there with other features would
/// replace the library the test run (for example with `--all-features`) and its doctests link
/// against. Each copy goes through a temporary file and a rename, so a program already running
/// against the old file keeps it.
pub fn build_c_libraries(features: &str, name: &str) -> PathBuf {
    static COPIES: AtomicUsize = AtomicUsize::new(0);
    let profile_dir = profile_dir();
    let profile = profile_dir
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("debug");
    let targets = profile_dir.parent().unwrap();
    let build = targets.join("ffi-libs");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.args(["build", "--lib", "--target-dir"]).arg(&build);
    if !features.is_empty() {
        cmd.args(["--features", features]);
    }
    match profile {
        "release" => cmd.arg("--release"),
        _ => cmd.args(["--profile", "test"]),
    };
    let status = cmd
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status()
        .expect("run cargo");
    assert!(
        status.success(),
        "cargo build --lib --features {features:?} failed"
    );
    let built = build.join(profile);
    let dir = library_dir(name);
    std::fs::create_dir_all(&dir).unwrap();
    for lib in ["libmdbc_isph.a", "libmdbc_isph.so"] {
        let from = built.join(lib);
        assert!(from.exists(), "{lib} not built in {}", built.display());
        let tmp = dir.join(format!(
            "{lib}.{}.{}.tmp",
            std::process::id(),
            COPIES.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::copy(&from, &tmp).unwrap();
        std::fs::rename(&tmp, dir.join(lib)).unwrap();
    }
    dir
}
