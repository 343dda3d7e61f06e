//! `shsdem export`: a [`PeerScene`] written as a peer's data file, its
//! parameters as commented `variable` lines (`params.in`) and the input
//! script template from `lammps_inputs/` (copied verbatim, it `include`s
//! params.in), plus `scene.json` (the scene as the native side sees it);
//! for a run continued in LAMMPS BPM from a checkpoint, also `state.in`
//! ([`super::continuation`]).

use super::Peer;
use super::datafile::{DataLayout, data_file};
use super::scene::PeerScene;
use crate::error::{Error, Result};
use crate::experiment::params::BondLawKind;
use crate::experiment::{AnySpecimen, ExperimentParams};
use crate::io::{program_version, write_atomic};
use crate::shs::Packing;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Template of the LAMMPS BPM compression (bond_style bpm/rotational).
pub const TEMPLATE_LAMMPS_BPM: &str = include_str!("../../lammps_inputs/compress_bpm.in");
/// Template of a native run continued in LAMMPS BPM from its checkpoint.
pub const TEMPLATE_LAMMPS_BPM_CONTINUE: &str = include_str!("../../lammps_inputs/continue_bpm.in");
/// Template of the Debian LAMMPS compression (harmonic central bonds).
pub const TEMPLATE_LAMMPS_CENTRAL: &str = include_str!("../../lammps_inputs/compress_central.in");
/// Template of the LIGGGHTS compression (harmonic central bonds, mesh top wall).
pub const TEMPLATE_LIGGGHTS: &str = include_str!("../../lammps_inputs/compress_liggghts.in");

/// Input script name in the export directory.
pub const SCRIPT: &str = "in.compress";
/// Data file name.
pub const DATA: &str = "data.compress";
/// Parameter file name.
pub const PARAMS: &str = "params.in";
/// The checkpoint's state of a continued LAMMPS BPM scene.
pub const STATE: &str = "state.in";
/// The curve the script writes.
pub const CURVE: &str = "curve.txt";

struct Vars(String);

impl Vars {
    fn num(&mut self, name: &str, v: f64, comment: &str) {
        let _ = writeln!(self.0, "variable {name:<16} equal {v:e}   # {comment}");
    }
    fn int(&mut self, name: &str, v: u64, comment: &str) {
        let _ = writeln!(self.0, "variable {name:<16} equal {v}   # {comment}");
    }
    fn raw(&mut self, name: &str, v: &str, comment: &str) {
        let _ = writeln!(self.0, "variable {name:<16} string {v}\n# ^ {comment}");
    }
    fn string(&mut self, name: &str, v: &str, comment: &str) {
        let _ = writeln!(self.0, "variable {name:<16} string {v}   # {comment}");
    }
}

/// The `params.in` text of a scene for a peer.
pub fn params_in(scene: &PeerScene, peer: Peer, header: &str) -> String {
    let mut v = Vars(String::new());
    let _ = writeln!(v.0, "# {header}");
    let _ = writeln!(
        v.0,
        "# Parameters of the scene, SI units, mapped from shsdem's laws (see validation/cross_code.md).\n"
    );
    if let Some(k) = &scene.continuation {
        let _ = writeln!(
            v.0,
            "# A native run continued from its checkpoint. What these files cannot hold:"
        );
        for l in &k.lost {
            let _ = writeln!(v.0, "#  - {l}");
        }
        let _ = writeln!(v.0);
        v.int("step0", k.step0, "native step at this run's step 0");
        v.num(
            "strain0",
            k.strain0,
            "axial strain at step 0 (strain = strain0 + v dt step / height)",
        );
    }
    let c = &scene.contact;
    v.num("dt", scene.dt, "time step, s (the native run's)");
    v.int("steps", scene.steps, "steps to the final strain");
    v.int(
        "steps_per_row",
        scene.steps_per_row,
        "steps between curve rows",
    );
    v.int(
        "n_bonds",
        scene.bonds.len() as u64,
        "bonds in the data file",
    );
    v.int(
        "thermo_every",
        (scene.steps / 20).max(1),
        "steps between screen lines",
    );
    v.num("vz", -scene.wall_speed, "top platen velocity, m/s (down)");
    v.num("wall_bottom", scene.wall_bottom, "bottom wall plane z, m");
    v.num("wall_top", scene.wall_top, "top wall plane z at step 0, m");
    v.num(
        "height",
        scene.height,
        "initial height H0 (strain gauge), m",
    );
    v.num("area", scene.area, "cross-section Lx Ly, m^2");
    v.num("radius", scene.radius, "sphere radius R, m");
    v.num("skin", 0.2 * scene.radius, "neighbour skin, m");
    v.num(
        "comm_cutoff",
        scene.comm_cutoff(),
        "ghost cutoff above the longest stretched bond, m",
    );
    v.num("kn", c.kn, "contact kn = pi E_u R / 2, N/m");
    v.num("kt", c.kt, "contact kt = kn / kappa, N/m");
    v.num("kn_wall", c.kn_wall, "wall contact kn = pi E_u R, N/m");
    v.num("kt_wall", c.kt_wall, "wall contact kt, N/m");
    v.num("e", c.restitution, "restitution coefficient");
    v.num("mu", c.friction, "Coulomb friction coefficient");
    match peer {
        Peer::Lammps => {
            let b = &scene.bpm;
            let smooth = if scene.smooth { "yes" } else { "no" };
            v.string(
                "smooth",
                smooth,
                "bpm/rotational smooth (1 - B^4 softening)",
            );
            v.num("Kr", b.kr, "Kr = kn_b A, N/m");
            v.num("Ks", b.ks, "Ks = ks_b A, N/m");
            v.num("Kt", b.kt, "Kt = ks_b J, N m/rad");
            v.num("Kb", b.kb, "Kb = kn_b I, N m/rad");
            v.num("Fcr", b.fcr, "Fcr = sigma_t A, N");
            v.num("Fcs", b.fcs, "Fcs = sigma_s A, N");
            v.num(
                "Tct",
                b.tct,
                "Tct = sigma_s J / r_b, N m (7th coeff: twist)",
            );
            v.num(
                "Tcb",
                b.tcb,
                "Tcb = sigma_t I / r_b, N m (8th coeff: bending)",
            );
        }
        Peer::LammpsDebian | Peer::Liggghts => {
            v.num(
                "k_bond",
                scene.central_k(),
                "central spring k = kn_b A, N/m (Bond Coeffs K = k/2)",
            );
            v.num(
                "gamman",
                c.gamman,
                "LIGGGHTS gamman sphere-sphere = 2 beta sqrt(kn / m_eff), 1/s",
            );
            v.num(
                "gamman_wall",
                c.gamman_wall,
                "LIGGGHTS gamman sphere-wall, 1/s",
            );
            v.num("lx", scene.lx, "box side x, m");
            v.num("ly", scene.ly, "box side y, m");
            // LIGGGHTS property/global peratomtypepair matrices over types
            // 1-3 (spheres) and 4 (walls)
            let m = |sphere: f64, wall: f64| -> String {
                let mut out = Vec::new();
                for a in 1..=4 {
                    for b in 1..=4 {
                        out.push(format!(
                            "{:e}",
                            if a == 4 || b == 4 { wall } else { sphere }
                        ));
                    }
                }
                format!("\"{}\"", out.join(" "))
            };
            v.raw(
                "kn_matrix",
                &m(c.kn, c.kn_wall),
                "LIGGGHTS kn, 4x4 over atom types (4 = walls), N/m",
            );
            v.raw("kt_matrix", &m(c.kt, c.kt_wall), "LIGGGHTS kt, N/m");
            v.raw(
                "gamman_matrix",
                &m(c.gamman, c.gamman_wall),
                "LIGGGHTS gamman, 1/s",
            );
            v.raw(
                "zero_matrix",
                &m(0.0, 0.0),
                "LIGGGHTS gammat: no tangential dashpot",
            );
            v.raw(
                "mu_matrix",
                &m(c.friction, c.friction),
                "LIGGGHTS coefficientFriction",
            );
        }
    }
    v.0
}

/// An ASCII STL of the top wall: two triangles covering the box in x, y
/// at z = `z` (LIGGGHTS moving mesh), exactly the periodic box's x-y extent.
pub fn wall_stl(lx: f64, ly: f64, z: f64) -> String {
    let (a, b) = (0.0, lx);
    let (c, d) = (0.0, ly);
    let mut s = String::from("solid top_wall\n");
    for tri in [
        [[a, c, z], [b, c, z], [b, d, z]],
        [[a, c, z], [b, d, z], [a, d, z]],
    ] {
        let _ = writeln!(s, "facet normal 0 0 -1\n outer loop");
        for p in tri {
            let _ = writeln!(s, "  vertex {:e} {:e} {:e}", p[0], p[1], p[2]);
        }
        let _ = writeln!(s, " endloop\nendfacet");
    }
    s.push_str("endsolid top_wall\n");
    s
}

/// Write the export of `scene` for `peer` into `dir`; returns the files.
pub fn export(scene: &PeerScene, peer: Peer, dir: &Path, header: &str) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let continued = scene.continuation.as_ref();
    let (layout, types, template) = match peer {
        Peer::Lammps if continued.is_some() => {
            (DataLayout::BpmSphere, 3, TEMPLATE_LAMMPS_BPM_CONTINUE)
        }
        Peer::Lammps => (DataLayout::BpmSphere, 3, TEMPLATE_LAMMPS_BPM),
        Peer::LammpsDebian => (DataLayout::HybridSphereBond, 3, TEMPLATE_LAMMPS_CENTRAL),
        Peer::Liggghts => (DataLayout::HybridSphereBond, 4, TEMPLATE_LIGGGHTS),
    };
    let mut files = Vec::new();
    let mut put = |name: &str, text: &str| -> Result<()> {
        let p = dir.join(name);
        write_atomic(&p, text.as_bytes())?;
        files.push(p);
        Ok(())
    };
    put(
        DATA,
        &data_file(scene, layout, types, &format!("LAMMPS data file: {header}")),
    )?;
    let swapped = law_substitution(peer, scene.bond_law);
    let params = params_in(scene, peer, header);
    match swapped {
        // said in the script and in params.in, not only as "bond law pfc"
        // in a header line (the console says it too)
        Some(note) => {
            let comment = comment_block(note);
            put(PARAMS, &format!("{comment}{params}"))?;
            put(SCRIPT, &format!("{comment}{template}"))?;
        }
        None => {
            put(PARAMS, &params)?;
            put(SCRIPT, template)?;
        }
    }
    if let (Peer::Lammps, Some(c)) = (peer, continued) {
        put(STATE, &super::continuation::state_in(c, header))?;
    }
    if peer == Peer::Liggghts {
        put(
            "top_wall.stl",
            &wall_stl(scene.lx, scene.ly, scene.wall_top),
        )?;
    }
    let json = serde_json::to_string_pretty(scene).map_err(|e| Error::Other(e.to_string()))?;
    put("scene.json", &json)?;
    Ok(files)
}

/// What LAMMPS runs for `--bond-law pfc`: it has no PFC parallel bond.
pub const PFC_AS_BPM: &str = "--bond-law pfc: LAMMPS has no PFC parallel bond. This scene runs \
    bond_style bpm/rotational with the pfc law's stiffnesses and strengths, so its bonds fail by \
    the summed criterion B = Fr/Fcr + |Fs|/Fcs + |Tb|/Tcb + |Tt|/Tct >= 1, not by the pfc law's \
    separate tension and shear criteria (Eqs. 4-5): sigma_c came out 24 % and 34 % lower than \
    the native pfc run's at (0.3, 0.13) and (0.4, 0.13) (validation/cross_code.md). The runs \
    are compared, not matched; --bond-law bpm gives the matched pair.";

/// The law the peer runs in place of the one asked for, said (`None` when
/// it runs the law asked for).
pub fn law_substitution(peer: Peer, law: BondLawKind) -> Option<&'static str> {
    (peer == Peer::Lammps && law == BondLawKind::Pfc).then_some(PFC_AS_BPM)
}

/// `text` as `#` comment lines of at most about 78 characters.
fn comment_block(text: &str) -> String {
    let mut out = String::from("#\n");
    let mut line = String::from("# NOTE:");
    for w in text.split_whitespace() {
        if line.len() + 1 + w.len() > 78 {
            out.push_str(&line);
            out.push('\n');
            line = String::from("#");
        }
        line.push(' ');
        line.push_str(w);
    }
    out.push_str(&line);
    out.push_str("\n#\n");
    out
}

/// The compression `params` would run on `packing` (read from `source`),
/// exported for `peer` into `dir`: the specimen is prepared as the native
/// run prepares it and its scene written. Returns the scene and the files.
pub fn export_compression(
    packing: &Packing,
    source: &str,
    params: &ExperimentParams,
    peer: Peer,
    dir: &Path,
) -> Result<(PeerScene, Vec<PathBuf>)> {
    one_speed(params)?;
    let specimen = AnySpecimen::prepare(packing, params)?;
    let scene = PeerScene::of_any(&specimen, params);
    let files = export(&scene, peer, dir, &header(packing, source, params))?;
    Ok((scene, files))
}

/// Refuse a platen speed that varies (`compression.consolidation`,
/// `compression.start_ramp_strain`): an exported
/// scene runs the platen at one speed for a fixed number of steps, and
/// the switch waits for the native sigma_c reading.
pub fn one_speed(params: &ExperimentParams) -> Result<()> {
    if params.compression.start_ramp_strain.is_some() {
        return Err(Error::Other(
            "parameter `start_ramp_strain` must be left out for a peer: the exported scenes \
             run one platen speed from the first step"
                .into(),
        ));
    }
    if params.compression.consolidation.is_some() {
        return Err(Error::Other(
            "parameter `consolidation` must be left out for a peer: the exported scenes run \
             one platen speed (the switch to the consolidation speed waits for the native \
             sigma_c reading)"
                .into(),
        ));
    }
    Ok(())
}

/// The header line of exported files: program, version, packing and law.
pub fn header(packing: &Packing, source: &str, params: &ExperimentParams) -> String {
    format!(
        "{} export of {source} (N = {}, phi = {}, tau = {}, seed {}), bond law {}",
        program_version(),
        packing.n,
        packing.phi,
        packing.tau,
        packing.seed,
        params.bond.law().name()
    )
}
