//! The cell's named tests against closed forms on the bonded simple cubic
//! lattice (tests/suite/cell_deformation.rs): oedometric and isotropic
//! moduli, a stress-controlled face holding its target, tension up to the
//! simultaneous failure of the axial bonds.

use crate::cell_deformation::{dashpot, lattice, stiffnesses};
use shsdem::dem::MaterialParams;
use shsdem::experiment::cell_loading::{CellProtocol, CellRun, CellTest, load_cell};
use shsdem::experiment::{AnalysisParams, BondParams, Silent};
use std::sync::atomic::AtomicBool;

/// The run and the lattice spacing, the strain rate and the contact
/// dashpot c_n = 2 beta sqrt(m_c kn).
fn run(test: CellTest, strain_max: f64, steps: f64) -> (CellRun, f64, f64, f64) {
    let (mut sim, a) = lattice(4, 1);
    let rate = strain_max / (steps * sim.dt());
    let cn = dashpot(&MaterialParams::default(), sim.state().mass[0]);
    let mut protocol = CellProtocol::new(test, rate, strain_max);
    protocol.output_strain_interval = strain_max / 20.0;
    let index: Vec<usize> = (0..sim.state().len()).collect();
    let run = load_cell(
        &mut sim,
        &index,
        protocol,
        &AnalysisParams::default(),
        &BondParams::default(),
        &AtomicBool::new(false),
        &mut Silent,
    )
    .unwrap();
    (run, a, rate, cn)
}

fn rel(a: f64, b: f64) -> f64 {
    (a / b - 1.0).abs()
}

/// `oedometric`: sigma_zz = (kn + kn_b A) eps_zz / a with the lateral
/// stresses zero; what the loading rate adds is the contact dashpot on the
/// closing speed eps_dot a, c_n eps_dot / a (1.5e-3 of the stress here).
#[test]
fn oedometric_lattice_modulus() {
    let (kn, kb) = stiffnesses(&MaterialParams::default());
    let (r, a, rate, cn) = run(CellTest::Oedometric, 1e-3, 4000.0);
    let last = r.rows.last().unwrap();
    let dashpot = cn * rate / a;
    let want = (kn + kb) / a * last.strain + dashpot;
    println!(
        "oedometric: sigma_zz {:.9e} Pa vs {want:.9e} Pa at strain {:.4e} (dashpot {:.2e} of it)",
        last.stress,
        last.strain,
        dashpot / want
    );
    assert!(rel(last.stress, want) < 1e-4, "{} vs {want}", last.stress);
    assert!(last.stress_xx.abs() < 1e-9 * last.stress);
    assert_eq!(r.rows.iter().filter(|w| w.consolidating).count(), 0);
}

/// A triaxial test on the lattice: consolidation to the confining
/// stress, then axial strain; the lateral stresses hold the target within
/// 1 % of the axial stress, and the lateral strain is the closed form
/// confining a (1 - eps_yy) (1 - eps_zz) / (kn + kn_b A) (the force of a
/// chain over its deformed face).
#[test]
fn triaxial_lattice_holds_the_confining_stress() {
    let (kn, kb) = stiffnesses(&MaterialParams::default());
    let confining = 2e3;
    let (r, a, _, _) = run(CellTest::Triaxial { confining }, 1e-3, 4000.0);
    let main: Vec<_> = r.rows.iter().filter(|w| !w.consolidating).collect();
    assert!(main.len() > 10, "{} rows of the main phase", main.len());
    let last = main.last().unwrap();
    let lateral = confining * a * (1.0 - last.strain_yy) * (1.0 - last.strain_zz) / (kn + kb);
    println!(
        "triaxial: sigma_xx {:.6e} Pa (target {confining}), eps_xx {:.6e} (closed form {lateral:.6e}), sigma_zz {:.6e}",
        last.stress_xx, last.strain_xx, last.stress_zz
    );
    for w in &main {
        assert!(
            (w.stress_xx - confining).abs() < 0.01 * last.stress_zz,
            "row at {}: sigma_xx {}",
            w.strain,
            w.stress_xx
        );
    }
    assert!(
        rel(last.strain_xx, lateral) < 1e-4,
        "{} vs {lateral}",
        last.strain_xx
    );
    assert!(rel(last.stress_xx, confining) < 1e-4);
}

/// `tension`: |sigma_zz| = kn_b A eps / a (the contacts open), until every
/// axial bond fails at once at eps = sigma_t / E_b.
#[test]
fn tension_lattice_until_the_axial_bonds_fail() {
    let m = MaterialParams::default();
    let (_, kb) = stiffnesses(&m);
    let fail = m.tensile_strength / m.bond_modulus;
    let steps = 6000.0;
    let (r, a, _, _) = run(CellTest::Tension { confined: false }, 1.5 * fail, steps);
    let before: Vec<_> = r
        .rows
        .iter()
        .filter(|w| w.broken_tension == 0 && w.strain > 0.0)
        .collect();
    let w = before.last().unwrap();
    let want = kb / a;
    println!(
        "tension: {:.9e} Pa vs {want:.9e}; {} events",
        w.stress / w.strain,
        r.events.len()
    );
    assert!(rel(w.stress / w.strain, want) < 1e-4);
    // all 64 axial bonds at the same strain, no lateral one
    assert_eq!(r.events.len(), 64);
    let first = r
        .events
        .iter()
        .map(|e| e.strain)
        .fold(f64::INFINITY, f64::min);
    let last = r.events.iter().map(|e| e.strain).fold(0.0, f64::max);
    // within one step's strain of the closed form (the run's rate is
    // strain_max / (steps dt))
    let step_strain = 1.5 * fail / steps;
    println!(
        "failures between {first:.6e} and {last:.6e}, closed form {fail:.6e} (a step: {step_strain:.1e})"
    );
    assert!((first - fail).abs() < step_strain + 1e-4 * fail);
    assert!((last - first).abs() < step_strain);
}
