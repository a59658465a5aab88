//! The committed C header is what cbindgen generates from the sources, its version macros agree
//! with the crate version, and the Fortran module binds every function and the layout of every
//! struct of the header.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The version macros that the header carries after its includes.
fn version_block() -> String {
    format!(
        "#define MDBC_ISPH_VERSION_MAJOR {}\n#define MDBC_ISPH_VERSION_MINOR {}\n\
         #define MDBC_ISPH_VERSION_PATCH {}\n#define MDBC_ISPH_VERSION \"{}\"",
        env!("CARGO_PKG_VERSION_MAJOR"),
        env!("CARGO_PKG_VERSION_MINOR"),
        env!("CARGO_PKG_VERSION_PATCH"),
        env!("CARGO_PKG_VERSION"),
    )
}

fn generate() -> String {
    let dir = root();
    let mut config =
        cbindgen::Config::from_file(dir.join("cbindgen.toml")).expect("read cbindgen.toml");
    config.after_includes = Some(version_block());
    let mut out = Vec::new();
    cbindgen::Builder::new()
        .with_crate(&dir)
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut out);
    String::from_utf8(out).expect("header is UTF-8")
}

fn header_path() -> PathBuf {
    root().join("include").join("mdbc_isph.h")
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()))
}

#[test]
fn committed_header_is_current() {
    let fresh = generate();
    let path = header_path();
    if std::env::var_os("MDBC_UPDATE_HEADER").is_some() {
        std::fs::write(&path, &fresh).expect("write the header");
        return;
    }
    let committed = read(&path);
    if committed != fresh {
        let line = committed
            .lines()
            .zip(fresh.lines())
            .position(|(a, b)| a != b)
            .map_or_else(
                || committed.lines().count().min(fresh.lines().count()) + 1,
                |k| k + 1,
            );
        panic!(
            "include/mdbc_isph.h differs from what cbindgen generates (first at line {line}); \
             run `MDBC_UPDATE_HEADER=1 cargo test --test ffi_header` and commit the header"
        );
    }
}

fn macro_value(header: &str, name: &str) -> String {
    let prefix = format!("#define {name} ");
    header
        .lines()
        .find_map(|l| l.strip_prefix(&prefix))
        .unwrap_or_else(|| panic!("{name} is not defined in the header"))
        .trim()
        .to_string()
}

#[test]
fn header_version_matches_the_crate() {
    let header = read(&header_path());
    let major = macro_value(&header, "MDBC_ISPH_VERSION_MAJOR");
    let minor = macro_value(&header, "MDBC_ISPH_VERSION_MINOR");
    let patch = macro_value(&header, "MDBC_ISPH_VERSION_PATCH");
    let full = macro_value(&header, "MDBC_ISPH_VERSION");
    assert_eq!(major, env!("CARGO_PKG_VERSION_MAJOR"));
    assert_eq!(minor, env!("CARGO_PKG_VERSION_MINOR"));
    assert_eq!(patch, env!("CARGO_PKG_VERSION_PATCH"));
    assert_eq!(full, format!("\"{}\"", env!("CARGO_PKG_VERSION")));
    assert_eq!(
        format!("{major}.{minor}.{patch}"),
        env!("CARGO_PKG_VERSION").split(['-', '+']).next().unwrap()
    );
}

/// Names of the functions the header declares.
fn header_functions(header: &str) -> Vec<String> {
    let mut names: Vec<String> = header
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '('))
        .filter_map(|tok| tok.strip_suffix('('))
        .filter(|t| t.starts_with("mdbc_"))
        .map(str::to_string)
        .collect();
    names.sort();
    names.dedup();
    names
}

/// Field names of `typedef struct NAME { ... } NAME;` in declaration order.
fn header_struct_fields(header: &str, name: &str) -> Vec<String> {
    let start = header
        .find(&format!("typedef struct {name} {{"))
        .unwrap_or_else(|| panic!("struct {name} not in the header"));
    let body = &header[start..];
    let body = &body[body.find('{').unwrap() + 1..body.find('}').unwrap()];
    body.lines()
        .map(str::trim)
        .filter(|l| l.ends_with(';') && !l.starts_with("/*") && !l.starts_with('*'))
        .map(|l| {
            l.trim_end_matches(';')
                .rsplit(' ')
                .next()
                .unwrap()
                .to_string()
        })
        .collect()
}

/// Component names of `type, bind(c) :: NAME ... end type` in declaration order (lower case).
fn fortran_type_fields(source: &str, name: &str) -> Vec<String> {
    let lower = source.to_lowercase();
    let start = lower
        .find(&format!("type, bind(c) :: {}", name.to_lowercase()))
        .unwrap_or_else(|| panic!("bind(c) type {name} not in the Fortran module"));
    let body = &lower[start..];
    let end = body.find("end type").unwrap();
    body[..end]
        .lines()
        .skip(1)
        .filter_map(|l| l.split("::").nth(1))
        .map(|n| n.split('!').next().unwrap().trim().to_string())
        .collect()
}

#[test]
fn fortran_module_matches_the_header() {
    let header = read(&header_path());
    let fortran = read(&root().join("bindings/fortran/mdbc_isph.f90"));
    let lower = fortran.to_lowercase();
    for f in header_functions(&header) {
        assert!(
            lower.contains(&format!("bind(c, name=\"{f}\")")),
            "the Fortran module has no interface to {f}"
        );
    }
    for (c_name, f_name) in [
        ("MdbcParams", "mdbc_params_t"),
        ("MdbcStepReport", "mdbc_step_report_t"),
        ("MdbcPiston", "mdbc_piston_t"),
    ] {
        let c = header_struct_fields(&header, c_name);
        let f = fortran_type_fields(&fortran, f_name);
        assert!(!c.is_empty());
        assert_eq!(
            c, f,
            "the components of {f_name} must be the fields of {c_name}, in order"
        );
    }
}

/// Names of the `pub` fields of `pub struct NAME` in a Rust source file.
fn rust_struct_fields(source: &str, name: &str) -> Vec<String> {
    let start = source
        .find(&format!("pub struct {name} {{"))
        .unwrap_or_else(|| panic!("pub struct {name} not found"));
    let body = &source[start..];
    let body = &body[..body.find("\n}").unwrap()];
    body.lines()
        .skip(1)
        .filter_map(|l| l.trim().strip_prefix("pub "))
        .filter_map(|l| l.split(':').next())
        .map(|n| n.trim().to_string())
        .collect()
}

#[test]
fn c_structs_mirror_every_rust_field() {
    let header = read(&header_path());
    let params = read(&root().join("src").join("params.rs"));
    let solver = read(&root().join("src").join("solver.rs"));
    // Rust fields that the C struct spells as several fields.
    let split = |field: &str| -> Vec<String> {
        match field {
            "gravity" => vec!["gravity_x".into(), "gravity_y".into()],
            "time_stepping" => ["time_stepping", "fixed_dt", "cfl", "dt_max"]
                .map(String::from)
                .to_vec(),
            f => vec![f.to_string()],
        }
    };
    for (rust, src, c) in [
        ("Parameters", &params, "MdbcParams"),
        ("StepReport", &solver, "MdbcStepReport"),
    ] {
        let c_fields = header_struct_fields(&header, c);
        let missing: Vec<String> = rust_struct_fields(src, rust)
            .iter()
            .flat_map(|f| split(f))
            .filter(|f| !c_fields.contains(f))
            .collect();
        assert!(
            missing.is_empty(),
            "{c} does not mirror {rust} fields {missing:?}: add them at the end of {c} \
             (src/ffi), to the Fortran type and regenerate the header"
        );
    }
}
