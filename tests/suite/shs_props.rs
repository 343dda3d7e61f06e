//! Invariants of sampled packings: no overlaps, exact and complete contact
//! lists, reproducibility, and typed refusal of bad input.

use nalgebra::Vector3;
use shsdem::Error;
use shsdem::shs::{SamplerConfig, sample};

fn min_image(l: f64, a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    (b - a).map(|x| x - l * (x / l).round())
}

#[test]
fn packing_has_no_overlap_and_exact_complete_contacts() {
    let cfg = SamplerConfig {
        n: 1000,
        phi: 0.3,
        tau: 0.13,
        seed: 3,
        passes: 150,
        local_sweeps: 1,
        ..Default::default()
    };
    let mut passes = 0;
    let s = sample(&cfg, |_| passes += 1).expect("valid config");
    assert_eq!(passes, 150);
    assert_eq!(s.diagnostics.len(), 150);
    let l = cfg.box_side;
    let d = s.diameter;
    assert!((d - cfg.diameter()).abs() < 1e-15);
    for p in &s.positions {
        for c in 0..3 {
            assert!(p[c] >= 0.0 && p[c] < l, "position outside the box: {p:?}");
        }
    }
    let mut brute = Vec::new();
    let mut min_r = f64::INFINITY;
    for i in 0..cfg.n {
        for j in (i + 1)..cfg.n {
            let r = min_image(l, &s.positions[i], &s.positions[j]).norm();
            min_r = min_r.min(r);
            assert!(r >= d * (1.0 - 1e-9), "overlap {i} {j}: r/d = {}", r / d);
            if (r - d).abs() < 1e-9 * d {
                brute.push([i, j]);
            }
        }
    }
    assert_eq!(
        s.contacts, brute,
        "contact list is not exactly the pairs at contact"
    );
    let mut sorted = s.contacts.clone();
    sorted.sort();
    sorted.dedup();
    assert_eq!(sorted, s.contacts);
    // contacts at round-off, far tighter than the 1e-9 tolerance
    for &[i, j] in &s.contacts {
        let r = min_image(l, &s.positions[i], &s.positions[j]).norm();
        assert!(
            (r - d).abs() < 1e-12 * d,
            "contact {i} {j} off by {}",
            (r - d) / d
        );
    }
    let z = 2.0 * s.contacts.len() as f64 / cfg.n as f64;
    let last = s.diagnostics.last().expect("passes");
    assert_eq!(last.z_c, z);
    assert!(z > 2.5, "z_c = {z} after 150 passes at (0.3, 0.13)");
    let f = last.frac_0 + last.frac_1 + last.frac_2 + last.frac_3 + last.frac_4plus;
    assert!((f - 1.0).abs() < 1e-12);
    assert!(last.acceptance > 0.0 && last.acceptance < 0.2);
    assert!(last.local_acceptance > 0.2 && last.local_attempts > 0);
    // the protocol is recorded
    let st = &s.settings;
    assert_eq!(st["config"]["n"], 1000);
    assert!(st["initialisation"]["lattice"].is_string());
    assert!(st["pass_order"].is_string());
    assert_eq!(st["local_moves"]["sweeps_per_pass"], cfg.local_sweeps);
}

#[test]
fn same_seed_same_bits_other_seed_differs() {
    let cfg = SamplerConfig {
        n: 300,
        phi: 0.25,
        tau: 0.15,
        seed: 42,
        passes: 40,
        ..Default::default()
    };
    let a = sample(&cfg, |_| {}).expect("valid");
    let b = sample(&cfg, |_| {}).expect("valid");
    let bits = |s: &shsdem::shs::Sample| -> Vec<u64> {
        s.positions
            .iter()
            .flat_map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()])
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.contacts, b.contacts);
    assert_eq!(a.settings, b.settings);
    let c = sample(
        &SamplerConfig {
            seed: 43,
            ..cfg.clone()
        },
        |_| {},
    )
    .expect("valid");
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn high_density_small_systems_start() {
    // lattices too fine for d at phi = 0.5: the start grows the diameter
    for n in [62usize, 129, 317, 500] {
        let cfg = SamplerConfig {
            n,
            phi: 0.5,
            tau: 0.3,
            seed: 1,
            passes: 5,
            ..Default::default()
        };
        let s = sample(&cfg, |_| {}).expect("phi = 0.5 must start");
        let l = cfg.box_side;
        for i in 0..n {
            for j in (i + 1)..n {
                let r = min_image(l, &s.positions[i], &s.positions[j]).norm();
                assert!(r >= s.diameter * (1.0 - 1e-9), "n = {n}: overlap");
            }
        }
    }
    // the smallest n at the largest phi it allows
    let cfg = SamplerConfig {
        n: 2,
        phi: SamplerConfig::max_phi(2),
        tau: 0.1,
        passes: 10,
        ..Default::default()
    };
    assert!(sample(&cfg, |_| {}).is_ok());
}

fn refused(cfg: SamplerConfig, name: &str) {
    match sample(&cfg, |_| {}) {
        Err(Error::InvalidParameter {
            name: got, range, ..
        }) => {
            assert_eq!(got, name, "wrong parameter named (range {range})")
        }
        Err(e) => panic!("expected InvalidParameter({name}), got {e}"),
        Ok(_) => panic!("expected InvalidParameter({name}), got a sample"),
    }
    assert!(cfg.validate().is_err());
}

#[test]
fn bad_input_is_refused_with_the_parameter_named() {
    let ok = SamplerConfig {
        n: 100,
        phi: 0.2,
        passes: 1,
        ..Default::default()
    };
    assert!(ok.validate().is_ok());
    refused(SamplerConfig { n: 1, ..ok.clone() }, "n");
    refused(SamplerConfig { n: 0, ..ok.clone() }, "n");
    refused(
        SamplerConfig {
            n: 70000,
            ..ok.clone()
        },
        "n",
    );
    for phi in [0.0, -0.1, 0.6, f64::NAN, f64::INFINITY] {
        refused(SamplerConfig { phi, ..ok.clone() }, "phi");
    }
    for tau in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        refused(SamplerConfig { tau, ..ok.clone() }, "tau");
    }
    for box_side in [0.0, -1.0, f64::NAN] {
        refused(
            SamplerConfig {
                box_side,
                ..ok.clone()
            },
            "box_side",
        );
    }
    for local_step in [0.0, 1.5, f64::NAN] {
        refused(
            SamplerConfig {
                local_step,
                ..ok.clone()
            },
            "local_step",
        );
    }
    // box too small for n: L < 4d
    refused(
        SamplerConfig {
            n: 10,
            phi: 0.1,
            ..ok.clone()
        },
        "phi",
    );
    let max = SamplerConfig::max_phi(10);
    assert!((max - 10.0 * std::f64::consts::PI / 384.0).abs() < 1e-15);
    assert!(
        SamplerConfig {
            n: 10,
            phi: max,
            ..ok.clone()
        }
        .validate()
        .is_ok()
    );
    match (SamplerConfig {
        n: 10,
        phi: 0.1,
        ..ok
    })
    .validate()
    {
        Err(Error::InvalidParameter { range, .. }) => {
            assert!(
                range.contains("n = 10") && range.contains("0.081812"),
                "{range}"
            )
        }
        other => panic!("{other:?}"),
    }
}
