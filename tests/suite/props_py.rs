//! Property tests of the PY closed forms over (phi, tau) in wide ranges,
//! special values included: they never panic, and whatever they return is
//! finite; refused points are refused by name.

use proptest::prelude::*;
use shsdem::Error;
use shsdem::shs::py;

fn phi() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        0.0..1.0f64,
        -1.0..2.0f64,
        Just(py::PHI_CLOSE_PACKED)
    ]
}

fn tau() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        (-300.0..300.0f64).prop_map(|e| 10f64.powf(e)),
        -1.0..1.0f64
    ]
}

fn refused_by_name<T>(r: &shsdem::Result<T>) -> bool {
    matches!(
        r,
        Err(Error::InvalidParameter {
            name: "phi" | "tau",
            ..
        })
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn closed_forms_answer_everywhere(phi in phi(), tau in tau()) {
        let valid = phi > 0.0 && phi < py::PHI_CLOSE_PACKED && tau > 0.0 && tau.is_finite();
        let z = py::coordination_number(phi, tau);
        let s = py::check_state_point(phi, tau);
        prop_assert_eq!(z.is_ok(), valid);
        prop_assert_eq!(s.is_ok(), valid);
        if !valid {
            prop_assert!(refused_by_name(&z) && refused_by_name(&s));
            return Ok(());
        }
        if let Some(z) = z.unwrap() {
            prop_assert!(z.is_finite() && z >= 0.0, "z({phi}, {tau}) = {z}");
        }
        let s = s.unwrap();
        prop_assert!(s.tau_percolation.is_finite() && s.tau_spinodal.is_finite());
        prop_assert!(s.z_py.is_none_or(|z| z.is_finite()));
        prop_assert_eq!(phi > 0.5, s.warnings.iter().any(|w| w.contains("not reliable")));
        prop_assert!(py::tau_no_solution(phi).unwrap().is_finite());
    }
}
