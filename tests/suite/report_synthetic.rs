//! `shsdem report` on a synthetic sweep directory: records written by hand
//! with known power laws plus noise, a few curves and bond-stress tables,
//! one failed and one missing case. The report's fits must be
//! `analysis::scaling_fit` on the same points, the verdict filter must
//! drop exactly the cases whose verdicts are false, and the figures and
//! the paper's values must be in the output.

use shsdem::analysis::{ScalingOptions, ScalingPoint, scaling_fit};
use shsdem::report::sweep::format::sig3;
use shsdem::report::sweep::{ReportOptions, write_report};
use shsdem::sweep::record::{CaseId, PeakRecord};
use shsdem::sweep::{Case, CaseRecord, Measured, SweepConfig};
use std::path::Path;

const SWEEP: &str = r#"
[sweep]
name = "synthetic"
description = "hand-made records"
[defaults]
n = 128
passes = 100
seeds = [1, 2, 3]
[[group]]
name = "points"
points = [[0.2, 0.14], [0.25, 0.11], [0.3, 0.13], [0.3, 0.11], [0.35, 0.1], [0.4, 0.13]]
report.kind = "scaling"
[[group]]
name = "size"
points = [[0.3, 0.13]]
n = [128, 256]
seeds = [1, 2]
report.kind = "finite_size"
[[group]]
name = "passes"
points = [[0.3, 0.13]]
passes = 200
seeds = [1, 2]
report.kind = "protocol"
[[group]]
name = "bond modulus"
points = [[0.3, 0.13]]
seeds = [1, 2]
report.kind = "sensitivity"
report.x = "material.bond_modulus"
report.x_label = "E_b (Pa)"
[[group.variant]]
label = "soft"
params = { material = { bond_modulus = 5e6 } }
[[group.variant]]
label = "stiff"
params = { material = { bond_modulus = 2e7 } }
"#;

/// The synthetic laws: E/E_b = A nu^MU, sigma_c/sigma_t = B nu^ALPHA, with
/// multiplicative noise.
const A: f64 = 2.0e-3;
const MU: f64 = 4.5;
const B: f64 = 5.0e-3;
const ALPHA: f64 = 3.0;

/// A reproducible noise factor in [0.9, 1.1] for case k.
fn noise(k: usize, salt: u64) -> f64 {
    let h = shsdem::sweep::config::fnv1a(format!("{k}-{salt}").as_bytes());
    0.9 + 0.2 * (h % 10_000) as f64 / 10_000.0
}

/// nu_c0 of a state point: spread over [0.5, 1.8].
fn nu_of(phi: f64, tau: f64) -> f64 {
    0.5 + 3.0 * (phi - 0.2) + 2.0 * (0.14 - tau)
}

fn measured(c: &Case) -> Measured {
    let p = c.experiment_params().unwrap();
    let nu = nu_of(c.phi, c.tau) * (1.0 + 0.01 * c.seed as f64);
    let e_b = p.bond.modulus();
    let s_t = p.bond.beam().tensile_strength;
    let e = A * e_b * nu.powf(MU) * noise(c.index, 1);
    let s = B * s_t * nu.powf(ALPHA) * noise(c.index, 2);
    let peak = |stress: f64| PeakRecord {
        stress,
        strain: 0.02,
        phi: c.phi * 1.02,
    };
    Measured {
        status: "completed".into(),
        reason: None,
        radius: 0.01,
        bonds: 100,
        height: 1.0,
        area: 1.0,
        phi0_nominal: c.phi,
        phi0_wall: c.phi,
        z_c0: nu / c.phi,
        z_c_shs: nu / c.phi * 1.05,
        z_py: Some(nu / c.phi * 0.95),
        nu_c0: nu,
        nu_c0_nominal: nu * 1.01,
        nu_c0_shs: nu * 1.05,
        spanning: true,
        bond_modulus: e_b,
        tensile_strength: s_t,
        e_tangent: Some(e),
        e_secant: Some(0.9 * e),
        e_initial: Some(1.1 * e),
        sigma_c_sustained: Some(peak(s)),
        sigma_c_first_drop: Some(peak(0.95 * s)),
        first_failure: Some(peak(0.8 * s)),
        lambda: Some(0.5 + 0.02 * (c.seed as f64 - 2.0)),
        lambda_r2: Some(0.99),
        convexity: Some(1.0),
        elastic_regime: true,
        collapse_before_densification: true,
        notes: Vec::new(),
        quasi_static: Some(true),
        warnings: Some(Vec::new()),
        strain_reached: 0.1,
        steps: 1000,
        dt: 1e-6,
        sampling_seconds: 0.0,
        compression_seconds: 1.0,
    }
}

fn write_json<T: serde::Serialize>(p: &Path, v: &T) {
    std::fs::write(p, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

/// A curve: linear to sigma_c at strain 0.02, a drop, hardening.
fn write_curve(dir: &Path, m: &Measured) {
    let mut s = String::from(
        "step,time,strain,stress,stress_bottom,phi,z_c,bonds,broken_tension,broken_shear,contacts,kinetic_energy,elastic_energy\n",
    );
    let sc = m.sigma_c_sustained.unwrap().stress;
    for k in 0..=50 {
        let e = 0.002 * k as f64;
        let stress = if e <= 0.02 {
            sc * e / 0.02
        } else {
            0.8 * sc * (1.0 + 20.0 * (e - 0.02))
        };
        let phi = m.phi0_wall / (1.0 - e);
        let z = if e <= 0.02 {
            m.z_c0
        } else {
            m.z_c0 * (1.0 - 2.0 * (e - 0.02))
        };
        s.push_str(&format!(
            "{k},{e},{e},{stress},{stress},{phi},{z},100,0,0,50,0,0\n"
        ));
    }
    std::fs::write(dir.join("curve.csv"), s).unwrap();
}

fn write_bond_stress(dir: &Path) {
    for strain in ["0.050", "0.100"] {
        let mut s = String::from("bond,i,j,tension_ratio,shear_ratio,normal_force\n");
        for k in 0..200 {
            let t = (k as f64 * 0.37).sin() * 0.5;
            s.push_str(&format!("{k},{k},{},{t},{},{}\n", k + 1, t.abs() * 0.5, -t));
        }
        std::fs::write(dir.join(format!("bond_stress_{strain}.csv")), s).unwrap();
    }
}

/// The directory of [`SWEEP`]: every case complete except case `failed`
/// (recorded error) and case `missing` (no directory); the cases listed in
/// `not_elastic` have elastic_regime false. Returns the cases.
fn build(root: &Path, failed: usize, missing: usize, not_elastic: &[usize]) -> Vec<Case> {
    let cfg = SweepConfig::from_toml_str(SWEEP).unwrap();
    let cases = cfg.cases().unwrap();
    std::fs::create_dir_all(root.join("cases")).unwrap();
    let manifest = serde_json::json!({
        "program": "shsdem test",
        "config_path": "synthetic.toml",
        "config_text": SWEEP,
        "name": "synthetic",
        "description": "hand-made records",
        "cases": cases.iter().map(|c| serde_json::json!({
            "index": c.index, "dir": c.dir_name(), "hash": c.hash,
            "label": c.label(), "group": c.group,
        })).collect::<Vec<_>>(),
    });
    write_json(&root.join("sweep.json"), &manifest);
    // an old directory not in the manifest: must not be read
    let stale = root.join("cases/c9999-stale");
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join("record.json"), "{ not json").unwrap();
    for c in &cases {
        if c.index == missing {
            continue;
        }
        let dir = root.join("cases").join(c.dir_name());
        std::fs::create_dir_all(&dir).unwrap();
        write_json(&dir.join("case.json"), c);
        let mut m = measured(c);
        if not_elastic.contains(&c.index) {
            m.elastic_regime = false;
        }
        let rec = if c.index == failed {
            CaseRecord {
                program: "shsdem test".into(),
                case: CaseId::from(c),
                measured: None,
                error: Some("synthetic failure: the solver refused".into()),
            }
        } else {
            if c.seed == 1 {
                write_curve(&dir, &m);
            }
            if c.index == 0 {
                write_bond_stress(&dir);
            }
            CaseRecord {
                program: "shsdem test".into(),
                case: CaseId::from(c),
                measured: Some(m),
                error: None,
            }
        };
        write_json(&dir.join("record.json"), &rec);
    }
    cases
}

fn opts() -> ReportOptions {
    ReportOptions {
        scaling: ScalingOptions {
            replicates: 500,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// The scaling points of the "points" group the report should fit.
fn expected_points(cases: &[Case], skip: &[usize], e: bool) -> Vec<ScalingPoint> {
    cases
        .iter()
        .filter(|c| c.group == "points" && !skip.contains(&c.index))
        .map(|c| {
            let m = measured(c);
            ScalingPoint {
                group: format!("({}, {})", c.phi, c.tau),
                x: m.nu_c0,
                y: if e {
                    m.e_tangent.unwrap() / m.bond_modulus
                } else {
                    m.sigma_c_sustained.unwrap().stress / m.tensile_strength
                },
            }
        })
        .collect()
}

#[test]
fn fits_counts_filter_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    // case 4 (points, seed 2 of the 2nd state point) failed, case 7 missing,
    // cases 1 and 9 not elastic
    let (failed, missing, not_elastic) = (4, 7, [1usize, 9]);
    let cases = build(root, failed, missing, &not_elastic);
    let t0 = std::time::Instant::now();
    let o = write_report(root, &opts()).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    assert_eq!((o.complete, o.failed, o.missing), (cases.len() - 2, 1, 1));

    let set = &o.scaling[0];
    assert_eq!(o.scaling.len(), 1, "one scaling set");
    assert_eq!((set.complete, set.failed, set.missing), (16, 1, 1));
    let sopts = &opts().scaling;
    // all cases: the report's fit is scaling_fit's on the same points
    let want = scaling_fit(&expected_points(&cases, &[failed, missing], true), sopts).unwrap();
    let got = set
        .find(
            shsdem::report::sweep::definitions::Quantity::Modulus,
            "tangent",
            false,
        )
        .unwrap();
    let f = got.fit.as_ref().unwrap();
    assert_eq!(got.used, 16);
    assert!(
        (f.exponent - want.exponent).abs() < 1e-12,
        "{} vs {}",
        f.exponent,
        want.exponent
    );
    assert!((f.prefactor / want.prefactor - 1.0).abs() < 1e-12);
    assert_eq!(f.exponent_boot, want.exponent_boot);
    // the synthetic law is recovered (10 % noise, nu over a factor ~3)
    assert!((f.exponent - MU).abs() < 0.3, "mu {}", f.exponent);
    // verdict filter: exactly the not-elastic cases are dropped
    let filt = set
        .find(
            shsdem::report::sweep::definitions::Quantity::Modulus,
            "tangent",
            true,
        )
        .unwrap();
    assert_eq!((filt.used, filt.verdict_false), (14, 2));
    let mut skip = vec![failed, missing];
    skip.extend(not_elastic);
    let want_f = scaling_fit(&expected_points(&cases, &skip, true), sopts).unwrap();
    assert!((filt.fit.as_ref().unwrap().exponent - want_f.exponent).abs() < 1e-12);
    // sigma_c has no false verdict: the filtered fit is the full one
    let s_all = set
        .find(
            shsdem::report::sweep::definitions::Quantity::Strength,
            "sustained",
            false,
        )
        .unwrap();
    let s_ver = set
        .find(
            shsdem::report::sweep::definitions::Quantity::Strength,
            "sustained",
            true,
        )
        .unwrap();
    assert_eq!((s_all.used, s_ver.used, s_ver.verdict_false), (16, 16, 0));
    let ws = scaling_fit(&expected_points(&cases, &[failed, missing], false), sopts).unwrap();
    let fs = s_all.fit.as_ref().unwrap();
    assert!((fs.exponent - ws.exponent).abs() < 1e-12);
    assert!((fs.exponent - ALPHA).abs() < 0.3, "alpha {}", fs.exponent);
    // three abscissae x six readings x two filters
    assert_eq!(set.fits.len(), 36);

    // the Markdown: provenance, counts, paper's and computed values
    let md = std::fs::read_to_string(&o.markdown).unwrap();
    for s in [
        "synthetic.toml",
        "git commit",
        "1 failed, 1 missing",
        "synthetic failure",
        "1.92e-3",
        "4.91",
        "0.960",
        "4.10e-3",
        "3.04",
        "0.940",
        "~0.500",
        "nu_c0_shs",
    ] {
        assert!(md.contains(s), "report.md lacks {s:?}");
    }
    assert!(
        md.contains(&sig3(f.exponent)),
        "computed mu {}",
        sig3(f.exponent)
    );
    assert!(md.contains(&sig3(fs.exponent)), "computed alpha");
    assert!(md.contains(&format!(
        "[{}, {}]",
        sig3(want.exponent_boot.unwrap().lo),
        sig3(want.exponent_boot.unwrap().hi)
    )));
    assert!(
        !md.contains("c9999"),
        "a directory not in the manifest was read"
    );

    // figures: PNG (non-empty, a PNG) and SVG of each
    let figs = root.join("figures");
    for stem in [
        "fig01_py_diagram",
        "fig03_zc_shs_vs_py",
        "fig07_bond_stress_pdf",
        "fig08a_points-N128-grip-base",
        "fig08b_points-N128-grip-base",
        "fig05_points-N128-grip-base_phi0_0.3",
        "fig06_points-N128-grip-base",
        "fig10a_points-N128-grip-base_phi0_0.3",
        "fig10b_points-N128-grip-base",
        "fig09_finite_size",
        "fig_protocol_passes",
        "fig11_12_bond_modulus",
    ] {
        let png = std::fs::read(figs.join(format!("{stem}.png"))).unwrap_or_else(|e| {
            panic!(
                "{stem}.png: {e}; have {:?}",
                std::fs::read_dir(&figs)
                    .unwrap()
                    .flatten()
                    .map(|e| e.file_name())
                    .collect::<Vec<_>>()
            )
        });
        assert!(png.len() > 2000 && png[1..4] == *b"PNG", "{stem}.png");
        assert!(figs.join(format!("{stem}.svg")).exists(), "{stem}.svg");
        assert!(
            md.contains(&format!("figures/{stem}.png")),
            "{stem} not linked"
        );
    }
    // report.json has the same fits
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&o.json).unwrap()).unwrap();
    let js = &j["outcome"]["scaling"][0]["fits"];
    assert!(
        js.as_array()
            .unwrap()
            .iter()
            .any(|x| x["fit"]["exponent"].as_f64() == Some(f.exponent))
    );
    assert!(secs < 20.0, "report took {secs} s");
}

#[test]
fn sensitivity_and_finite_size_tables_hold_the_computed_means() {
    let dir = tempfile::tempdir().unwrap();
    let cases = build(dir.path(), usize::MAX, usize::MAX, &[]);
    let o = write_report(dir.path(), &opts()).unwrap();
    assert_eq!((o.failed, o.missing), (0, 0));
    let md = std::fs::read_to_string(&o.markdown).unwrap();
    // the soft variant's E: mean of its two seeds, and its x = 5e6 Pa
    let soft: Vec<f64> = cases
        .iter()
        .filter(|c| c.variant == "soft")
        .map(|c| measured(c).e_tangent.unwrap())
        .collect();
    let mean = soft.iter().sum::<f64>() / soft.len() as f64;
    let row = md
        .lines()
        .find(|l| l.starts_with("| soft |"))
        .expect("soft row");
    assert!(row.contains("5.00e6"), "{row}");
    assert!(row.contains(&sig3(mean)), "{row} vs {}", sig3(mean));
    // finite size: E/E_fit at N = 256 is the mean of the two cases' ratios
    let r: Vec<f64> = cases
        .iter()
        .filter(|c| c.group == "size" && c.n == 256)
        .map(|c| {
            let m = measured(c);
            m.e_tangent.unwrap() / (1.92e-3 * m.bond_modulus * m.nu_c0.powf(4.91))
        })
        .collect();
    let mean = r.iter().sum::<f64>() / 2.0;
    let row = md
        .lines()
        .find(|l| l.starts_with("| grip | 256 |"))
        .expect("N = 256 row");
    assert!(row.contains(&sig3(mean)), "{row} vs {}", sig3(mean));
}

#[test]
fn a_sweep_without_records_reports_every_case_missing_and_skips_figures() {
    let dir = tempfile::tempdir().unwrap();
    let cases = build(dir.path(), usize::MAX, usize::MAX, &[]);
    std::fs::remove_dir_all(dir.path().join("cases")).unwrap();
    let o = write_report(dir.path(), &opts()).unwrap();
    assert_eq!((o.complete, o.failed, o.missing), (0, 0, cases.len()));
    let md = std::fs::read_to_string(&o.markdown).unwrap();
    assert!(md.contains(&format!("0 complete, 0 failed, {} missing", cases.len())));
    assert!(
        o.skipped.iter().any(|s| s.contains("Fig. 3")),
        "{:?}",
        o.skipped
    );
    assert!(
        o.skipped.iter().any(|s| s.contains("Fig. 8a")),
        "{:?}",
        o.skipped
    );
    assert!(md.contains("Figures not drawn"));
    // the PY diagram needs no case
    assert!(dir.path().join("figures/fig01_py_diagram.png").exists());
}

#[test]
fn a_directory_without_manifest_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let e = write_report(dir.path(), &opts()).unwrap_err().to_string();
    assert!(e.contains("sweep.json"), "{e}");
}
