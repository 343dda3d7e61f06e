//! Files of a compression run: `curve.csv`, `events.csv`,
//! `bond_stress_<strain>.csv` and the optional `dump.lammpstrj` (LAMMPS text
//! dump, readable by OVITO). Every table is written atomically
//! ([`crate::io`]); the dump grows under a `.partial` name and is renamed
//! when the run ends.

use super::compression::{BondStressSnapshot, CompressionRun};
use super::setup::Member;
use super::summary::CurveAnalysis;
use crate::dem::System;
use crate::dem::laws::{BondLaw, ContactLaw};
use crate::error::{Error, Result};
use crate::io::{write_atomic, write_csv};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// File name of the bond-stress table at a requested strain.
pub fn bond_stress_name(target_strain: f64) -> String {
    format!("bond_stress_{target_strain:.3}.csv")
}

/// Write the curve, the events and the bond-stress snapshots into `dir`;
/// returns the paths written.
pub fn write_tables(dir: &Path, run: &CompressionRun) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let curve = dir.join("curve.csv");
    write_csv(&curve, &run.rows)?;
    out.push(curve);
    let events = dir.join("events.csv");
    write_table(&events, &run.events)?;
    out.push(events);
    for s in &run.snapshots {
        out.push(write_snapshot(dir, s)?);
    }
    Ok(out)
}

fn write_snapshot(dir: &Path, s: &BondStressSnapshot) -> Result<PathBuf> {
    let path = dir.join(bond_stress_name(s.target_strain));
    write_table(&path, &s.rows)?;
    Ok(path)
}

/// Write `rows` as CSV; a table without rows still gets its header (a
/// reader sees the columns), taken from the row type's field names.
fn write_table<R: Serialize + Default>(path: &Path, rows: &[R]) -> Result<()> {
    if rows.is_empty() {
        return write_atomic(path, &csv_header::<R>(path)?);
    }
    write_csv(path, rows)
}

/// The CSV header line (with its newline) of row type `R`: the serde field
/// names, as [`write_csv`] writes them above the rows.
fn csv_header<R: Serialize + Default>(path: &Path) -> Result<Vec<u8>> {
    let format = |e: &dyn std::fmt::Display| Error::Format {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(R::default()).map_err(|e| format(&e))?;
    let mut bytes = w.into_inner().map_err(|e| format(&e))?;
    let end = bytes
        .iter()
        .position(|&b| b == b'\n')
        .map_or(bytes.len(), |k| k + 1);
    bytes.truncate(end);
    Ok(bytes)
}

/// Appends LAMMPS text-dump frames (`ITEM: ATOMS id type radius x y z vx vy
/// vz fx fy fz`; id = the sphere's index in the packing + 1; type 1 free, 2
/// bottom platen, 3 top platen).
pub struct DumpWriter {
    path: PathBuf,
    partial: PathBuf,
    file: std::io::BufWriter<std::fs::File>,
    error: Option<std::io::Error>,
}

impl DumpWriter {
    /// Start `path` (written as `<path>.partial` until [`DumpWriter::finish`]).
    pub fn create(path: &Path) -> Result<Self> {
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let file = std::fs::File::create(&partial).map_err(|e| Error::io(&partial, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            partial,
            file: std::io::BufWriter::new(file),
            error: None,
        })
    }

    /// Append one frame.
    pub fn frame<C: ContactLaw, B: BondLaw>(
        &mut self,
        sim: &System<C, B>,
        member: &[Member],
        packing_index: &[usize],
    ) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.write_frame(sim, member, packing_index) {
            self.error = Some(e);
        }
    }

    fn write_frame<C: ContactLaw, B: BondLaw>(
        &mut self,
        sim: &System<C, B>,
        member: &[Member],
        packing_index: &[usize],
    ) -> std::io::Result<()> {
        let st = sim.state();
        let l = sim.periodic_box().lengths;
        let (zlo, zhi) = (sim.walls()[0].point.z, sim.walls()[1].point.z);
        let f = &mut self.file;
        writeln!(f, "ITEM: TIMESTEP\n{}", sim.step_count())?;
        writeln!(f, "ITEM: NUMBER OF ATOMS\n{}", st.len())?;
        writeln!(f, "ITEM: BOX BOUNDS pp pp ff")?;
        writeln!(f, "0 {}\n0 {}\n{} {}", l[0], l[1], zlo, zhi)?;
        writeln!(f, "ITEM: ATOMS id type radius x y z vx vy vz fx fy fz")?;
        for (i, m) in member.iter().enumerate().take(st.len()) {
            let t = match m {
                Member::Free => 1,
                Member::Bottom => 2,
                Member::Top => 3,
            };
            let (p, v, fo) = (st.position[i], st.velocity[i], st.force[i]);
            writeln!(
                f,
                "{} {t} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
                packing_index[i] + 1,
                st.radius[i],
                p.x,
                p.y,
                p.z,
                v.x,
                v.y,
                v.z,
                fo.x,
                fo.y,
                fo.z
            )?;
        }
        Ok(())
    }

    /// Flush and rename onto the final name.
    pub fn finish(mut self) -> Result<PathBuf> {
        if let Some(e) = self.error.take() {
            return Err(Error::io(&self.partial, e));
        }
        self.file.flush().map_err(|e| Error::io(&self.partial, e))?;
        std::fs::rename(&self.partial, &self.path).map_err(|e| Error::io(&self.path, e))?;
        Ok(self.path)
    }
}

/// The paper's Figs. 5, 6 and 10 for this run: `stress_strain`,
/// `coordination` and `consolidation` (PNG and SVG each).
pub fn write_figures(
    dir: &Path,
    run: &CompressionRun,
    analysis: &CurveAnalysis,
) -> Result<Vec<PathBuf>> {
    use crate::report::plots::{Figure, Series, SeriesStyle, save};
    let mut out = Vec::new();
    let curve: Vec<(f64, f64)> = run.rows.iter().map(|r| (r.strain, r.stress)).collect();
    let mut fig = Figure::new(
        "Uniaxial compression",
        "axial strain eps_zz",
        "stress sigma_zz (Pa)",
    )
    .with(Series {
        label: "sigma_zz (top platen)".into(),
        points: curve,
        style: SeriesStyle::Line,
        color: Some(0),
    });
    if let Some(m) = &analysis.modulus {
        let e1 = analysis
            .strength
            .as_ref()
            .map_or(m.strain_max, |s| s.strain_c)
            .max(m.strain_max);
        let e0 = (-m.intercept / m.modulus).max(0.0);
        fig = fig
            .with(Series {
                label: format!("E = {:.4e} Pa", m.modulus),
                points: vec![
                    (e0, m.intercept + m.modulus * e0),
                    (e1, m.intercept + m.modulus * e1),
                ],
                style: SeriesStyle::Dashed,
                color: Some(1),
            })
            .note(format!("E = {:.4e} Pa (R^2 {:.4})", m.modulus, m.r2));
    }
    if let Some(s) = &analysis.strength {
        fig = fig
            .with(Series {
                label: format!("sigma_c = {:.4e} Pa", s.sigma_c),
                points: vec![(s.strain_c, s.sigma_c)],
                style: SeriesStyle::Highlight,
                color: Some(2),
            })
            .note(format!(
                "sigma_c = {:.4e} Pa at eps = {:.4}",
                s.sigma_c, s.strain_c
            ));
    }
    out.extend(save(&fig, &dir.join("stress_strain"))?);

    let zc =
        Figure::new("Cohesive coordination number", "axial strain eps_zz", "z_c").with(Series {
            label: "z_c (intact bonds)".into(),
            points: run.rows.iter().map(|r| (r.strain, r.z_c)).collect(),
            style: SeriesStyle::Line,
            color: Some(0),
        });
    out.extend(save(&zc, &dir.join("coordination"))?);

    if let (Some(c), Some(s)) = (&analysis.consolidation, &analysis.strength) {
        let pts: Vec<(f64, f64)> = run
            .rows
            .iter()
            .filter(|r| r.stress > s.sigma_c)
            .map(|r| ((r.stress / s.sigma_c).ln(), 1.0 / r.phi))
            .collect();
        let (x0, x1) =
            c.x.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| {
                    (a.0.min(x), a.1.max(x))
                });
        let fig = Figure::new(
            "Plastic consolidation (Eq. 8)",
            "ln(sigma_zz / sigma_c)",
            "1 / phi",
        )
        .with(Series {
            label: "curve (sigma_zz > sigma_c)".into(),
            points: pts,
            style: SeriesStyle::Markers,
            color: Some(0),
        })
        .with(Series {
            label: format!("fit: lambda = {:.4}", c.lambda),
            points: vec![
                (x0, c.inv_phi_c - c.lambda * x0),
                (x1, c.inv_phi_c - c.lambda * x1),
            ],
            style: SeriesStyle::Line,
            color: Some(1),
        })
        .note(format!(
            "lambda = {:.4} (R^2 {:.4}, {} rows)",
            c.lambda, c.r2, c.n
        ));
        out.extend(save(&fig, &dir.join("consolidation"))?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::compression::EventRow;
    use crate::experiment::probes::BondStressRow;

    #[test]
    fn empty_tables_keep_the_header_of_their_row_type() {
        let dir = tempfile::tempdir().unwrap();
        let events = dir.path().join("events.csv");
        write_table::<EventRow>(&events, &[]).unwrap();
        assert_eq!(
            std::fs::read_to_string(&events).unwrap(),
            "step,time,strain,bond,i,j,mode,x,y,z,sigma_t_max,sigma_s_max,utilisation,criterion,energy\n"
        );
        let bonds = dir.path().join("bond_stress_0.100.csv");
        write_table::<BondStressRow>(&bonds, &[]).unwrap();
        assert_eq!(
            std::fs::read_to_string(&bonds).unwrap(),
            "bond,i,j,tension_ratio,shear_ratio,normal_force\n"
        );
        // with rows, the same header above them
        let row = BondStressRow {
            bond: 3,
            ..Default::default()
        };
        write_table(&bonds, &[row]).unwrap();
        let text = std::fs::read_to_string(&bonds).unwrap();
        assert_eq!(
            text.lines().next(),
            Some("bond,i,j,tension_ratio,shear_ratio,normal_force")
        );
        assert_eq!(text.lines().count(), 2);
    }
}
