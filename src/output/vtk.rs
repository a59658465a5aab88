//! VTK XML writers: one particle frame as PolyData (`.vtp`) and a time collection (`.pvd`), both
//! plain ASCII XML that ParaView and VisIt open directly.

use super::FrameEntry;
use crate::math::Real;
use crate::solver::Fields;
use std::io::{self, Write};

/// Writes a frame of particles as VTK XML PolyData in ASCII.
///
/// Points are the particle positions with z = 0, one vertex cell each, in the order of `fields`
/// (the particles' original order). Point data:
/// - `velocity`: Float32, 3 components (z = 0), m/s;
/// - `pressure`: Float32, Pa;
/// - `kind`: UInt8, 0 fluid, 1 dummy;
/// - `free_surface`: UInt8, 1 on free-surface fluid particles;
/// - `k`, `eps`, `nu_T`: Float32, m^2/s^2, m^2/s^3, m^2/s, with the k-epsilon model only (0 on
///   dummies; absent when `Fields::k` and friends are empty);
/// - `id`: UInt32, the index of the particle in `fields`.
///
/// The simulated time (s) is stored as the field-data array `TimeValue` (Float64). Coordinates,
/// velocities and pressures are written as the shortest decimal that reads back as the same
/// `f32`; the time as the shortest one that reads back as the same `f64`.
///
/// Returns an [`io::ErrorKind::InvalidInput`] error when the fields have different lengths or
/// more particles than a `u32` id can number.
pub fn write_vtp<W: Write + ?Sized>(w: &mut W, time: Real, fields: &Fields) -> io::Result<()> {
    let n = fields.position.len();
    if fields.velocity.len() != n
        || fields.pressure.len() != n
        || fields.kind.len() != n
        || fields.free_surface.len() != n
        || [fields.k.len(), fields.eps.len(), fields.nu_t.len()]
            .iter()
            .any(|&l| l != 0 && l != n)
    {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the particle fields have different lengths",
        ));
    }
    if u32::try_from(n).is_err() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "too many particles for a UInt32 id",
        ));
    }
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    )?;
    writeln!(w, "<PolyData>")?;
    writeln!(w, "<FieldData>")?;
    writeln!(
        w,
        "<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">{time:e}</DataArray>"
    )?;
    writeln!(w, "</FieldData>")?;
    writeln!(
        w,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    )?;

    writeln!(w, "<PointData Scalars=\"pressure\" Vectors=\"velocity\">")?;
    begin_array(w, "Float32", "velocity", 3)?;
    for v in &fields.velocity {
        writeln!(w, "{:e} {:e} 0", v.x as f32, v.y as f32)?;
    }
    end_array(w)?;
    begin_array(w, "Float32", "pressure", 1)?;
    for &p in &fields.pressure {
        writeln!(w, "{:e}", p as f32)?;
    }
    end_array(w)?;
    begin_array(w, "UInt8", "kind", 1)?;
    write_lines(w, fields.kind.iter().map(|&k| k as u64))?;
    end_array(w)?;
    begin_array(w, "UInt8", "free_surface", 1)?;
    write_lines(w, fields.free_surface.iter().map(|&f| f as u64))?;
    end_array(w)?;
    // The k-epsilon fields, when the model is on (`Fields::k` and friends not empty).
    for (name, f) in [
        ("k", &fields.k),
        ("eps", &fields.eps),
        ("nu_T", &fields.nu_t),
    ] {
        if f.is_empty() {
            continue;
        }
        begin_array(w, "Float32", name, 1)?;
        for &x in f.iter() {
            writeln!(w, "{:e}", x as f32)?;
        }
        end_array(w)?;
    }
    begin_array(w, "UInt32", "id", 1)?;
    write_lines(w, 0..n as u64)?;
    end_array(w)?;
    writeln!(w, "</PointData>")?;

    writeln!(w, "<Points>")?;
    begin_array(w, "Float32", "position", 3)?;
    for r in &fields.position {
        writeln!(w, "{:e} {:e} 0", r.x as f32, r.y as f32)?;
    }
    end_array(w)?;
    writeln!(w, "</Points>")?;

    writeln!(w, "<Verts>")?;
    begin_array(w, "Int64", "connectivity", 1)?;
    write_lines(w, 0..n as u64)?;
    end_array(w)?;
    begin_array(w, "Int64", "offsets", 1)?;
    write_lines(w, 1..=n as u64)?;
    end_array(w)?;
    writeln!(w, "</Verts>")?;

    writeln!(w, "</Piece>")?;
    writeln!(w, "</PolyData>")?;
    writeln!(w, "</VTKFile>")?;
    Ok(())
}

/// Writes a VTK collection (`.pvd`) listing `frames` with their times, for ParaView to play as a
/// time series. File names are written relative to the collection's directory, XML-escaped.
pub fn write_pvd<W: Write + ?Sized>(w: &mut W, frames: &[FrameEntry]) -> io::Result<()> {
    writeln!(w, "<?xml version=\"1.0\"?>")?;
    writeln!(
        w,
        "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">"
    )?;
    writeln!(w, "<Collection>")?;
    for f in frames {
        writeln!(
            w,
            "<DataSet timestep=\"{:e}\" group=\"\" part=\"0\" file=\"{}\"/>",
            f.time,
            xml_escape(&f.file)
        )?;
    }
    writeln!(w, "</Collection>")?;
    writeln!(w, "</VTKFile>")?;
    Ok(())
}

fn begin_array<W: Write + ?Sized>(
    w: &mut W,
    ty: &str,
    name: &str,
    components: usize,
) -> io::Result<()> {
    writeln!(
        w,
        "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{components}\" format=\"ascii\">"
    )
}

fn end_array<W: Write + ?Sized>(w: &mut W) -> io::Result<()> {
    writeln!(w, "</DataArray>")
}

/// Writes integers, sixteen to a line.
fn write_lines<W: Write + ?Sized>(w: &mut W, values: impl Iterator<Item = u64>) -> io::Result<()> {
    let mut count = 0usize;
    for v in values {
        if count > 0 {
            w.write_all(if count % 16 == 0 { b"\n" } else { b" " })?;
        }
        write!(w, "{v}")?;
        count += 1;
    }
    if count > 0 {
        w.write_all(b"\n")?;
    }
    Ok(())
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            _ => out.push(c),
        }
    }
    out
}
