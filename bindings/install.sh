#!/usr/bin/env bash
# Installs the C and Fortran faces of mdbc_isph under a prefix:
#   PREFIX/include/mdbc_isph.h                         C header
#   PREFIX/include/mdbc_isph.mod                       Fortran module (when gfortran is found)
#   PREFIX/share/mdbc_isph/fortran/mdbc_isph.f90       Fortran module source
#   PREFIX/lib/libmdbc_isph.a, PREFIX/lib/libmdbc_isph.so
#   PREFIX/lib/pkgconfig/mdbc_isph.pc
#
# Usage: bindings/install.sh --prefix DIR [--target-dir DIR] [--no-build]
#   --target-dir  cargo target directory holding release/ (default: $CARGO_TARGET_DIR or target)
#   --no-build    install what is already built instead of running cargo build --release --lib
# Then: cc $(pkg-config --cflags mdbc_isph) prog.c $(pkg-config --libs mdbc_isph)
# with PKG_CONFIG_PATH=PREFIX/lib/pkgconfig.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
prefix=""
target_dir="${CARGO_TARGET_DIR:-$root/target}"
build=1
while [ $# -gt 0 ]; do
    case "$1" in
        --prefix) prefix="$2"; shift 2 ;;
        --prefix=*) prefix="${1#--prefix=}"; shift ;;
        --target-dir) target_dir="$2"; shift 2 ;;
        --target-dir=*) target_dir="${1#--target-dir=}"; shift ;;
        --no-build) build=0; shift ;;
        -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
        *) echo "install.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
if [ -z "$prefix" ]; then
    echo "install.sh: --prefix DIR is required" >&2
    exit 2
fi
mkdir -p "$prefix"
prefix="$(cd "$prefix" && pwd)"

if [ "$build" = 1 ]; then
    (cd "$root" && cargo build --release --lib --target-dir "$target_dir")
fi
lib_dir="$target_dir/release"
for f in libmdbc_isph.a libmdbc_isph.so; do
    if [ ! -f "$lib_dir/$f" ]; then
        echo "install.sh: $lib_dir/$f not found; build first or drop --no-build" >&2
        exit 1
    fi
done

version="$(sed -n 's/^version = "\(.*\)"/\1/p' "$root/Cargo.toml" | head -n 1)"
install -d "$prefix/include" "$prefix/lib/pkgconfig" "$prefix/share/mdbc_isph/fortran"
install -m 644 "$root/include/mdbc_isph.h" "$prefix/include/"
install -m 644 "$lib_dir/libmdbc_isph.a" "$prefix/lib/"
install -m 755 "$lib_dir/libmdbc_isph.so" "$prefix/lib/"
install -m 644 "$root/bindings/fortran/mdbc_isph.f90" "$prefix/share/mdbc_isph/fortran/"

fc="${FC:-gfortran}"
if command -v "$fc" >/dev/null 2>&1; then
    work="$(mktemp -d)"
    trap 'rm -rf "$work"' EXIT
    "$fc" -std=f2008 -c "$root/bindings/fortran/mdbc_isph.f90" -J "$work" -o "$work/mdbc_isph.o"
    install -m 644 "$work/mdbc_isph.mod" "$prefix/include/"
else
    echo "install.sh: $fc not found; installed the Fortran module source only" >&2
fi

cat > "$prefix/lib/pkgconfig/mdbc_isph.pc" <<PC
prefix=$prefix
exec_prefix=\${prefix}
libdir=\${exec_prefix}/lib
includedir=\${prefix}/include
fortran_moddir=\${includedir}
fortran_module_src=\${prefix}/share/mdbc_isph/fortran/mdbc_isph.f90

Name: mdbc_isph
Description: Incompressible SPH with mDBC walls for free-surface water flows (C interface)
Version: $version
Cflags: -I\${includedir}
Libs: -L\${libdir} -lmdbc_isph
Libs.private: -lpthread -ldl -lm
PC
echo "installed mdbc_isph $version under $prefix"
