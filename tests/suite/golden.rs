//! Golden results: the bits of fixed runs, pinned.
//!
//! Refactoring that should not change a single floating-point operation
//! (the renovation of the solver, the laws and the pipeline) must leave
//! these hashes as they are. A change of physics or of the order of
//! summation changes them on purpose: then update the constants in the same
//! commit and say why in its message.
//!
//! Each hash is FNV-1a over the IEEE bits of selected numbers (CSV columns
//! by name, JSON values by key), so a renamed output field or a new column
//! does not break it, a changed bit does. Run with `GOLDEN_PRINT=1` to print
//! the current values instead of asserting (`cargo test --release --test
//! suite golden:: -- --nocapture`).
//!
//! History: the pins changed once on purpose when JSON floats began to be
//! read exactly (serde_json `float_roundtrip`): the default parser read a
//! few of a packing file's 17-digit coordinates 1 ulp off, so a packing
//! loaded from its file was not the packing that was sampled.

use crate::common;
use common::shsdem;
use serde_json::Value;
use std::path::Path;

/// FNV-1a, 64 bit.
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f64(&mut self, v: f64) {
        self.bytes(&v.to_bits().to_le_bytes());
    }
}

/// Hash of the named columns of a CSV file, row by row (numbers as f64
/// bits, anything else as text). Panics when a column is missing.
fn csv_hash(path: &Path, columns: &[&str]) -> u64 {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = r.headers().unwrap().clone();
    let idx: Vec<usize> = columns
        .iter()
        .map(|c| {
            header
                .iter()
                .position(|h| h == *c)
                .unwrap_or_else(|| panic!("{}: no column {c}", path.display()))
        })
        .collect();
    let mut h = Fnv::new();
    let mut rows = 0u64;
    for rec in r.records() {
        let rec = rec.unwrap();
        for &k in &idx {
            let s = &rec[k];
            match s.parse::<f64>() {
                Ok(v) => h.f64(v),
                Err(_) => h.bytes(s.as_bytes()),
            }
        }
        rows += 1;
    }
    h.f64(rows as f64);
    h.0
}

/// Every number, string and bool under `v`, in document order of the keys
/// given (objects: keys sorted, so the order of fields in the file does not
/// matter).
fn json_leaves(v: &Value, h: &mut Fnv) {
    match v {
        Value::Null => h.bytes(b"null"),
        Value::Bool(b) => h.bytes(if *b { b"t" } else { b"f" }),
        Value::Number(n) => h.f64(n.as_f64().unwrap()),
        Value::String(s) => h.bytes(s.as_bytes()),
        Value::Array(a) => {
            for x in a {
                json_leaves(x, h);
            }
        }
        Value::Object(o) => {
            let mut keys: Vec<&String> = o.keys().collect();
            keys.sort();
            for k in keys {
                h.bytes(k.as_bytes());
                json_leaves(&o[k], h);
            }
        }
    }
}

/// Hash of the values at `keys` (dotted paths) of a JSON file. Panics when
/// a key is missing.
fn json_hash(path: &Path, keys: &[&str]) -> u64 {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut h = Fnv::new();
    for k in keys {
        let mut x = &v;
        for part in k.split('.') {
            x = x
                .get(part)
                .unwrap_or_else(|| panic!("{}: no key {k}", path.display()));
        }
        json_leaves(x, &mut h);
    }
    h.0
}

/// Hash of the listed fields of every element of the array at `key`.
fn json_array_hash(path: &Path, key: &str, fields: &[&str]) -> u64 {
    let v: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let arr = v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{}: no array {key}", path.display()));
    let mut h = Fnv::new();
    for e in arr {
        for f in fields {
            json_leaves(
                e.get(*f)
                    .unwrap_or_else(|| panic!("{}: {key}[..] has no {f}", path.display())),
                &mut h,
            );
        }
    }
    h.f64(arr.len() as f64);
    h.0
}

fn printing() -> bool {
    std::env::var_os("GOLDEN_PRINT").is_some()
}

/// Compare (or print) named hashes.
fn check(what: &str, got: &[(&str, u64)], want: &[(&str, u64)]) {
    if printing() {
        for (k, v) in got {
            println!("GOLDEN {what} {k}: 0x{v:016x}");
        }
        return;
    }
    let mut bad = Vec::new();
    for ((k, g), (k2, w)) in got.iter().zip(want) {
        assert_eq!(k, k2, "golden table out of order");
        if g != w {
            bad.push(format!("{k}: got 0x{g:016x}, pinned 0x{w:016x}"));
        }
    }
    assert!(
        bad.is_empty(),
        "{what}: results changed bit for bit (rerun with GOLDEN_PRINT=1 if the change is meant):\n{}",
        bad.join("\n")
    );
}

fn run_ok(args: &[&str]) -> String {
    let o = shsdem(args);
    assert!(
        o.status.success(),
        "shsdem {args:?}\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The fixed packing of the golden runs: N = 256 at (0.3, 0.13), seed 7,
/// 300 passes.
fn golden_packing(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("p256.json");
    run_ok(&[
        "pack",
        "--n",
        "256",
        "--phi",
        "0.3",
        "--tau",
        "0.13",
        "--seed",
        "7",
        "--passes",
        "300",
        "--out",
        p.to_str().unwrap(),
        "--json",
    ]);
    p
}

const CURVE_COLUMNS: &[&str] = &[
    "step",
    "time",
    "strain",
    "stress",
    "stress_bottom",
    "phi",
    "z_c",
    "bonds",
    "broken_tension",
    "broken_shear",
    "contacts",
    "kinetic_energy",
    "elastic_energy",
];
const EVENT_COLUMNS: &[&str] = &[
    "step", "time", "strain", "bond", "i", "j", "mode", "x", "y", "z",
];
const SUMMARY_KEYS: &[&str] = &[
    "status",
    "E",
    "sigma_c",
    "strain_c",
    "phi_c",
    "lambda",
    "lambda_r2",
    "toe_strain",
    "z_c0",
    "phi0",
    "nu_c0",
    "strain_reached",
    "steps",
    "dt",
    "bonds_broken_tension",
    "bonds_broken_shear",
];

/// A short compression (to 0.15 at 0.02 m/s: the first failures and the
/// sigma_c drop) with one bond law: hashes of curve, events, the bond
/// stresses at 0.05 and the summary numbers.
fn compression_hashes(p: &Path, dir: &Path, law: &str) -> Vec<(&'static str, u64)> {
    let out = dir.join(format!("run_{law}"));
    run_ok(&[
        "compress",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--strain-max",
        "0.15",
        "--wall-velocity",
        "0.02",
        "--bond-law",
        law,
        "--threads",
        "2",
        "--bond-stress-at",
        "0.05",
        "--quiet",
    ]);
    vec![
        ("curve", csv_hash(&out.join("curve.csv"), CURVE_COLUMNS)),
        ("events", csv_hash(&out.join("events.csv"), EVENT_COLUMNS)),
        (
            "bond_stress",
            csv_hash(
                &out.join("bond_stress_0.050.csv"),
                &[
                    "bond",
                    "i",
                    "j",
                    "tension_ratio",
                    "shear_ratio",
                    "normal_force",
                ],
            ),
        ),
        (
            "summary",
            json_hash(&out.join("summary.json"), SUMMARY_KEYS),
        ),
    ]
}

#[test]
fn golden_packing_bits() {
    let dir = tempfile::tempdir().unwrap();
    let p = golden_packing(dir.path());
    check(
        "packing",
        &[(
            "positions+contacts",
            json_hash(&p, &["n", "radius", "box", "positions", "contacts", "z_c"]),
        )],
        &[("positions+contacts", 0x52b7a0f0716f9f49)],
    );
}

#[test]
fn golden_compression_pfc() {
    let dir = tempfile::tempdir().unwrap();
    let p = golden_packing(dir.path());
    check(
        "pfc",
        &compression_hashes(&p, dir.path(), "pfc"),
        &[
            ("curve", 0x4b55f0f8f3e14841),
            ("events", 0xc9aa0e3ff94ef09b),
            ("bond_stress", 0x9c8a45ef3871c09a),
            ("summary", 0x92c5b57c755315e7),
        ],
    );
}

#[test]
fn golden_compression_bpm() {
    let dir = tempfile::tempdir().unwrap();
    let p = golden_packing(dir.path());
    check(
        "bpm",
        &compression_hashes(&p, dir.path(), "bpm"),
        &[
            ("curve", 0x8c575fe415eb51ac),
            ("events", 0x510a7ad6eba939cc),
            ("bond_stress", 0x59a15df296c68716),
            ("summary", 0x416e765ca2e75277),
        ],
    );
}

#[test]
fn golden_compression_central() {
    let dir = tempfile::tempdir().unwrap();
    let p = golden_packing(dir.path());
    check(
        "central",
        &compression_hashes(&p, dir.path(), "central"),
        &[
            ("curve", 0xf1d2c9ddc8b45957),
            ("events", 0xa8c7f832281a39c5),
            ("bond_stress", 0x6a6fd104fb5ecdff),
            ("summary", 0xb3e662197c2a8ba5),
        ],
    );
}

#[test]
fn golden_scene_final_state() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scene");
    let scene = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/two_bonded_spheres.json"
    );
    run_ok(&["scene", scene, "--out", out.to_str().unwrap()]);
    let f = out.join("final.json");
    check(
        "scene",
        &[
            (
                "state",
                json_hash(
                    &f,
                    &[
                        "status",
                        "dt",
                        "step",
                        "time",
                        "intact_bonds",
                        "broken_bonds",
                        "energies",
                    ],
                ),
            ),
            (
                "particles",
                json_array_hash(
                    &f,
                    "particles",
                    &[
                        "position",
                        "velocity",
                        "angular_velocity",
                        "orientation",
                        "force",
                        "torque",
                    ],
                ),
            ),
            (
                "events",
                json_array_hash(
                    &f,
                    "failure_events",
                    &["step", "time", "i", "j", "contact_point"],
                ),
            ),
        ],
        &[
            ("state", 0xa7a512eb266657dc),
            ("particles", 0x7a5e0b64a5daabcd),
            ("events", 0xcc357ef6386db962),
        ],
    );
}

/// The benchmark's state checksums (intact and post-peak), 1 and 2 threads
/// equal (the bench itself fails otherwise).
#[test]
fn golden_bench_checksums() {
    let dir = tempfile::tempdir().unwrap();
    let p = golden_packing(dir.path());
    let out = run_ok(&[
        "bench",
        "dem",
        "--quick",
        "--packing",
        p.to_str().unwrap(),
        "--out",
        dir.path().join("b.csv").to_str().unwrap(),
    ]);
    let grab = |pat: &str| -> u64 {
        let line = out
            .lines()
            .find(|l| l.contains(pat))
            .unwrap_or_else(|| panic!("no '{pat}' in bench output:\n{out}"));
        let hex = line.rsplit(' ').next().unwrap().trim();
        u64::from_str_radix(hex, 16).unwrap_or_else(|e| panic!("{line}: {e}"))
    };
    check(
        "bench",
        &[
            ("intact", grab("state checksum (1 thread)")),
            ("post-peak", grab("after the peak")),
        ],
        &[
            ("intact", 0xc6f793c76bd37e8e),
            ("post-peak", 0xf6196e2573e33321),
        ],
    );
}
