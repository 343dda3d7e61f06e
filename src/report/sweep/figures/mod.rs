//! Figures of the sweep report that are not one section's own: the PY
//! diagram and z_c(SHS) vs z_c(PY) (Figs. 1, 3), the curve families (Figs.
//! 5, 6, 10) and the bond-stress PDFs (Fig. 7).

pub mod bond_stress;
pub mod curves;
pub mod phase_diagram;
