//! The `bdh-map/1` file: a projected map, written so that anyone can evaluate it with nothing
//! but Cauchy coordinates (docs/map-format.md).
//!
//! `f_z = e^{l(z)}` with `l = Σ C_j l_j`; `conj(f_z̄) = Σ C'_j ψ_j` (H, Lψ) or `ν e^{l}` with
//! `ν = Σ C_j ν_j` (Lν); and `f(z) = f(z0) + ∫_{z0}^{z} (f_z dw + f_z̄ dw̄)` along any path in
//! the domain.

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::harmonic_map::{Antiholomorphic, LogHarmonicMap};

/// The format tag.
pub const FORMAT: &str = "bdh-map/1";

/// A map file's contents (points and coefficients as `[re, im]` pairs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MapFile {
    pub format: String,
    /// `h`, `lnu` or `lpsi`.
    pub space: String,
    /// The Cauchy cage, counterclockwise.
    pub cage: Vec<[f64; 2]>,
    /// Coefficients `l_j` of `l = log f_z`.
    pub l: Vec<[f64; 2]>,
    /// Coefficients `ψ_j` of `Ψ` (H, Lψ), or none.
    pub psi: Option<Vec<[f64; 2]>>,
    /// Coefficients `ν_j` of the second dilatation `ν` (Lν), or none.
    pub nu: Option<Vec<[f64; 2]>>,
    /// The anchor z0 and `f(z0)`: the additive constant.
    pub anchor: [f64; 2],
    pub value_at_anchor: [f64; 2],
    /// The domain's boundary polygon, counterclockwise.
    pub polygon: Vec<[f64; 2]>,
}

/// Why a map file cannot be read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MapFileError {
    #[error("not a map file: {0}")]
    Json(String),
    #[error("format is {0:?}, expected \"bdh-map/1\"")]
    Format(String),
    #[error("{field} has {got} coefficients for {cage} cage vertices")]
    Length {
        field: &'static str,
        got: usize,
        cage: usize,
    },
    #[error("exactly one of psi and nu must be given")]
    Anti,
    #[error("a coordinate is not finite")]
    NotFinite,
}

fn pair(z: Complex64) -> [f64; 2] {
    [z.re, z.im]
}

fn complex(p: &[f64; 2]) -> Complex64 {
    Complex64::new(p[0], p[1])
}

impl MapFile {
    /// The file of `map`, produced by `space`, with `f(anchor) = value` on `polygon`.
    pub fn new(
        space: &str,
        map: &LogHarmonicMap,
        anchor: Complex64,
        value: Complex64,
        polygon: &[Complex64],
    ) -> Self {
        let list = |v: &[Complex64]| v.iter().copied().map(pair).collect::<Vec<_>>();
        let (psi, nu) = match &map.anti {
            Antiholomorphic::Psi(p) => (Some(list(p)), None),
            Antiholomorphic::Nu(n) => (None, Some(list(n))),
        };
        Self {
            format: FORMAT.to_owned(),
            space: space.to_owned(),
            cage: list(&map.cage),
            l: list(&map.l),
            psi,
            nu,
            anchor: pair(anchor),
            value_at_anchor: pair(value),
            polygon: list(polygon),
        }
    }

    /// Parses and checks a file's text.
    pub fn from_json_str(text: &str) -> Result<Self, MapFileError> {
        let file: Self =
            serde_json::from_str(text).map_err(|e| MapFileError::Json(e.to_string()))?;
        if file.format != FORMAT {
            return Err(MapFileError::Format(file.format));
        }
        let n = file.cage.len();
        let check = |field, v: &[[f64; 2]]| {
            if v.len() == n {
                Ok(())
            } else {
                Err(MapFileError::Length {
                    field,
                    got: v.len(),
                    cage: n,
                })
            }
        };
        check("l", &file.l)?;
        match (&file.psi, &file.nu) {
            (Some(p), None) => check("psi", p)?,
            (None, Some(v)) => check("nu", v)?,
            _ => return Err(MapFileError::Anti),
        }
        let finite = |v: &[[f64; 2]]| v.iter().flatten().all(|x| x.is_finite());
        let all = [
            &file.cage,
            &file.l,
            &file.polygon,
            file.psi.as_ref().or(file.nu.as_ref()).expect("checked"),
        ];
        if !all.iter().all(|v| finite(v)) || !finite(&[file.anchor, file.value_at_anchor]) {
            return Err(MapFileError::NotFinite);
        }
        Ok(file)
    }

    /// The JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a map file serializes")
    }

    /// The map it describes.
    pub fn map(&self) -> LogHarmonicMap {
        let list = |v: &[[f64; 2]]| v.iter().map(complex).collect::<Vec<_>>();
        LogHarmonicMap {
            cage: list(&self.cage),
            l: list(&self.l),
            anti: match (&self.psi, &self.nu) {
                (Some(p), _) => Antiholomorphic::Psi(list(p)),
                (_, Some(v)) => Antiholomorphic::Nu(list(v)),
                _ => unreachable!("checked on reading"),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::c;

    #[test]
    fn a_map_round_trips_and_bad_files_are_refused() {
        let cage = vec![c(-1.0, -1.0), c(1.0, -1.0), c(1.0, 1.0), c(-1.0, 1.0)];
        for anti in [
            Antiholomorphic::Psi(vec![c(0.1, 0.0); 4]),
            Antiholomorphic::Nu(vec![c(0.0, 0.2); 4]),
        ] {
            let map = LogHarmonicMap {
                cage: cage.clone(),
                l: vec![c(0.3, -0.1), c(0.2, 0.0), c(0.1, 0.1), c(0.0, 0.2)],
                anti,
            };
            let file = MapFile::new("h", &map, c(0.0, 0.0), c(0.5, 0.25), &cage);
            let back = MapFile::from_json_str(&file.to_json()).unwrap();
            assert_eq!(back, file);
            assert_eq!(back.map(), map);
        }
        let good = MapFile::new(
            "h",
            &LogHarmonicMap {
                cage: cage.clone(),
                l: vec![c(0.0, 0.0); 4],
                anti: Antiholomorphic::Psi(vec![c(0.0, 0.0); 4]),
            },
            c(0.0, 0.0),
            c(0.0, 0.0),
            &cage,
        );
        let mut wrong = good.clone();
        wrong.format = "bdh-map/2".into();
        assert!(matches!(
            MapFile::from_json_str(&wrong.to_json()),
            Err(MapFileError::Format(_))
        ));
        let mut short = good.clone();
        short.l.pop();
        assert!(matches!(
            MapFile::from_json_str(&short.to_json()),
            Err(MapFileError::Length { field: "l", .. })
        ));
        let mut both = good.clone();
        both.nu = Some(vec![[0.0, 0.0]; 4]);
        assert_eq!(
            MapFile::from_json_str(&both.to_json()),
            Err(MapFileError::Anti)
        );
        assert!(matches!(
            MapFile::from_json_str("{\"format\": 3}"),
            Err(MapFileError::Json(_))
        ));
    }
}
