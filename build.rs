//! Build script: nothing unless the `petsc` feature is on; then it finds PETSc with pkg-config
//! and compiles the C shim of the PETSc backend (`src/linsolve/petsc_shim.c`). See
//! `docs/PETSC.md`.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    // The build dependencies (`cc`, `pkg-config`) exist only with the feature, so the code that
    // uses them is compiled only then; CARGO_FEATURE_PETSC is cargo's word that it is on.
    #[cfg(feature = "petsc")]
    if std::env::var_os("CARGO_FEATURE_PETSC").is_some() {
        petsc::build();
    }
}

#[cfg(feature = "petsc")]
mod petsc {
    use std::path::PathBuf;

    const SHIM: &str = "src/linsolve/petsc_shim.c";

    /// The pkg-config names of the MPI C library, tried in order: PETSc's own `.pc` file names
    /// no MPI include directory on Debian.
    const MPI_PACKAGES: [&str; 4] = ["mpi-c", "ompi-c", "mpich", "mpi"];

    pub fn build() {
        println!("cargo:rerun-if-changed={SHIM}");
        for var in [
            "MDBC_PETSC_PKG",
            "PETSC_DIR",
            "PETSC_ARCH",
            "PKG_CONFIG_PATH",
        ] {
            println!("cargo:rerun-if-env-changed={var}");
        }
        // A PETSc built from source: its pkg-config file lies in $PETSC_DIR/$PETSC_ARCH/lib.
        if let Some(dir) = std::env::var_os("PETSC_DIR") {
            let mut pc = PathBuf::from(dir);
            if let Some(arch) = std::env::var_os("PETSC_ARCH") {
                pc.push(arch);
            }
            pc.push("lib/pkgconfig");
            let path = match std::env::var_os("PKG_CONFIG_PATH") {
                Some(old) => {
                    let mut p = pc.into_os_string();
                    p.push(":");
                    p.push(old);
                    p
                }
                None => pc.into_os_string(),
            };
            std::env::set_var("PKG_CONFIG_PATH", path);
        }
        let name = std::env::var("MDBC_PETSC_PKG").unwrap_or_else(|_| "PETSc".to_string());
        // The link lines are printed after the shim's, so that the shim comes first on the
        // linker's command line.
        let petsc = pkg_config::Config::new()
            .atleast_version("3.18")
            .cargo_metadata(false)
            .probe(&name)
            .or_else(|first| {
                if name == "PETSc" {
                    pkg_config::Config::new()
                        .atleast_version("3.18")
                        .cargo_metadata(false)
                        .probe("petsc")
                } else {
                    Err(first)
                }
            })
            .unwrap_or_else(|e| {
                panic!(
                    "the `petsc` feature needs PETSc >= 3.18 found by pkg-config \
                     (Debian: apt-get install petsc-dev; or set PETSC_DIR and PETSC_ARCH, or \
                     MDBC_PETSC_PKG to the name of its .pc file): {e}"
                )
            });
        let mut include: Vec<PathBuf> = petsc.include_paths.clone();
        let mut link_paths = petsc.link_paths.clone();
        let mut libs = petsc.libs.clone();
        // MPI: its headers for the shim, and its library for the symbol behind PETSC_COMM_SELF.
        if let Some(mpi) = MPI_PACKAGES.iter().find_map(|p| {
            pkg_config::Config::new()
                .cargo_metadata(false)
                .probe(p)
                .ok()
        }) {
            include.extend(mpi.include_paths);
            link_paths.extend(mpi.link_paths);
            libs.extend(mpi.libs);
        }
        let mut build = cc::Build::new();
        build.file(SHIM).includes(&include).warnings(true);
        for (k, v) in &petsc.defines {
            build.define(k, v.as_deref());
        }
        build.compile("mdbc_petsc_shim");
        for dir in &link_paths {
            println!("cargo:rustc-link-search=native={}", dir.display());
            if std::env::var_os("PETSC_DIR").is_some() {
                // A PETSc outside the loader's search path: find it at run time too.
                println!("cargo:rustc-link-arg=-Wl,-rpath,{}", dir.display());
            }
        }
        for lib in &libs {
            println!("cargo:rustc-link-lib={lib}");
        }
    }
}
