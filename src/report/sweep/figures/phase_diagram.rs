//! Fig. 1: the PY phase diagram in the (phi, tau) plane with the sweep's
//! state points; Fig. 3: z_c of the SHS packings against z_c(PY).
//!
//! Lines from `shs::py`: the percolation line, the spinodal (whose maximum
//! is the PY critical point), the line below which PY has no solution, and
//! z_PY contours; the true SHS critical point of Miller & Frenkel is marked
//! beside PY's. (PY's coexistence line is not in `shs::py` and not drawn.)

use crate::report::chart::{Axis, Chart, Layer, Legend, Mark, Panel};
use crate::report::sweep::doc::Doc;
use crate::report::sweep::load::SweepData;
use crate::report::sweep::stats::group_by;
use crate::shs::py;

/// tau on the z_PY = z contour at phi (None where the contour does not
/// reach phi): z = 2 phi lambda with lambda the smaller root of Eq. 3, so
/// tau = (phi/12) lambda + c / lambda - phi / (1 - phi).
pub fn contour_tau(phi: f64, z: f64) -> Option<f64> {
    if !(phi > 0.0 && phi < 1.0 && z > 0.0) {
        return None;
    }
    let l = z / (2.0 * phi);
    let c = (1.0 + phi / 2.0) / (1.0 - phi).powi(2);
    let tau = phi / 12.0 * l + c / l - phi / (1.0 - phi);
    // keep it only where lambda is the smaller root, i.e. PY gives z back
    let back = py::coordination_number(phi, tau).ok().flatten()?;
    (tau > 0.0 && (back - z).abs() < 1e-6 * z.max(1.0)).then_some(tau)
}

fn curve(f: impl Fn(f64) -> Option<f64>, phi_max: f64) -> Vec<(f64, f64)> {
    (1..=400)
        .map(|k| {
            let phi = phi_max * k as f64 / 400.0;
            (phi, f(phi).unwrap_or(f64::NAN))
        })
        .collect()
}

/// Fig. 1.
pub fn py_diagram(doc: &mut Doc, data: &SweepData) {
    let points: Vec<(String, (f64, f64))> = data
        .cases
        .iter()
        .filter(|c| c.id.phi.is_finite() && c.id.tau.is_finite())
        .map(|c| (c.id.group.clone(), (c.id.phi, c.id.tau)))
        .collect();
    let tau_max = points.iter().map(|p| p.1.1).fold(0.6f64, f64::max) * 1.05;
    let phi_max = 0.5;
    let mut p = Panel::new(
        "",
        Axis::linear("volume fraction phi (-)").range(0.0, phi_max),
        Axis::linear("stickiness tau (-)").range(0.0, tau_max),
    )
    .legend(Legend::UpperLeft)
    .with(
        Layer::new(
            "percolation tau_perc (z_PY = 2)",
            curve(|f| py::tau_percolation(f).ok(), phi_max),
            Mark::Line,
        )
        .color(0),
    )
    .with(
        Layer::new(
            "spinodal tau_sp",
            curve(|f| py::tau_spinodal(f).ok().filter(|t| *t > 0.0), phi_max),
            Mark::Line,
        )
        .color(1),
    )
    .with(
        Layer::new(
            "no PY solution below",
            curve(
                |f| py::tau_no_solution(f).ok().filter(|t| *t > 0.0),
                phi_max,
            ),
            Mark::Dashed,
        )
        .color(6),
    );
    for (k, z) in [1.0, 3.0, 4.0, 6.0].iter().enumerate() {
        p = p.with(
            Layer::new(
                if k == 0 {
                    "z_PY = 1, 3, 4, 6 (left to right)".to_string()
                } else {
                    String::new()
                },
                curve(|f| contour_tau(f, *z), phi_max),
                Mark::Dotted,
            )
            .color(5),
        );
    }
    let (pc_phi, pc_tau) = py::critical_point();
    p = p
        .with(Layer::new("PY critical point", vec![(pc_phi, pc_tau)], Mark::Hollow).color(1))
        .with(
            Layer::new(
                format!(
                    "true critical point (Miller & Frenkel): tau_c = {}, phi_c ~ {}",
                    py::TAU_CRITICAL_TRUE,
                    py::PHI_CRITICAL_TRUE
                ),
                vec![(py::PHI_CRITICAL_TRUE, py::TAU_CRITICAL_TRUE)],
                Mark::Hollow,
            )
            .color(6),
        );
    for (k, (g, pts)) in group_by(points, |p| p.0.clone()).into_iter().enumerate() {
        let mut xy: Vec<(f64, f64)> = pts.into_iter().map(|p| p.1).collect();
        xy.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        xy.dedup();
        p = p.with(Layer::new(format!("state points: {g}"), xy, Mark::Markers).color(2 + k % 4));
    }
    let mut c = Chart::new("Fig. 1: PY phase diagram and state points", vec![p]);
    c.panel_size = (900, 680);
    doc.figure(
        "fig01_py_diagram",
        "Fig. 1: PY phase diagram and the sweep's state points",
        &c,
    );
}

/// Fig. 3: every distinct packing's z_c(SHS) against z_c(PY).
pub fn coordination(doc: &mut Doc, data: &SweepData) {
    let what = "Fig. 3: z_c(SHS) vs z_c(PY)";
    let mut seen = std::collections::HashSet::new();
    let mut pts = Vec::new();
    for c in &data.cases {
        let Some(m) = c.measured() else { continue };
        let key = (
            c.id.n,
            c.id.phi.to_bits(),
            c.id.tau.to_bits(),
            c.id.seed,
            c.id.passes,
        );
        if let Some(z) = m.z_py
            && seen.insert(key)
        {
            pts.push((z, m.z_c_shs));
        }
    }
    if pts.is_empty() {
        doc.skip(what, "no complete case with a PY prediction");
        return;
    }
    let hi = pts.iter().fold(0.0f64, |a, p| a.max(p.0).max(p.1)) * 1.1;
    let p = Panel::new(
        "",
        Axis::linear("z_c(PY) (-)").range(0.0, hi),
        Axis::linear("z_c(SHS) (-)").range(0.0, hi),
    )
    .legend(Legend::UpperLeft)
    .with(Layer::new(format!("{} packings", pts.len()), pts, Mark::Markers).color(0))
    .with(Layer::new("identity", vec![(0.0, 0.0), (hi, hi)], Mark::Dashed).color(6));
    let mut c = Chart::new(what, vec![p]);
    c.panel_size = (700, 640);
    doc.figure("fig03_zc_shs_vs_py", what, &c);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contour_gives_its_z_back_and_z2_is_percolation() {
        // at phi = 0.1, z = 3 would need the larger root of Eq. 3: no contour
        assert_eq!(contour_tau(0.1, 3.0), None);
        for phi in [0.1, 0.2, 0.3, 0.4] {
            if phi > 0.15 {
                let t = contour_tau(phi, 3.0).unwrap();
                let z = py::coordination_number(phi, t).unwrap().unwrap();
                assert!((z - 3.0).abs() < 1e-9, "{z}");
            }
            let t2 = contour_tau(phi, 2.0).unwrap();
            let perc = py::tau_percolation(phi).unwrap();
            assert!((t2 - perc).abs() < 1e-9, "phi {phi}: {t2} vs {perc}");
        }
    }
}
