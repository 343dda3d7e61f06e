//! Percus-Yevick closed forms against hand-checked numbers and against each other.

use shsdem::shs::py;

/// The physics note's three state points (3 significant figures), and the
/// same points worked by hand to 4 decimals (quadratic of Eq. 3 solved on paper).
#[test]
fn coordination_number_at_reference_points() {
    for &(phi, tau, z_note, z_hand) in &[
        (0.3, 0.13, 3.37, 3.3663),
        (0.2, 0.14, 2.36, 2.3557),
        (0.35, 0.07, 4.73, 4.7343),
    ] {
        let z = py::coordination_number(phi, tau).unwrap().unwrap();
        assert!(
            (z - z_note).abs() < 0.005,
            "({phi}, {tau}): z = {z}, note {z_note}"
        );
        assert!(
            (z - z_hand).abs() < 2e-4,
            "({phi}, {tau}): z = {z}, hand {z_hand}"
        );
    }
}

/// On the percolation line the PY coordination number is exactly 2 (the
/// mean-field connectivity condition): two independent closed forms agree.
/// `lambda = 1/phi` solves Eq. 3 on the line for every phi, but it is the
/// *smallest* root only for phi > (sqrt(216) - 14)/10 = 0.0697 (the other root
/// is 12 (1 + phi/2)/(1 - phi)^2), so the check starts at phi = 0.1 (where a slightly stickier point still has a PY solution).
#[test]
fn percolation_line_is_where_z_equals_two() {
    for &phi in &[0.1, 0.15, 0.2, 0.3, 0.4, 0.5] {
        let tau = py::tau_percolation(phi).unwrap();
        let z = py::coordination_number(phi, tau).unwrap().unwrap();
        assert!((z - 2.0).abs() < 1e-9, "phi = {phi}: z(tau_perc) = {z}");
        // stickier than the line means more contacts
        let z_sticky = py::coordination_number(phi, 0.98 * tau).unwrap().unwrap();
        assert!(z_sticky > 2.0, "phi = {phi}: z(0.98 tau_perc) = {z_sticky}");
    }
}

/// The spinodal's maximum is the PY critical point (2 - sqrt 2)/6 at phi = 0.1213.
#[test]
fn spinodal_maximum_is_the_critical_point() {
    let (phi_c, tau_c) = py::critical_point();
    assert!((tau_c - 0.0976).abs() < 5e-5);
    assert!((phi_c - 0.1213).abs() < 5e-5);
    let (mut best_phi, mut best_tau) = (0.0, f64::MIN);
    for k in 1..100_000 {
        let phi = k as f64 * 5e-6;
        let t = py::tau_spinodal(phi).unwrap();
        if t > best_tau {
            best_tau = t;
            best_phi = phi;
        }
    }
    assert!((best_tau - tau_c).abs() < 1e-9, "max tau_sp = {best_tau}");
    assert!((best_phi - phi_c).abs() < 1e-4, "argmax = {best_phi}");
}

/// Below tau_disc the quadratic has no real root; just above it, it does.
#[test]
fn no_solution_region() {
    let phi = 0.3;
    let t = py::tau_no_solution(phi).unwrap();
    assert!(py::coordination_number(phi, t * 0.999).unwrap().is_none());
    assert!(py::coordination_number(phi, t * 1.001).unwrap().is_some());
}

/// Non-sticky limit: z vanishes like 1/tau (2 phi C / tau for tau -> inf).
#[test]
fn hard_sphere_limit() {
    let phi: f64 = 0.3;
    let tau = 1e6;
    let z = py::coordination_number(phi, tau).unwrap().unwrap();
    let c = (1.0 + phi / 2.0) / (1.0 - phi).powi(2);
    assert!((z * tau / (2.0 * phi * c) - 1.0).abs() < 1e-5);
}

#[test]
fn warnings_name_the_region() {
    // deep in the true two-phase region and below the PY spinodal
    let s = py::check_state_point(0.3, 0.06).unwrap();
    assert!(s.warnings.iter().any(|w| w.contains("spinodal")));
    assert!(s.warnings.iter().any(|w| w.contains("Miller")));
    // above percolation
    let s = py::check_state_point(0.2, 0.5).unwrap();
    assert!(s.warnings.iter().any(|w| w.contains("percolation")));
    // an ordinary gel point of the paper
    assert!(
        py::check_state_point(0.3, 0.13)
            .unwrap()
            .warnings
            .is_empty()
    );
}

#[test]
fn bad_inputs_name_the_parameter() {
    for (phi, tau, name) in [
        (0.0, 0.1, "phi"),
        (1.0, 0.1, "phi"),
        (f64::NAN, 0.1, "phi"),
        (0.3, 0.0, "tau"),
        (0.3, -1.0, "tau"),
    ] {
        match py::coordination_number(phi, tau) {
            Err(shsdem::Error::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("({phi}, {tau}) gave {other:?}"),
        }
    }
}
