//! Property tests of the JSON parsers (packing files, scene files): random
//! and mutated inputs never panic; they load, or give an error. A packing
//! that loads passes every rule, and the sampler's output always loads.

use proptest::prelude::*;
use serde_json::{Value, json};
use shsdem::dem::scene::Scene;
use shsdem::shs::{Packing, SamplerConfig, sample};
use std::path::Path;
use std::sync::OnceLock;

/// One edit of a JSON document; the numbers pick the place.
#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the node at the path by one of [`bad_values`].
    Replace(Vec<u64>, usize),
    /// Remove a child of the node at the path.
    Remove(Vec<u64>),
    /// Append a copy of a child (an array element twice, a contact twice).
    Duplicate(Vec<u64>),
    /// Add an unknown key to the object at the path.
    AddKey(Vec<u64>),
    /// Multiply a number by `1 + eps`.
    Nudge(Vec<u64>, f64),
    /// Set one byte of the text (ASCII).
    Byte(u64, u8),
    /// Cut the text.
    Truncate(u64),
}

fn bad_values() -> Vec<Value> {
    vec![
        Value::Null,
        json!(-1),
        json!(0),
        json!(-0.0),
        json!(1e308),
        json!(-1e308),
        json!(5e-324),
        json!(1e-300),
        json!(u64::MAX),
        json!(i64::MIN),
        json!(0.5),
        json!(2),
        json!("x"),
        json!([]),
        json!({}),
        json!(true),
        json!([0, 0]),
        json!([1.0, 2.0, 3.0]),
    ]
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let path = prop::collection::vec(any::<u64>(), 0..5);
    prop_oneof![
        (path.clone(), 0..bad_values().len()).prop_map(|(p, k)| Mutation::Replace(p, k)),
        path.clone().prop_map(Mutation::Remove),
        path.clone().prop_map(Mutation::Duplicate),
        path.clone().prop_map(Mutation::AddKey),
        (path, -1e-3..1e-3f64).prop_map(|(p, e)| Mutation::Nudge(p, e)),
        (any::<u64>(), 0u8..128).prop_map(|(at, b)| Mutation::Byte(at, b)),
        any::<u64>().prop_map(Mutation::Truncate),
    ]
}

/// The node a path leads to (each number picks a child, mod the count).
fn node<'a>(v: &'a mut Value, path: &[u64]) -> &'a mut Value {
    let Some((&r, rest)) = path.split_first() else {
        return v;
    };
    let len = match &*v {
        Value::Object(m) => m.len(),
        Value::Array(a) => a.len(),
        _ => 0,
    };
    if len == 0 {
        return v;
    }
    let i = r as usize % len;
    match v {
        Value::Object(m) => node(m.values_mut().nth(i).unwrap(), rest),
        Value::Array(a) => node(&mut a[i], rest),
        _ => unreachable!("only objects and arrays have children"),
    }
}

fn apply(base: &Value, mutations: &[Mutation]) -> String {
    let mut v = base.clone();
    let mut text_edits = Vec::new();
    for m in mutations {
        match m {
            Mutation::Replace(p, k) => *node(&mut v, p) = bad_values()[*k].clone(),
            Mutation::Remove(p) => {
                let (last, head) = p.split_last().map_or((0, &p[..]), |(l, h)| (*l, h));
                match node(&mut v, head) {
                    Value::Object(m) if !m.is_empty() => {
                        let k = m.keys().nth(last as usize % m.len()).unwrap().clone();
                        m.remove(&k);
                    }
                    Value::Array(a) if !a.is_empty() => {
                        let len = a.len();
                        a.remove(last as usize % len);
                    }
                    _ => {}
                }
            }
            Mutation::Duplicate(p) => {
                if let Value::Array(a) = node(&mut v, p) {
                    if let Some(x) = a.first().cloned() {
                        a.push(x);
                    }
                }
            }
            Mutation::AddKey(p) => {
                if let Value::Object(m) = node(&mut v, p) {
                    m.insert("unexpected_key".into(), json!(1));
                }
            }
            Mutation::Nudge(p, e) => {
                let n = node(&mut v, p);
                if let Some(x) = n.as_f64() {
                    if let Some(y) = serde_json::Number::from_f64(x * (1.0 + e)) {
                        *n = Value::Number(y);
                    }
                }
            }
            other => text_edits.push(other.clone()),
        }
    }
    let mut bytes = serde_json::to_vec(&v).unwrap();
    for m in text_edits {
        match m {
            Mutation::Byte(at, b) if !bytes.is_empty() => {
                let len = bytes.len();
                bytes[at as usize % len] = b;
            }
            Mutation::Truncate(at) => {
                let len = bytes.len() as u64 + 1;
                bytes.truncate((at % len) as usize);
            }
            _ => {}
        }
    }
    String::from_utf8(bytes).expect("ASCII edits keep UTF-8")
}

/// A small sampled packing as JSON.
fn packing_json() -> &'static Value {
    static BASE: OnceLock<Value> = OnceLock::new();
    BASE.get_or_init(|| {
        let cfg = SamplerConfig {
            n: 48,
            phi: 0.15,
            tau: 0.1,
            seed: 2,
            passes: 40,
            ..Default::default()
        };
        let p = Packing::from_sample(&cfg, &sample(&cfg, |_| {}).unwrap()).unwrap();
        assert!(!p.contacts.is_empty());
        serde_json::to_value(&p).unwrap()
    })
}

fn scene_json() -> &'static Value {
    static BASE: OnceLock<Value> = OnceLock::new();
    BASE.get_or_init(|| {
        let text = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/two_bonded_spheres.json"),
        )
        .unwrap();
        serde_json::from_str(&text).unwrap()
    })
}

/// The main rules, checked here independently of the library (all pairs,
/// no cell list): centres in the box, no overlap beyond 1e-6 d, contacts
/// i < j < n at contact, every touching pair listed, phi and z_c consistent.
fn keeps_the_rules(p: &Packing) -> Result<(), TestCaseError> {
    let d = 2.0 * p.radius;
    let bx = shsdem::space::PeriodicBox {
        lengths: p.box_lengths,
        periodic: [true; 3],
        tilt: [0.0; 3],
    };
    let c = p.centres();
    prop_assert!(p.n >= 2 && p.n == c.len());
    for x in &p.positions {
        for a in 0..3 {
            let l = p.box_lengths[a];
            prop_assert!(x[a] >= -1e-9 * l && x[a] < l * (1.0 + 1e-9), "{x:?}");
        }
    }
    let phi = p.n as f64 * std::f64::consts::PI * d.powi(3) / (6.0 * bx.volume());
    prop_assert!((p.phi / phi - 1.0).abs() <= 1e-9);
    prop_assert!((p.z_c - 2.0 * p.contacts.len() as f64 / p.n as f64).abs() <= 1e-9 * p.z_c);
    let mut listed = std::collections::HashSet::new();
    for &[i, j] in &p.contacts {
        prop_assert!(i < j && j < p.n && listed.insert((i, j)));
        prop_assert!((bx.delta(&c[i], &c[j]).norm() / d - 1.0).abs() <= 1e-9);
    }
    for i in 0..p.n {
        for j in i + 1..p.n {
            let r = bx.delta(&c[i], &c[j]).norm() / d;
            prop_assert!(r >= 1.0 - 1e-6, "spheres {i}, {j} at {r} d");
            if (r - 1.0).abs() < 0.5e-9 {
                prop_assert!(listed.contains(&(i, j)), "{i}, {j} touch, not listed");
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// A mutated packing loads only if it keeps every rule; it never panics.
    #[test]
    fn mutated_packings_load_or_are_refused(ms in prop::collection::vec(mutation(), 1..4)) {
        let text = apply(packing_json(), &ms);
        if let Ok(p) = Packing::from_json(&text, Path::new("m.json")) {
            keeps_the_rules(&p)?;
            // what loads writes back to what loads the same
            let again = serde_json::to_string(&p).unwrap();
            prop_assert_eq!(Packing::from_json(&again, Path::new("m.json")).unwrap(), p);
        }
    }

    /// A mutated scene parses or is refused; it never panics.
    #[test]
    fn mutated_scenes_parse_or_are_refused(ms in prop::collection::vec(mutation(), 1..4)) {
        let text = apply(scene_json(), &ms);
        let _ = Scene::from_json(&text, Path::new("s.json"));
    }

    /// Any values in the fields: `validate` answers, never panics.
    #[test]
    fn arbitrary_fields_validate_or_are_refused(
        radius in prop_oneof![any::<f64>(), 1e-3..0.2f64],
        side in prop_oneof![any::<f64>(), 0.5..2.0f64],
        xs in prop::collection::vec(prop_oneof![any::<f64>(), -0.1..1.1f64], 0..24),
        phi in any::<f64>(),
        contacts in prop::collection::vec((0usize..10, 0usize..10), 0..4),
    ) {
        let mut p: Packing = serde_json::from_value(packing_json().clone()).unwrap();
        let n = xs.len() / 3;
        p.n = n;
        p.positions = xs.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        p.radius = radius;
        p.box_lengths = [side, side, side];
        p.phi = phi;
        p.contacts = contacts.into_iter().map(|(i, j)| [i, j]).collect();
        p.z_c = 2.0 * p.contacts.len() as f64 / n.max(1) as f64;
        let _ = p.validate();
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Whatever the sampler accepts, it finishes and its packing keeps
    /// every rule of the file (extreme box sides and stickiness included).
    #[test]
    fn sampled_packings_always_load(
        n in 2usize..40,
        phi_exp in -7.0..-0.2f64,
        tau_exp in -300.0..300.0f64,
        side_exp in -12.0..12.0f64,
        passes in 0u64..4,
        seed in any::<u64>(),
    ) {
        let cfg = SamplerConfig {
            n,
            phi: 10f64.powf(phi_exp),
            tau: 10f64.powf(tau_exp),
            box_side: 10f64.powf(side_exp),
            passes,
            seed,
            init_sweeps: 3,
            ..Default::default()
        };
        if let Ok(s) = sample(&cfg, |_| {}) {
            let p = Packing::from_sample(&cfg, &s);
            prop_assert!(p.is_ok(), "{cfg:?}: {}", p.unwrap_err());
            let p = p.unwrap();
            keeps_the_rules(&p)?;
            let text = serde_json::to_string(&p).unwrap();
            prop_assert!(Packing::from_json(&text, Path::new("s.json")).is_ok());
        } else {
            prop_assert!(cfg.validate().is_err());
        }
    }
}

/// A packing written and read back is the packing that was sampled, bit
/// for bit (the sampler's 17-digit coordinates read exactly: with the
/// parser's default fast path some came back 1 ulp off, and a compression
/// of the file differed from one of the sample by 0.1 % in E).
#[test]
fn a_saved_packing_reads_back_bit_for_bit() {
    let cfg = SamplerConfig {
        n: 512,
        phi: 0.3,
        tau: 0.13,
        seed: 7,
        passes: 50,
        ..Default::default()
    };
    let s = sample(&cfg, |_| {}).unwrap();
    let p = Packing::from_sample(&cfg, &s).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("p.json");
    p.save(&f).unwrap();
    let q = Packing::load(&f).unwrap();
    let bits = |p: &Packing| -> Vec<u64> {
        p.positions
            .iter()
            .flat_map(|x| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>())
            .chain([p.radius.to_bits()])
            .collect()
    };
    assert_eq!(bits(&q), bits(&p));
}
