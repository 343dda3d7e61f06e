//! Property tests of the parameter file (TOML): random and mutated inputs
//! never panic; they parse or give an error, and whatever validates holds
//! only finite numbers (NaN and infinity are refused everywhere).

use proptest::prelude::*;
use shsdem::experiment::ExperimentParams;
use toml::Value;

/// Every section and key, at the defaults.
fn base() -> Value {
    Value::try_from(ExperimentParams::default()).unwrap()
}

fn bad_values() -> Vec<Value> {
    vec![
        Value::Float(f64::NAN),
        Value::Float(f64::INFINITY),
        Value::Float(f64::NEG_INFINITY),
        Value::Float(-1.0),
        Value::Float(0.0),
        Value::Float(1e308),
        Value::Float(5e-324),
        Value::Float(0.5),
        Value::Integer(-1),
        Value::Integer(i64::MAX),
        Value::String("x".into()),
        Value::Boolean(true),
        Value::Array(vec![Value::Float(f64::NAN)]),
        Value::Array(vec![]),
    ]
}

/// Edit: replace the `k`-th leaf of section `s` by bad value `b`, or drop
/// it, or misspell it; `byte` then sets one byte of the text.
#[derive(Debug, Clone)]
struct Edit {
    section: usize,
    key: usize,
    what: u8,
    bad: usize,
    byte: Option<(usize, u8)>,
}

fn edit() -> impl Strategy<Value = Edit> {
    (
        any::<usize>(),
        any::<usize>(),
        0u8..3,
        0..bad_values().len(),
        prop::option::weighted(0.2, (any::<usize>(), 32u8..127)),
    )
        .prop_map(|(section, key, what, bad, byte)| Edit {
            section,
            key,
            what,
            bad,
            byte,
        })
}

fn apply(edits: &[Edit]) -> String {
    let mut v = base();
    let mut bytes_edits = Vec::new();
    for e in edits {
        let t = v.as_table_mut().unwrap();
        let name = t.keys().nth(e.section % t.len()).unwrap().clone();
        if let Some(Value::Table(sec)) = t.get_mut(&name) {
            if sec.is_empty() {
                continue;
            }
            let k = sec.keys().nth(e.key % sec.len()).unwrap().clone();
            match e.what {
                0 => {
                    sec.insert(k, bad_values()[e.bad].clone());
                }
                1 => {
                    sec.remove(&k);
                }
                _ => {
                    let x = sec.remove(&k).unwrap();
                    sec.insert(format!("{k}x"), x);
                }
            }
        }
        if let Some(b) = e.byte {
            bytes_edits.push(b);
        }
    }
    let mut bytes = toml::to_string(&v).unwrap().into_bytes();
    for (at, b) in bytes_edits {
        let len = bytes.len();
        bytes[at % len] = b;
    }
    String::from_utf8(bytes).unwrap()
}

/// Every float in a TOML value.
fn floats(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Float(x) => out.push(*x),
        Value::Array(a) => a.iter().for_each(|x| floats(x, out)),
        Value::Table(t) => t.values().for_each(|x| floats(x, out)),
        _ => {}
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 500, ..ProptestConfig::default() })]

    #[test]
    fn mutated_parameter_files_parse_or_are_refused(edits in prop::collection::vec(edit(), 1..4)) {
        let text = apply(&edits);
        if let Ok(p) = ExperimentParams::from_toml_str(&text) {
            if p.validate().is_ok() {
                let mut xs = Vec::new();
                floats(&Value::try_from(&p).unwrap(), &mut xs);
                prop_assert!(xs.iter().all(|x| x.is_finite()), "{text}\n{xs:?}");
            }
        }
    }
}

#[test]
fn the_base_file_round_trips() {
    let text = toml::to_string(&base()).unwrap();
    assert_eq!(
        ExperimentParams::from_toml_str(&text).unwrap(),
        ExperimentParams::default()
    );
}
