//! Bad input is refused before any work starts (issue 13): every case runs
//! the binary in a fresh folder and asserts
//!
//! * the exit code: 2 for what the argument parser refuses (clap), 1 for a
//!   value or file the program refuses; never 101 (a panic);
//! * that the message names the parameter, key, sphere, pair or contact;
//! * that nothing in the folder was created or changed: no output file,
//!   no output folder, inputs untouched.
//!
//! `SHSDEM_BIN=/path/to/shsdem` runs the table against another build (how
//! the cases were checked to fail before the fixes).

use serde_json::{Value, json};
use shsdem::shs::{Packing, SamplerConfig, sample};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

fn binary() -> PathBuf {
    std::env::var_os("SHSDEM_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_shsdem")))
}

/// Every file (with its bytes), link (with its target), FIFO and folder
/// under `dir`.
fn snapshot(dir: &Path) -> BTreeMap<PathBuf, Option<Vec<u8>>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let e = e.unwrap();
            let (p, t) = (e.path(), e.file_type().unwrap());
            if t.is_dir() {
                out.insert(p.clone(), None);
                stack.push(p);
            } else if t.is_file() {
                out.insert(p.clone(), Some(std::fs::read(&p).unwrap()));
            } else if t.is_symlink() {
                let target = std::fs::read_link(&p).unwrap();
                out.insert(p, Some(target.into_os_string().into_encoded_bytes()));
            } else {
                // a FIFO (reading it would block)
                out.insert(p, Some(b"<not a file>".to_vec()));
            }
        }
    }
    out
}

/// Writes a case's inputs into the folder and returns the arguments.
type Setup = Box<dyn Fn(&Path) -> Vec<String>>;

/// One row of the table: `setup` writes the inputs into the folder and
/// returns the arguments.
struct Case {
    name: &'static str,
    setup: Setup,
    code: i32,
    mentions: Vec<String>,
}

fn case(
    name: &'static str,
    code: i32,
    mentions: &[&str],
    setup: impl Fn(&Path) -> Vec<String> + 'static,
) -> Case {
    Case {
        name,
        setup: Box::new(setup),
        code,
        mentions: mentions.iter().map(|s| s.to_string()).collect(),
    }
}

fn s(dir: &Path, name: &str) -> String {
    dir.join(name).to_str().unwrap().to_string()
}

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|a| a.to_string()).collect()
}

/// Run every case; report all failures at once.
fn run_table(cases: Vec<Case>) {
    let mut failures = Vec::new();
    let count = cases.len();
    for c in cases {
        let dir = tempfile::tempdir().unwrap();
        let a = (c.setup)(dir.path());
        let before = snapshot(dir.path());
        let o = Command::new(binary())
            .args(&a)
            .current_dir(dir.path())
            .output()
            .expect("run shsdem");
        let code = o.status.code().unwrap_or(-1);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let mut why = Vec::new();
        if code != c.code {
            why.push(format!("exit code {code}, expected {}", c.code));
        }
        if code == 101 || err.contains("panicked") {
            why.push("panicked".to_string());
        }
        for m in &c.mentions {
            if !err.contains(m.as_str()) {
                why.push(format!("message does not mention {m:?}"));
            }
        }
        if snapshot(dir.path()) != before {
            why.push("a file was created or changed".to_string());
        }
        if !why.is_empty() {
            failures.push(format!(
                "{}: {}\n    args {:?}\n    stderr: {}",
                c.name,
                why.join("; "),
                &a[..a.len().min(8)],
                err.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {count} cases failed:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

// ---------------------------------------------------------------- pack, py

/// `pack` with `extra` flags writing to `out.json`, which holds "precious".
fn pack(extra: &[&str]) -> impl Fn(&Path) -> Vec<String> + 'static {
    let extra = args(extra);
    move |dir| {
        std::fs::write(dir.join("out.json"), "precious").unwrap();
        let mut a = args(&["pack", "--out"]);
        a.push(s(dir, "out.json"));
        a.extend(extra.iter().cloned());
        a
    }
}

#[test]
fn pack_and_py_refuse_bad_values() {
    let small = ["--n", "64", "--phi", "0.1", "--passes", "10"];
    let with = |more: &[&'static str]| -> Vec<&'static str> {
        let mut v: Vec<&'static str> = small.to_vec();
        v.extend_from_slice(more);
        v
    };
    let py = |list: &'static [&'static str]| move |_: &Path| args(list);
    run_table(vec![
        case(
            "box side 1e-200 (panicked)",
            1,
            &["`box_side`", "[1e-9, 1e9]"],
            pack(&with(&["--box-side", "1e-200"])),
        ),
        case(
            "box side 1e300 (wrote nulls)",
            1,
            &["`box_side`"],
            pack(&with(&["--box-side", "1e300"])),
        ),
        case(
            "box side 0",
            1,
            &["`box_side`"],
            pack(&with(&["--box-side", "0"])),
        ),
        case(
            "box side negative",
            1,
            &["`box_side`"],
            pack(&with(&["--box-side", "-1"])),
        ),
        case(
            "phi negative is a value, not a flag",
            1,
            &["`phi`", "-0.1"],
            pack(&["--phi", "-0.1"]),
        ),
        case(
            "phi above the sampler's 0.5",
            1,
            &["`phi`"],
            pack(&["--phi", "0.6"]),
        ),
        case("phi zero", 1, &["`phi`"], pack(&["--phi", "0"])),
        case("phi NaN", 1, &["`phi`", "NaN"], pack(&["--phi", "NaN"])),
        case("phi inf", 1, &["`phi`", "inf"], pack(&["--phi", "inf"])),
        case(
            "phi below 1e-6 (cell grid, resolution)",
            1,
            &["`phi`", "1e-6"],
            pack(&["--n", "65536", "--phi", "1e-9"]),
        ),
        case("phi not a number", 2, &["--phi"], pack(&["--phi", "abc"])),
        case("tau negative", 1, &["`tau`"], pack(&["--tau", "-1"])),
        case("tau inf", 1, &["`tau`"], pack(&["--tau", "inf"])),
        case("tau NaN", 1, &["`tau`"], pack(&["--tau", "NaN"])),
        case("n = 1", 1, &["`n`", "[2, 65536]"], pack(&["--n", "1"])),
        case("n negative", 2, &["--n"], pack(&["--n", "-5"])),
        case("n too large", 1, &["`n`"], pack(&["--n", "70000"])),
        case(
            "box under 4 diameters",
            1,
            &["`phi`", "n = 4"],
            pack(&["--n", "4", "--phi", "0.3"]),
        ),
        case(
            "passes negative",
            2,
            &["--passes"],
            pack(&["--passes", "-1"]),
        ),
        case(
            "passes beyond memory",
            1,
            &["`passes`"],
            pack(&["--passes", "18446744073709551615"]),
        ),
        case(
            "local step 0",
            1,
            &["`local_step`"],
            pack(&with(&["--local-step", "0"])),
        ),
        case(
            "local step above 1",
            1,
            &["`local_step`"],
            pack(&with(&["--local-step", "1.5"])),
        ),
        case("seed negative", 2, &["--seed"], pack(&["--seed", "-1"])),
        case(
            "out is a directory (trailing slash)",
            1,
            &["`--out`", "directory"],
            |dir: &Path| {
                std::fs::create_dir(dir.join("pk")).unwrap();
                args(&[
                    "pack", "--n", "64", "--phi", "0.1", "--passes", "10", "--out", "pk/",
                ])
            },
        ),
        case(
            "out is an existing directory",
            1,
            &["`--out`", "directory"],
            |dir: &Path| {
                std::fs::create_dir(dir.join("pk")).unwrap();
                args(&[
                    "pack", "--n", "64", "--phi", "0.1", "--passes", "10", "--out", "pk",
                ])
            },
        ),
        case(
            "out under a file",
            1,
            &["`--out`", "not a directory"],
            |dir: &Path| {
                std::fs::write(dir.join("file.txt"), "x").unwrap();
                args(&[
                    "pack",
                    "--n",
                    "64",
                    "--phi",
                    "0.1",
                    "--passes",
                    "10",
                    "--out",
                    "file.txt/sub/p.json",
                ])
            },
        ),
        case(
            "out is a FIFO (was replaced by a regular file)",
            1,
            &["`--out`", "f.json", "FIFO", "refusing to replace"],
            |dir: &Path| {
                let ok = Command::new("mkfifo")
                    .arg(dir.join("f.json"))
                    .status()
                    .unwrap();
                assert!(ok.success());
                args(&[
                    "pack", "--n", "64", "--phi", "0.1", "--passes", "10", "--out", "f.json",
                ])
            },
        ),
        case(
            "out is a link to a FIFO",
            1,
            &["`--out`", "FIFO", "the target of the link l.json"],
            |dir: &Path| {
                let ok = Command::new("mkfifo").arg(dir.join("f")).status().unwrap();
                assert!(ok.success());
                std::os::unix::fs::symlink("f", dir.join("l.json")).unwrap();
                args(&[
                    "pack", "--n", "64", "--phi", "0.1", "--passes", "10", "--out", "l.json",
                ])
            },
        ),
        case(
            "diagnostics path is a directory",
            1,
            &["diagnostics", "p.passes.csv"],
            |dir: &Path| {
                std::fs::create_dir(dir.join("p.passes.csv")).unwrap();
                args(&[
                    "pack", "--n", "64", "--phi", "0.1", "--passes", "10", "--out", "p.json",
                ])
            },
        ),
        case(
            "py phi 0.99 (printed z_PY = 350)",
            1,
            &["`phi`", "0.7405"],
            py(&["py", "--phi", "0.99", "--tau", "0.2"]),
        ),
        case(
            "py phi at close packing",
            1,
            &["`phi`"],
            py(&["py", "--phi", "0.75", "--tau", "0.2"]),
        ),
        case(
            "py phi negative is a value",
            1,
            &["`phi`", "-0.1"],
            py(&["py", "--phi", "-0.1", "--tau", "0.2"]),
        ),
        case(
            "py phi NaN",
            1,
            &["`phi`"],
            py(&["py", "--phi", "NaN", "--tau", "0.2"]),
        ),
        case(
            "py tau negative is a value",
            1,
            &["`tau`"],
            py(&["py", "--phi", "0.3", "--tau", "-1"]),
        ),
        case(
            "py tau inf",
            1,
            &["`tau`"],
            py(&["py", "--phi", "0.3", "--tau", "inf"]),
        ),
        case("py tau missing", 2, &["--tau"], py(&["py", "--phi", "0.3"])),
    ]);
}

// ------------------------------------------------------ packing files

/// A small valid packing as JSON (N = 128, phi = 0.2, tau = 0.13, 100 passes).
fn base() -> &'static Value {
    static BASE: OnceLock<Value> = OnceLock::new();
    BASE.get_or_init(|| {
        let cfg = SamplerConfig {
            n: 128,
            phi: 0.2,
            tau: 0.13,
            seed: 3,
            passes: 100,
            ..Default::default()
        };
        let p = Packing::from_sample(&cfg, &sample(&cfg, |_| {}).unwrap()).unwrap();
        assert!(p.contacts.len() > 20, "the base packing needs contacts");
        serde_json::to_value(&p).unwrap()
    })
}

fn diameter() -> f64 {
    2.0 * base()["radius"].as_f64().unwrap()
}

/// Spheres without contacts in the base packing.
fn free_spheres() -> Vec<usize> {
    let v = base();
    let n = v["n"].as_u64().unwrap() as usize;
    let mut touched = vec![false; n];
    for c in v["contacts"].as_array().unwrap() {
        touched[c[0].as_u64().unwrap() as usize] = true;
        touched[c[1].as_u64().unwrap() as usize] = true;
    }
    (0..n).filter(|&i| !touched[i]).collect()
}

/// A free sphere `a`, another sphere `b` and a place for `a` half a
/// diameter from `b` (along an axis) where it overlaps `b` only.
fn overlap_move(free: &[usize], d: f64) -> (usize, usize, [f64; 3]) {
    let pos: Vec<[f64; 3]> = serde_json::from_value(base()["positions"].clone()).unwrap();
    let bx = shsdem::space::PeriodicBox::cube(1.0);
    let v = |p: [f64; 3]| nalgebra::Vector3::new(p[0], p[1], p[2]);
    for &a in free {
        for b in (0..pos.len()).filter(|&b| b != a) {
            for axis in 0..3 {
                let mut x = pos[b];
                x[axis] = (x[axis] + 0.5 * d) % 1.0;
                let near = (0..pos.len())
                    .filter(|&k| k != a && bx.delta(&v(x), &v(pos[k])).norm() < 1.1 * d)
                    .count();
                if near == 1 {
                    return (a, b, x);
                }
            }
        }
    }
    panic!(
        "no sphere to overlap in the base packing ({} free)",
        free.len()
    );
}

/// The base packing changed by `edit`, as text.
fn edited(edit: impl Fn(&mut Value)) -> String {
    let mut v = base().clone();
    edit(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

/// Sets z_c to match the contact list (so a contact edit is the only defect).
fn fix_z(v: &mut Value) {
    let c = v["contacts"].as_array().unwrap().len() as f64;
    let n = v["n"].as_u64().unwrap() as f64;
    v["z_c"] = json!(2.0 * c / n);
}

/// How a bad packing file is handed to the program; the output named must not appear.
#[derive(Clone, Copy)]
enum Consumer {
    Compress,
    Export,
    Validate,
    Bench,
}

fn consume(text: String, how: Consumer) -> impl Fn(&Path) -> Vec<String> + 'static {
    move |dir| {
        let bad = s(dir, "bad.json");
        std::fs::write(&bad, &text).unwrap();
        match how {
            Consumer::Compress => vec!["compress".into(), bad, "--out".into(), s(dir, "run")],
            Consumer::Export => vec![
                "export".into(),
                bad,
                "--to".into(),
                "lammps-debian".into(),
                "--out".into(),
                s(dir, "exp"),
            ],
            Consumer::Validate => vec![
                "validate".into(),
                "--peer".into(),
                "lammps-debian".into(),
                bad,
                "--out".into(),
                s(dir, "val"),
            ],
            Consumer::Bench => vec![
                "bench".into(),
                "dem".into(),
                "--packing".into(),
                bad,
                "--out".into(),
                s(dir, "b.csv"),
            ],
        }
    }
}

fn packing_case(name: &'static str, mentions: &[&str], text: String) -> Case {
    case(name, 1, mentions, consume(text, Consumer::Compress))
}

#[test]
fn bad_packing_files_are_refused_before_any_output() {
    let d = diameter();
    let free = free_spheres();
    let (a, b, moved) = overlap_move(&free, d);
    // a moved half a diameter from b: a overlaps b and nothing else
    let overlap = edited(|v| v["positions"][a] = json!(moved));
    let (lo, hi) = (a.min(b), a.max(b));
    let overlap_pair = format!("spheres {lo} and {hi} overlap");
    let first = base()["contacts"][0].clone();
    let (c0, c1) = (
        first[0].as_u64().unwrap() as usize,
        first[1].as_u64().unwrap() as usize,
    );
    let mut cases = vec![
        packing_case(
            "overlapping spheres (was blamed on the time step)",
            &[&overlap_pair, "1e-6 d"],
            overlap.clone(),
        ),
        packing_case(
            "position outside the box",
            &["sphere 3", "x = 1.5", "outside the box"],
            edited(|v| v["positions"][3][0] = json!(1.5)),
        ),
        packing_case(
            "negative position",
            &["sphere 5", "z = -0.1"],
            edited(|v| v["positions"][5][2] = json!(-0.1)),
        ),
        packing_case(
            "unknown top-level key",
            &["unknown field `colour`"],
            edited(|v| v["colour"] = json!("red")),
        ),
        packing_case(
            "unknown key in generator",
            &["`generator.author`", "unknown field `author`"],
            edited(|v| v["generator"]["author"] = json!("me")),
        ),
        packing_case(
            "contact listed twice",
            &["contacts 0 and", "listed once"],
            edited(|v| {
                let c = v["contacts"][0].clone();
                v["contacts"].as_array_mut().unwrap().push(c);
                fix_z(v);
            }),
        ),
        packing_case(
            "contact with i > j",
            &[&format!("contact 0 = [{c1}, {c0}]"), "i < j < n"],
            edited(|v| {
                v["contacts"][0] = json!([c1, c0]);
            }),
        ),
        packing_case(
            "contact with i = j",
            &["contact 0 = [7, 7]"],
            edited(|v| v["contacts"][0] = json!([7, 7])),
        ),
        packing_case(
            "contact beyond n",
            &["contact 0", "n = 128"],
            edited(|v| v["contacts"][0] = json!([0, 128])),
        ),
        packing_case(
            "contact not at contact distance",
            &[&format!("[{}, {}] is not a contact", a.min(b), a.max(b))],
            edited(|v| {
                v["contacts"][0] = json!([a.min(b), a.max(b)]);
            }),
        ),
        packing_case(
            "touching pair missing from contacts",
            &[&format!("spheres {c0} and {c1} touch"), "not in `contacts`"],
            edited(|v| {
                v["contacts"].as_array_mut().unwrap().remove(0);
                fix_z(v);
            }),
        ),
        packing_case(
            "stated phi contradicts the spheres",
            &["`phi` = 0.25", "contradicts"],
            edited(|v| v["phi"] = json!(0.25)),
        ),
        packing_case(
            "n = 0",
            &["`n` = 0"],
            edited(|v| {
                v["n"] = json!(0);
                v["positions"] = json!([]);
                v["contacts"] = json!([]);
                v["z_c"] = json!(0.0);
            }),
        ),
        packing_case(
            "n differs from the positions",
            &["`n` = 127", "128"],
            edited(|v| v["n"] = json!(127)),
        ),
        packing_case(
            "null coordinate names key and index",
            &["`positions[3][1]`", "null"],
            edited(|v| v["positions"][3][1] = Value::Null),
        ),
        packing_case(
            "short position names the index",
            &["`positions[2]`"],
            edited(|v| v["positions"][2] = json!([0.1, 0.2])),
        ),
        packing_case(
            "string radius names the key",
            &["`radius`"],
            edited(|v| v["radius"] = json!("big")),
        ),
        packing_case(
            "negative radius",
            &["`radius` = -0.01"],
            edited(|v| v["radius"] = json!(-0.01)),
        ),
        packing_case(
            "zero box side",
            &["`box` side z = 0"],
            edited(|v| v["box"][2] = json!(0.0)),
        ),
        packing_case(
            "a box that does not match the positions (ran forever)",
            &["the spheres fill phi", "= 0 of the box", "must be in (0,"],
            edited(|v| v["box"][2] = json!(1e308)),
        ),
        packing_case(
            "box under 4 diameters",
            &["`box` side", "4 d"],
            edited(|v| {
                let l = 3.5 * d;
                v["box"] = json!([l, l, l]);
            }),
        ),
        packing_case(
            "z_c contradicts the contacts",
            &["`z_c` = 9", "contradicts"],
            edited(|v| v["z_c"] = json!(9.0)),
        ),
        packing_case(
            "negative z_py",
            &["`z_py` = -1"],
            edited(|v| v["z_py"] = json!(-1.0)),
        ),
        packing_case(
            "tau negative",
            &["`tau` = -1"],
            edited(|v| v["tau"] = json!(-1.0)),
        ),
        packing_case(
            "negative seed names the key",
            &["`seed`"],
            edited(|v| v["seed"] = json!(-1)),
        ),
        packing_case(
            "missing key",
            &["missing field `contacts`"],
            edited(|v| {
                v.as_object_mut().unwrap().remove("contacts");
            }),
        ),
        packing_case(
            "another format",
            &["not a packing file", "scene"],
            edited(|v| v["format"] = json!("scene")),
        ),
        packing_case(
            "unknown version (number)",
            &["`version` 2", "reads version 1"],
            edited(|v| v["version"] = json!(2)),
        ),
        packing_case(
            "version as a string (said `version \"1\" is not supported (reads 1)`)",
            &[
                "`version` must be a number",
                "the string \"1\"",
                "\"version\": 1",
            ],
            edited(|v| v["version"] = json!("1")),
        ),
        packing_case(
            "not JSON",
            &["not JSON", "line"],
            "{\"format\": \"shs-packing\", \"n\": ".to_string(),
        ),
        packing_case("duplicate key", &["duplicate field `n`"], {
            let t = edited(|_| {});
            // the top-level key (indented by two), not the sampler's config
            t.replacen("\n  \"n\": 128,", "\n  \"n\": 128,\n  \"n\": 128,", 1)
        }),
        case(
            "missing file",
            1,
            &["nothere.json", "No such file"],
            |dir: &Path| {
                vec![
                    "compress".into(),
                    s(dir, "nothere.json"),
                    "--out".into(),
                    s(dir, "run"),
                ]
            },
        ),
        case(
            "export refuses an overlapping packing",
            1,
            &[&overlap_pair],
            consume(overlap.clone(), Consumer::Export),
        ),
        case(
            "bench refuses an overlapping packing",
            1,
            &[&overlap_pair],
            consume(overlap.clone(), Consumer::Bench),
        ),
    ];
    if Path::new("/usr/bin/lmp").is_file() {
        cases.push(case(
            "validate refuses an overlapping packing",
            1,
            &[&overlap_pair],
            consume(overlap, Consumer::Validate),
        ));
    } else {
        eprintln!(
            "note: /usr/bin/lmp missing, the validate case is skipped (validate looks for the peer first)"
        );
    }
    run_table(cases);
}

// ------------------------------------------------------ parameter files

/// `compress` of the base packing with `toml` as `--params`.
fn params_case(name: &'static str, mentions: &[&str], toml: &'static str) -> Case {
    case(name, 1, mentions, move |dir: &Path| {
        std::fs::write(dir.join("p.json"), edited(|_| {})).unwrap();
        std::fs::write(dir.join("params.toml"), toml).unwrap();
        vec![
            "compress".into(),
            s(dir, "p.json"),
            "--out".into(),
            s(dir, "run"),
            "--params".into(),
            s(dir, "params.toml"),
        ]
    })
}

#[test]
fn bad_parameters_are_refused_before_any_output() {
    run_table(vec![
        params_case(
            "infinite bond modulus",
            &["`bond.modulus` = inf"],
            "[material]\nbond_modulus = inf\n",
        ),
        params_case(
            "infinite contact modulus",
            &["`contact.modulus` = inf"],
            "[contact]\nmodulus = inf\n",
        ),
        params_case(
            "NaN contact modulus",
            &["`contact.modulus` = NaN"],
            "[material]\ncontact_modulus = nan\n",
        ),
        params_case(
            "infinite strength",
            &["`bond.tensile_strength` = inf"],
            "[bond]\nlaw = \"bpm\"\ntensile_strength = inf\n",
        ),
        params_case(
            "infinite density",
            &["`material.density` = inf"],
            "[material]\ndensity = inf\n",
        ),
        params_case(
            "infinite energy growth factor",
            &["`energy_growth_factor` = inf"],
            "[solver]\nenergy_growth_factor = inf\n",
        ),
        params_case(
            "infinite dt factor",
            &["`dt_factor` = inf"],
            "[solver]\ndt_factor = inf\n",
        ),
        params_case(
            "negative restitution",
            &["`contact.restitution` = -0.1", "(0, 1]"],
            "[material]\nrestitution = -0.1\n",
        ),
        params_case(
            "negative wall speed",
            &["`wall_speed` = -0.01"],
            "[compression]\nwall_speed = -0.01\n",
        ),
        params_case(
            "negative bond-stress strain names the entry",
            &["`bond_stress_strains` = -0.2 (entry 1)"],
            "[compression]\nbond_stress_strains = [0.1, -0.2]\n",
        ),
        params_case(
            "misspelt key",
            &["bond_modulos"],
            "[material]\nbond_modulos = 1e7\n",
        ),
        params_case(
            "a key the bond law does not take",
            &["tensile_strength"],
            "[bond]\nlaw = \"central\"\ntensile_strength = 1e6\n",
        ),
        params_case(
            "one key in both layouts",
            &["material.friction", "contact.friction"],
            "[material]\nfriction = 0.3\n[contact]\nfriction = 0.4\n",
        ),
        params_case(
            "unknown section",
            &["materials"],
            "[materials]\nbond_modulus = 1e7\n",
        ),
        params_case(
            "wrong type (earlier layout) names the key",
            &["\"stiff\"", "`bond.modulus`"],
            "[material]\nbond_modulus = \"stiff\"\n",
        ),
        params_case(
            "type error in [bond] names the key (said only `bond`)",
            &["`bond.modulus`", "\"stiff\"", "expected f64"],
            "[bond]\nmodulus = \"stiff\"\n",
        ),
        params_case(
            "type error in a bpm [bond] names the key",
            &["`bond.tensile_strength`", "law` = \"bpm\""],
            "[bond]\nlaw = \"bpm\"\ntensile_strength = [1]\n",
        ),
        params_case(
            "type error in [contact] names the key (said only `contact`)",
            &["`contact.friction`", "\"x\""],
            "[contact]\nfriction = \"x\"\n",
        ),
        params_case(
            "solver.threads beyond the bound (hung)",
            &["`solver.threads` = 100000", "[0, 1024]"],
            "[solver]\nthreads = 100000\n",
        ),
        case(
            "--threads beyond the bound (hung, ignored SIGTERM)",
            2,
            &["--threads", "100000", "[0, 1024]"],
            |dir: &Path| {
                std::fs::write(dir.join("p.json"), edited(|_| {})).unwrap();
                vec![
                    "compress".into(),
                    s(dir, "p.json"),
                    "--out".into(),
                    s(dir, "run"),
                    "--threads".into(),
                    "100000".into(),
                ]
            },
        ),
        case(
            "report --replicates beyond the bound (ran forever)",
            1,
            &["`--replicates` = 18446744073709551615", "[1, 1000000]"],
            |_: &Path| args(&["report", ".", "--replicates", "18446744073709551615"]),
        ),
        case(
            "absurd step count (ran forever)",
            1,
            &[
                "refusing a run of",
                "steps",
                "wall_speed 1.000e-12",
                "limit is 1e9 steps",
            ],
            |dir: &Path| {
                std::fs::write(dir.join("p.json"), edited(|_| {})).unwrap();
                vec![
                    "compress".into(),
                    s(dir, "p.json"),
                    "--out".into(),
                    s(dir, "run"),
                    "--wall-velocity".into(),
                    "1e-12".into(),
                ]
            },
        ),
        case(
            "negative wall velocity flag",
            1,
            &["`wall_speed`"],
            |dir: &Path| {
                std::fs::write(dir.join("p.json"), edited(|_| {})).unwrap();
                vec![
                    "compress".into(),
                    s(dir, "p.json"),
                    "--out".into(),
                    s(dir, "run"),
                    "--wall-velocity".into(),
                    "-1".into(),
                ]
            },
        ),
    ]);
}

/// An OS error is printed once (it was printed twice: in the message and
/// again as its source).
#[test]
fn os_errors_are_printed_once() {
    let dir = tempfile::tempdir().unwrap();
    for a in [
        args(&[
            "pack",
            "--n",
            "64",
            "--phi",
            "0.1",
            "--passes",
            "10",
            "--out",
            "/proc/p.json",
        ]),
        vec![
            "compress".into(),
            s(dir.path(), "nothere.json"),
            "--out".into(),
            s(dir.path(), "run"),
        ],
    ] {
        let o = Command::new(binary()).args(&a).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{a:?}: {err}");
        assert_eq!(err.matches("(os error").count(), 1, "{a:?}: {err}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

// ------------------------------------------------------- output targets

/// `compress` of the base packing into `run`, which `make` turns into
/// something that is not a writable directory.
fn out_case(name: &'static str, mentions: &[&str], make: fn(&Path)) -> Case {
    case(name, 1, mentions, move |dir: &Path| {
        std::fs::write(dir.join("p.json"), edited(|_| {})).unwrap();
        make(&dir.join("run"));
        vec![
            "compress".into(),
            s(dir, "p.json"),
            "--out".into(),
            s(dir, "run"),
            "--strain-max".into(),
            "0.001".into(),
        ]
    })
}

#[test]
fn output_targets_that_are_not_writable_directories_are_refused() {
    run_table(vec![
        out_case("symlink to a directory", &["is a symbolic link"], |run| {
            let real = run.with_file_name("real");
            std::fs::create_dir(&real).unwrap();
            std::fs::write(real.join("keep.txt"), "precious").unwrap();
            std::os::unix::fs::symlink(&real, run).unwrap();
        }),
        out_case("FIFO", &["is not a directory", "FIFO"], |run| {
            let ok = Command::new("mkfifo").arg(run).status().unwrap();
            assert!(ok.success());
        }),
        out_case("regular file", &["is not a directory"], |run| {
            std::fs::write(run, "precious").unwrap();
        }),
        out_case(
            "a directory that is not an earlier run's output",
            &["no summary.json", "not the output of an earlier run"],
            |run| {
                std::fs::create_dir(run).unwrap();
                std::fs::write(run.join("thesis.tex"), "precious").unwrap();
            },
        ),
        out_case("read-only directory", &["read-only directory"], |run| {
            use std::os::unix::fs::PermissionsExt;
            std::fs::create_dir(run).unwrap();
            std::fs::write(run.join("keep.txt"), "precious").unwrap();
            std::fs::set_permissions(run, std::fs::Permissions::from_mode(0o555)).unwrap();
        }),
    ]);
}

// ------------------------------------------------ scenes, other outputs

/// The example scene (two touching spheres, radius 0.01 m, one bond)
/// changed by `edit`, run as `scene s.json --out sc`.
fn scene_case(name: &'static str, mentions: &[&str], edit: fn(&mut Value)) -> Case {
    case(name, 1, mentions, move |dir: &Path| {
        let mut v: Value =
            serde_json::from_str(include_str!("../../examples/two_bonded_spheres.json")).unwrap();
        edit(&mut v);
        std::fs::write(dir.join("s.json"), v.to_string()).unwrap();
        args(&["scene", "s.json", "--out", "sc"])
    })
}

#[test]
fn scene_files_and_output_names_are_refused_clearly() {
    run_table(vec![
        scene_case(
            "wall normal of the wrong type (said \"expected a matrix array\")",
            &["`walls[0].normal`", "\"up\"", "array of length 3"],
            |v| v["walls"] = json!([{ "point": [0.0, 0.0, 0.3], "normal": "up" }]),
        ),
        scene_case(
            "wall normal of two numbers",
            &["`walls[0].normal`", "length 2"],
            |v| v["walls"] = json!([{ "point": [0.0, 0.0, 0.3], "normal": [0.0, 1.0] }]),
        ),
        scene_case(
            "a bond between spheres 20 R apart (created silently)",
            &[
                "`bonds` = (0, 1)",
                "gap is 9.000 (R_i + R_j)",
                "at most 1 (R_i + R_j)",
            ],
            |v| v["particles"][1]["position"] = json!([0.69, 0.5, 0.5]),
        ),
        scene_case(
            "overlapping spheres name the pair (was blamed on the time step)",
            &[
                "particles 0 and 1 overlap by 1.500",
                "`max_overlap_ratio` = 0.5",
                "not the time step",
            ],
            |v| v["particles"][1]["position"] = json!([0.495, 0.5, 0.5]),
        ),
        case(
            "modulus --seating touch without a load path says why (compress finds one)",
            1,
            &[
                "--seating touch",
                "highest or the lowest sphere",
                "--seating grip",
            ],
            |dir: &Path| {
                std::fs::write(dir.join("p.json"), edited(|_| {})).unwrap();
                args(&["modulus", "p.json", "--seating", "touch", "--out", "m.json"])
            },
        ),
        case(
            "study --out an existing file (said \"File exists (os error 17)\")",
            1,
            &["`--out` = F", "is not a directory"],
            |dir: &Path| {
                std::fs::write(dir.join("F"), "precious").unwrap();
                args(&["study", "accuracy", "--out", "F", "--quiet"])
            },
        ),
        case(
            "bench --out a directory (said \"X/: Not a directory\" after the benchmark)",
            1,
            &["`--out` = X/", "is a directory"],
            |dir: &Path| {
                std::fs::create_dir(dir.join("X")).unwrap();
                args(&["bench", "dem", "--quick", "--out", "X/"])
            },
        ),
        case(
            "bench --out a FIFO",
            1,
            &["`--out`", "FIFO"],
            |dir: &Path| {
                let ok = Command::new("mkfifo")
                    .arg(dir.join("b.csv"))
                    .status()
                    .unwrap();
                assert!(ok.success());
                args(&["bench", "dem", "--quick", "--out", "b.csv"])
            },
        ),
    ]);
}
