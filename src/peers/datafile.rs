//! LAMMPS-format data files of a [`PeerScene`] (atoms with diameters and
//! densities, every bond) and, for the tests (feature `test-support`), a
//! parser that reads them back, so a round trip can prove the export loses
//! nothing. Numbers are written in Rust's
//! shortest round-trip form, so reading them back gives the same f64 bits.
//!
//! Two layouts:
//! - [`DataLayout::BpmSphere`] (LAMMPS BPM): `atom_style bpm/sphere`, Atoms
//!   columns `id mol type diameter density x y z`, one bond type (the
//!   coefficients go in the input script; the reference state is taken at
//!   the first `run`);
//! - [`DataLayout::HybridSphereBond`] (LIGGGHTS `hybrid granular molecular`,
//!   Debian LAMMPS `hybrid sphere bond`): columns `id type x y z diameter
//!   density mol`, one harmonic bond type per bond (`Bond Coeffs`: K r0 with
//!   K = k / 2), because each bond has its own rest length.

use super::scene::PeerScene;
#[cfg(feature = "test-support")]
pub use read_back::{DataContents, read_data_file};
use std::fmt::Write as _;

/// Which column layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataLayout {
    /// LAMMPS `atom_style bpm/sphere`.
    BpmSphere,
    /// `hybrid granular molecular` (LIGGGHTS) / `hybrid sphere bond` (LAMMPS).
    HybridSphereBond,
}

/// The data file text. `atom_types` is 3 (LAMMPS) or 4 (LIGGGHTS: type 4
/// is the mesh wall's material).
pub fn data_file(scene: &PeerScene, layout: DataLayout, atom_types: usize, title: &str) -> String {
    let mut s = String::new();
    let n = scene.n();
    let nb = scene.bonds.len();
    let bond_types = match layout {
        DataLayout::BpmSphere => 1,
        DataLayout::HybridSphereBond => nb.max(1),
    };
    let _ = writeln!(s, "{title}\n");
    let _ = writeln!(
        s,
        "{n} atoms\n{atom_types} atom types\n{nb} bonds\n{bond_types} bond types\n"
    );
    let _ = writeln!(s, "0 {:e} xlo xhi", scene.lx);
    let _ = writeln!(s, "0 {:e} ylo yhi", scene.ly);
    let _ = writeln!(s, "{:e} {:e} zlo zhi\n", scene.zlo, scene.zhi);
    let d = 2.0 * scene.radius;
    let rho = scene.density;
    match layout {
        DataLayout::BpmSphere => {
            let _ = writeln!(s, "Atoms # bpm/sphere\n");
            for (k, (p, t)) in scene.positions.iter().zip(&scene.types).enumerate() {
                let _ = writeln!(
                    s,
                    "{} 0 {t} {d:e} {rho:e} {:e} {:e} {:e}",
                    k + 1,
                    p[0],
                    p[1],
                    p[2]
                );
            }
        }
        DataLayout::HybridSphereBond => {
            let _ = writeln!(s, "Bond Coeffs\n");
            for (k, b) in scene.bonds.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "{} {:e} {:e}",
                    k + 1,
                    0.5 * scene.central_k(),
                    b.rest_length
                );
            }
            let _ = writeln!(s, "\nAtoms\n");
            for (k, (p, t)) in scene.positions.iter().zip(&scene.types).enumerate() {
                let _ = writeln!(
                    s,
                    "{} {t} {:e} {:e} {:e} {d:e} {rho:e} 0",
                    k + 1,
                    p[0],
                    p[1],
                    p[2]
                );
            }
        }
    }
    let _ = writeln!(s, "\nVelocities\n");
    match &scene.continuation {
        // a continued run: the velocities of its checkpoint
        Some(c) => {
            for (k, (v, w)) in c.velocities.iter().zip(&c.angular_velocities).enumerate() {
                let _ = writeln!(
                    s,
                    "{} {:e} {:e} {:e} {:e} {:e} {:e}",
                    k + 1,
                    v[0],
                    v[1],
                    v[2],
                    w[0],
                    w[1],
                    w[2]
                );
            }
        }
        // the top grips move from step 0 on, as in the native run (their
        // velocity enters the first force evaluation through the dashpots)
        None => {
            for (k, t) in scene.types.iter().enumerate() {
                let vz = if *t == 3 { -scene.wall_speed } else { 0.0 };
                let _ = writeln!(s, "{} 0 0 {vz:e} 0 0 0", k + 1);
            }
        }
    }
    if nb > 0 {
        let _ = writeln!(s, "\nBonds\n");
        for (k, b) in scene.bonds.iter().enumerate() {
            let t = match layout {
                DataLayout::BpmSphere => 1,
                DataLayout::HybridSphereBond => k + 1,
            };
            let _ = writeln!(s, "{} {t} {} {}", k + 1, b.i + 1, b.j + 1);
        }
    }
    s
}

/// Reading a data file back (the export round-trip test).
#[cfg(feature = "test-support")]
mod read_back {
    use crate::error::{Error, Result};
    use crate::peers::scene::SceneBond;
    use std::path::Path;

    /// What a data file holds, read back.
    #[derive(Debug, Clone, PartialEq)]
    pub struct DataContents {
        /// Box bounds [lo, hi] per axis, m.
        pub bounds: [[f64; 2]; 3],
        /// Centres by atom id order, m.
        pub positions: Vec<[f64; 3]>,
        /// Diameters, m.
        pub diameters: Vec<f64>,
        /// Densities, kg/m^3.
        pub densities: Vec<f64>,
        /// Atom types.
        pub types: Vec<u8>,
        /// Bonds (0-based i, j, rest length from `Bond Coeffs` or NaN when the
        /// file has none).
        pub bonds: Vec<SceneBond>,
        /// `Velocities` rows by atom id: vx vy vz (m/s), wx wy wz (rad/s).
        pub velocities: Vec<[f64; 6]>,
    }

    fn bad(path: &Path, reason: impl Into<String>) -> Error {
        Error::Format {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// Parse a data file written by [`data_file`](super::data_file) (either layout).
    pub fn read_data_file(path: &Path) -> Result<DataContents> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut lines = text.lines().skip(1).peekable();
        let mut n_atoms = 0usize;
        let mut n_bonds = 0usize;
        let mut bounds = [[0.0; 2]; 3];
        let num = |t: &str| -> Result<f64> {
            t.parse::<f64>()
                .map_err(|_| bad(path, format!("not a number: {t:?}")))
        };
        let int = |t: &str| -> Result<usize> {
            t.parse::<usize>()
                .map_err(|_| bad(path, format!("not an integer: {t:?}")))
        };
        // header
        while let Some(l) = lines.peek() {
            let l = l.trim();
            let w: Vec<&str> = l.split_whitespace().collect();
            if l.is_empty() {
                lines.next();
                continue;
            }
            if w[0].chars().next().is_some_and(|c| c.is_alphabetic()) {
                break; // a section
            }
            match &w[1..] {
                ["atoms"] => n_atoms = int(w[0])?,
                ["bonds"] => n_bonds = int(w[0])?,
                [_, "xlo", "xhi"] => bounds[0] = [num(w[0])?, num(w[1])?],
                [_, "ylo", "yhi"] => bounds[1] = [num(w[0])?, num(w[1])?],
                [_, "zlo", "zhi"] => bounds[2] = [num(w[0])?, num(w[1])?],
                _ => {}
            }
            lines.next();
        }
        let mut out = DataContents {
            bounds,
            positions: vec![[0.0; 3]; n_atoms],
            diameters: vec![0.0; n_atoms],
            densities: vec![0.0; n_atoms],
            types: vec![0; n_atoms],
            bonds: Vec::with_capacity(n_bonds),
            velocities: vec![[0.0; 6]; n_atoms],
        };
        let mut rest: Vec<f64> = Vec::new();
        let mut seen = vec![false; n_atoms];
        while let Some(l) = lines.next() {
            let l = l.trim();
            if l.is_empty() {
                continue;
            }
            let section = l.split('#').next().unwrap_or("").trim().to_string();
            let bpm = l.contains("bpm/sphere");
            // the body: rows until the next blank line after data rows
            let mut rows: Vec<Vec<&str>> = Vec::new();
            while let Some(r) = lines.peek() {
                let r = r.trim();
                if r.is_empty() {
                    lines.next();
                    if !rows.is_empty() {
                        break;
                    }
                    continue;
                }
                if r.chars().next().is_some_and(|c| c.is_alphabetic()) {
                    break;
                }
                rows.push(r.split_whitespace().collect());
                lines.next();
            }
            match section.as_str() {
                "Atoms" => {
                    for w in rows {
                        let (id, t, d, rho, x) = if bpm {
                            if w.len() < 8 {
                                return Err(bad(path, "bpm/sphere Atoms row needs 8 columns"));
                            }
                            (
                                int(w[0])?,
                                int(w[2])?,
                                num(w[3])?,
                                num(w[4])?,
                                [num(w[5])?, num(w[6])?, num(w[7])?],
                            )
                        } else {
                            if w.len() < 8 {
                                return Err(bad(path, "hybrid Atoms row needs 8 columns"));
                            }
                            (
                                int(w[0])?,
                                int(w[1])?,
                                num(w[5])?,
                                num(w[6])?,
                                [num(w[2])?, num(w[3])?, num(w[4])?],
                            )
                        };
                        if id == 0 || id > n_atoms {
                            return Err(bad(path, format!("atom id {id} outside 1..={n_atoms}")));
                        }
                        let k = id - 1;
                        out.positions[k] = x;
                        out.diameters[k] = d;
                        out.densities[k] = rho;
                        out.types[k] = t as u8;
                        seen[k] = true;
                    }
                }
                "Velocities" => {
                    for w in rows {
                        if w.len() < 7 {
                            return Err(bad(path, "Velocities row needs 7 columns"));
                        }
                        let id = int(w[0])?;
                        if id == 0 || id > n_atoms {
                            return Err(bad(path, format!("atom id {id} outside 1..={n_atoms}")));
                        }
                        for (c, t) in w[1..7].iter().enumerate() {
                            out.velocities[id - 1][c] = num(t)?;
                        }
                    }
                }
                "Bond Coeffs" => {
                    for w in rows {
                        if w.len() >= 3 {
                            let t = int(w[0])?;
                            if rest.len() < t {
                                rest.resize(t, f64::NAN);
                            }
                            rest[t - 1] = num(w[2])?;
                        }
                    }
                }
                "Bonds" => {
                    for w in rows {
                        if w.len() < 4 {
                            return Err(bad(path, "Bonds row needs 4 columns"));
                        }
                        let t = int(w[1])?;
                        let (i, j) = (int(w[2])? - 1, int(w[3])? - 1);
                        out.bonds.push(SceneBond {
                            i,
                            j,
                            rest_length: rest.get(t - 1).copied().unwrap_or(f64::NAN),
                        });
                    }
                }
                _ => {}
            }
        }
        if seen.iter().any(|s| !s) {
            return Err(bad(path, "some atoms are missing from the Atoms section"));
        }
        if out.bonds.len() != n_bonds {
            return Err(bad(
                path,
                format!("header says {n_bonds} bonds, Bonds has {}", out.bonds.len()),
            ));
        }
        Ok(out)
    }
}
