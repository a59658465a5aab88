//! A C host that initialises and finalises PETSc itself uses the library's PETSc backend
//! (`examples-c/petsc_host.c`, against the shared library built with the `petsc` feature): it
//! must exit 0, and PETSc must still be usable by the host after the library's solvers are
//! freed. Without the feature, asking for the PETSc backend is a clear error.

#[cfg(not(feature = "petsc"))]
#[test]
fn without_the_feature_petsc_is_refused() {
    use mdbc_isph::linsolve::{backend_by_name, NO_PETSC};
    let params = mdbc_isph::Parameters::default();
    let e = backend_by_name("petsc", "", &params)
        .err()
        .expect("an error");
    assert_eq!(e, NO_PETSC);
    assert!(e.contains("--features petsc"));
    assert!(backend_by_name("native", "", &params).is_ok());
}

#[cfg(feature = "petsc")]
mod common;

#[cfg(feature = "petsc")]
mod host {
    use std::path::{Path, PathBuf};
    use std::process::Command;

    use super::common::{build_c_libraries, profile_dir};

    /// Builds the shared library with the `petsc` feature into `target/petsc-host/<profile>`,
    /// apart from the libraries the other C tests build without it, and returns that directory.
    fn build_library() -> PathBuf {
        build_c_libraries("petsc", "petsc-host")
    }

    /// `pkg-config` flags of the first of `names` that it knows.
    fn pkg_config(names: &[&str], what: &str) -> Vec<String> {
        for name in names {
            let out = Command::new("pkg-config").args([what, name]).output();
            if let Ok(o) = out {
                if o.status.success() {
                    return String::from_utf8_lossy(&o.stdout)
                        .split_whitespace()
                        .map(str::to_string)
                        .collect();
                }
            }
        }
        panic!("pkg-config knows none of {names:?}");
    }

    #[test]
    fn a_petsc_host_uses_the_petsc_backend_and_keeps_petsc() {
        let lib = build_library();
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let out = profile_dir().join("ffi-examples").join("petsc");
        std::fs::create_dir_all(&out).unwrap();
        let exe = out.join("petsc_host");
        let petsc = ["PETSc", "petsc"];
        let mpi = ["mpi-c", "ompi-c", "mpich", "mpi"];
        let status = Command::new("cc")
            .args(["-std=c11", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-I"])
            .arg(root.join("include"))
            .args(pkg_config(&petsc, "--cflags"))
            .args(pkg_config(&mpi, "--cflags"))
            .arg("-o")
            .arg(&exe)
            .arg(root.join("examples-c/petsc_host.c"))
            .arg(format!("-L{}", lib.display()))
            .arg(format!("-Wl,-rpath,{}", lib.display()))
            .arg("-lmdbc_isph")
            .args(pkg_config(&petsc, "--libs"))
            .args(pkg_config(&mpi, "--libs"))
            .arg("-lm")
            .status()
            .expect("run cc");
        assert!(status.success(), "cc failed to build petsc_host.c");
        // cargo's LD_LIBRARY_PATH names target/<profile>, where the other C tests build the
        // library without the feature; it would win over the rpath.
        let run = Command::new(&exe)
            .env("LD_LIBRARY_PATH", &lib)
            .env("RAYON_NUM_THREADS", "2")
            .output()
            .expect("run petsc_host");
        let stdout = String::from_utf8_lossy(&run.stdout);
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(
            run.status.success(),
            "petsc_host failed ({}):\n{stdout}\n{stderr}",
            run.status
        );
        assert!(stdout.contains("petsc_host: checks passed"), "{stdout}");
        println!("{stdout}");
    }
}
