//! Wavefront OBJ output of a triangle mesh: `v x y 0` lines, optional `vt u v` lines (one per
//! vertex, same order), and faces `f a b c` or `f a/a b/b c/c` (1-based). The same writer serves
//! the command line and the editor, so every exported file has the same layout.

use std::io::{self, Write};

use num_complex::Complex64;

/// Texture coordinates of `points` normalised to `[0, 1]²` by the bounding box `(lo, hi)`.
pub fn normalized_texcoords(points: &[Complex64], lo: Complex64, hi: Complex64) -> Vec<[f64; 2]> {
    let w = (hi.re - lo.re).max(f64::MIN_POSITIVE);
    let h = (hi.im - lo.im).max(f64::MIN_POSITIVE);
    points
        .iter()
        .map(|p| [(p.re - lo.re) / w, (p.im - lo.im) / h])
        .collect()
}

/// Writes an OBJ mesh. `texcoords`, when given, has one entry per vertex.
pub fn write_obj(
    out: &mut impl Write,
    comment: &str,
    vertices: &[Complex64],
    texcoords: Option<&[[f64; 2]]>,
    triangles: &[[u32; 3]],
) -> io::Result<()> {
    for line in comment.lines() {
        writeln!(out, "# {line}")?;
    }
    for v in vertices {
        writeln!(out, "v {:.17e} {:.17e} 0", v.re, v.im)?;
    }
    if let Some(tc) = texcoords {
        assert_eq!(
            tc.len(),
            vertices.len(),
            "one texture coordinate per vertex"
        );
        for t in tc {
            writeln!(out, "vt {:.17e} {:.17e}", t[0], t[1])?;
        }
    }
    for t in triangles {
        let [a, b, c] = t.map(|i| i + 1);
        if texcoords.is_some() {
            writeln!(out, "f {a}/{a} {b}/{b} {c}/{c}")?;
        } else {
            writeln!(out, "f {a} {b} {c}")?;
        }
    }
    Ok(())
}

/// Writes a file atomically: `write` fills a temporary file beside `path`, which is then
/// renamed over it. When `write` (or the flush) fails, the temporary file is removed and
/// `path` keeps what it held.
pub fn write_atomically(
    path: &std::path::Path,
    write: impl FnOnce(&mut dyn io::Write) -> io::Result<()>,
) -> io::Result<()> {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    let written = std::fs::File::create(&tmp).and_then(|file| {
        let mut w = io::BufWriter::new(file);
        write(&mut w)?;
        w.flush()
    });
    match written.and_then(|()| std::fs::rename(&tmp, path)) {
        Ok(()) => Ok(()),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Writes an OBJ file atomically ([`write_atomically`]).
pub fn write_obj_file(
    path: &std::path::Path,
    comment: &str,
    vertices: &[Complex64],
    texcoords: Option<&[[f64; 2]]>,
    triangles: &[[u32; 3]],
) -> io::Result<()> {
    write_atomically(path, |mut w| {
        write_obj(&mut w, comment, vertices, texcoords, triangles)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;

    #[test]
    fn layout() {
        let v = [c(0.0, 0.0), c(2.0, 0.0), c(0.0, 1.0)];
        let tc = normalized_texcoords(&v, c(0.0, 0.0), c(2.0, 1.0));
        let mut buf = Vec::new();
        write_obj(&mut buf, "test", &v, Some(&tc), &[[0, 1, 2]]).unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), 3);
        assert_eq!(text.lines().filter(|l| l.starts_with("vt ")).count(), 3);
        assert!(text.contains("f 1/1 2/2 3/3"));
        assert!(text.starts_with("# test"));
        assert_eq!(tc[1], [1.0, 0.0]);
    }
}
