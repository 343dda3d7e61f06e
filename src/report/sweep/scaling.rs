//! Scaling groups: the power laws E/E_b = a nu_c0^mu and sigma_c/sigma_t =
//! b nu_c0^alpha (Eqs. 6-7, Fig. 8) for every reading and abscissa, with
//! and without the cases whose verdicts are false; lambda (Eq. 8) per state
//! point; every case over the paper's fits.
//!
//! A fit set is one group, N, seating and variant: its state points are
//! the bootstrap's clusters, its seeds the realizations.

use super::definitions::{
    ABSCISSAE, Abscissa, E_DEFAULT, E_READINGS, PAPER_LAMBDA, Quantity, Reading, SIGMA_DEFAULT,
    SIGMA_READINGS,
};
use super::doc::{Doc, slug};
use super::format::{Table, interval, mean_sd, opt, sig3};
use super::load::{CaseEntry, CaseStatus, SweepData};
use super::stats::{group_by, pearson, spread_of, state_point};
use crate::analysis::scaling::{
    Interval, MIN_CLUSTERS, ScalingFit, ScalingOptions, ScalingPoint, scaling_fit,
};
use crate::report::chart::{Axis, Chart, Layer, Legend, Mark, Panel};
use crate::sweep::Measured;
use crate::sweep::config::ReportKind;
use serde::Serialize;

/// The cases of one scaling fit.
#[derive(Debug, Clone)]
pub struct FitSet<'a> {
    pub group: String,
    pub n: usize,
    pub seating: String,
    pub variant: String,
    /// Every case of the set (complete or not), in manifest order.
    pub cases: Vec<&'a CaseEntry>,
}

impl FitSet<'_> {
    pub fn label(&self) -> String {
        format!(
            "{}, N = {}, {}, {}",
            self.group, self.n, self.seating, self.variant
        )
    }

    pub fn slug(&self) -> String {
        slug(&format!(
            "{}-N{}-{}-{}",
            self.group, self.n, self.seating, self.variant
        ))
    }

    /// The complete cases with their measurements.
    pub fn complete(&self) -> Vec<(&CaseEntry, &Measured)> {
        self.cases
            .iter()
            .filter_map(|c| c.measured().map(|m| (*c, m)))
            .collect()
    }

    /// A parameter of the set (its first case that has parameters).
    pub fn param(&self, path: &str) -> Option<f64> {
        self.cases.iter().find_map(|c| c.param(path))
    }
}

/// The scaling fit sets of a sweep, in file order.
pub fn fit_sets(data: &SweepData) -> Vec<FitSet<'_>> {
    let cases = data
        .cases
        .iter()
        .filter(|c| c.id.n > 0 && data.kind(&c.id.group) == ReportKind::Scaling);
    group_by(cases, |c| {
        (
            c.id.group.clone(),
            c.id.n,
            c.id.seating.clone(),
            c.id.variant.clone(),
        )
    })
    .into_iter()
    .map(|((group, n, seating, variant), cases)| FitSet {
        group,
        n,
        seating,
        variant,
        cases,
    })
    .collect()
}

/// One fit as the report states it (also written to report.json).
#[derive(Debug, Clone, Serialize)]
pub struct FitRecord {
    /// "E" or "sigma_c".
    pub quantity: &'static str,
    /// Reading name: tangent, secant, initial, sustained, first_drop,
    /// first_failure.
    pub reading: &'static str,
    pub abscissa: &'static str,
    /// Only cases whose verdict is true.
    pub verdict_only: bool,
    /// Realizations fitted.
    pub used: usize,
    /// Cases with the reading whose verdict is false (left out when
    /// `verdict_only`).
    pub verdict_false: usize,
    /// Complete cases without the reading (or with x or y <= 0).
    pub without_value: usize,
    pub fit: Option<ScalingFit>,
    /// Why there is no fit.
    pub error: Option<String>,
}

/// The scaling points of a reading against an abscissa, and the counts.
pub fn points(
    cases: &[(&CaseEntry, &Measured)],
    r: &Reading,
    a: &Abscissa,
    verdict_only: bool,
) -> (Vec<ScalingPoint>, usize, usize) {
    let (mut pts, mut verdict_false, mut without) = (Vec::new(), 0, 0);
    for (c, m) in cases {
        let (x, y) = ((a.value)(m), r.normalized(m));
        let Some(y) = y.filter(|y| y.is_finite() && *y > 0.0 && x.is_finite() && x > 0.0) else {
            without += 1;
            continue;
        };
        let ok = r.quantity.verdict(m);
        if !ok {
            verdict_false += 1;
        }
        if ok || !verdict_only {
            pts.push(ScalingPoint {
                group: state_point(c),
                x,
                y,
            });
        }
    }
    (pts, verdict_false, without)
}

/// Fit one reading against one abscissa.
pub fn fit(
    cases: &[(&CaseEntry, &Measured)],
    r: &Reading,
    a: &Abscissa,
    verdict_only: bool,
    opts: &ScalingOptions,
) -> FitRecord {
    let (pts, verdict_false, without_value) = points(cases, r, a, verdict_only);
    let res = scaling_fit(&pts, opts);
    FitRecord {
        quantity: match r.quantity {
            Quantity::Modulus => "E",
            Quantity::Strength => "sigma_c",
        },
        reading: r.name,
        abscissa: a.name,
        verdict_only,
        used: pts.len(),
        verdict_false,
        without_value,
        error: res.as_ref().err().map(|e| e.to_string()),
        fit: res.ok(),
    }
}

/// The fits of a set, as written to report.json.
#[derive(Debug, Clone, Serialize)]
pub struct SetResult {
    pub set: String,
    pub group: String,
    pub n: usize,
    pub seating: String,
    pub variant: String,
    pub state_points: usize,
    pub complete: usize,
    pub failed: usize,
    pub missing: usize,
    /// bond.radius_ratio of the set (for the r_b check).
    pub bond_radius_ratio: Option<f64>,
    pub lambda: Option<crate::analysis::scaling::Spread>,
    pub fits: Vec<FitRecord>,
}

impl SetResult {
    /// The fit of a reading against nu_c0.
    pub fn find(
        &self,
        quantity: Quantity,
        reading: &str,
        verdict_only: bool,
    ) -> Option<&FitRecord> {
        let q = match quantity {
            Quantity::Modulus => "E",
            Quantity::Strength => "sigma_c",
        };
        self.fits.iter().find(|f| {
            f.quantity == q
                && f.reading == reading
                && f.abscissa == "nu_c0"
                && f.verdict_only == verdict_only
        })
    }
}

fn filter_name(verdict_only: bool, q: Quantity) -> String {
    if verdict_only {
        format!("{} true", q.verdict_name())
    } else {
        "all".into()
    }
}

/// The full fit table (one abscissa).
fn full_table(fits: &[&FitRecord], q: Quantity) -> Table {
    let (ps, es) = q.symbols();
    let mut t = Table::new([
        "reading".to_string(),
        "cases".into(),
        "fitted".into(),
        "excluded (verdict false)".into(),
        ps.to_string(),
        format!("{ps} OLS 95 %"),
        format!("{ps} bootstrap 95 %"),
        es.to_string(),
        format!("{es} OLS 95 %"),
        format!("{es} bootstrap 95 %"),
        "R^2".into(),
    ]);
    for f in fits {
        let excluded = if f.verdict_only {
            f.verdict_false.to_string()
        } else {
            "0".into()
        };
        let name = format!("{} ({})", f.reading, filter_name(f.verdict_only, q));
        match &f.fit {
            Some(s) => t.row([
                name,
                (f.used + if f.verdict_only { f.verdict_false } else { 0 }).to_string(),
                format!("{} ({} state points)", s.points, s.groups),
                excluded,
                sig3(s.prefactor),
                interval(Some(s.prefactor_ols)),
                interval(s.prefactor_boot),
                sig3(s.exponent),
                interval(Some(s.exponent_ols)),
                interval(s.exponent_boot),
                sig3(s.r2),
            ]),
            None => t.row([
                name,
                (f.used + if f.verdict_only { f.verdict_false } else { 0 }).to_string(),
                "no fit".into(),
                excluded,
                f.error.clone().unwrap_or_default(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
                "-".into(),
            ]),
        }
    }
    t
}

/// A column header: `what`, with the bootstrap interval or OLS below
/// [`MIN_CLUSTERS`] state points.
pub fn boot_or_ols(what: &str) -> String {
    format!("{what} [bootstrap 95 %; OLS below {MIN_CLUSTERS} state points]")
}

/// A value with its bootstrap interval, or its OLS interval (so marked)
/// when there is no bootstrap (fewer than [`MIN_CLUSTERS`] state points).
pub fn with_interval(v: f64, boot: Option<Interval>, ols: Interval) -> String {
    match boot {
        Some(b) => format!("{} {}", sig3(v), interval(Some(b))),
        None => format!("{} (OLS {})", sig3(v), interval(Some(ols))),
    }
}

/// "4.91 [4.2, 5.6]" of a fit's exponent.
pub fn exponent_text(f: Option<&FitRecord>) -> String {
    match f.and_then(|f| f.fit.as_ref()) {
        Some(s) => with_interval(s.exponent, s.exponent_boot, s.exponent_ols),
        None => "-".into(),
    }
}

/// "1.92e-3 [1.5e-3, 2.4e-3]" of a fit's prefactor.
pub fn prefactor_text(f: Option<&FitRecord>) -> String {
    match f.and_then(|f| f.fit.as_ref()) {
        Some(s) => with_interval(s.prefactor, s.prefactor_boot, s.prefactor_ols),
        None => "-".into(),
    }
}

fn r2_text(f: Option<&FitRecord>) -> String {
    f.and_then(|f| f.fit.as_ref())
        .map_or("-".into(), |s| sig3(s.r2))
}

/// The paper's values beside this set's default fits.
fn paper_table(res: &SetResult) -> Table {
    let mut t = Table::new([
        "quantity",
        "paper",
        "this sweep, all cases",
        "this sweep, verdict true",
    ]);
    for (q, r) in [
        (Quantity::Modulus, &E_DEFAULT),
        (Quantity::Strength, &SIGMA_DEFAULT),
    ] {
        let (pa, pe, pr2) = q.paper();
        let (ps, es) = q.symbols();
        let all = res.find(q, r.name, false);
        let ver = res.find(q, r.name, true);
        t.row([
            format!("{ps} ({} {}, prefactor)", q.normalized(), r.name),
            sig3(pa),
            prefactor_text(all),
            prefactor_text(ver),
        ]);
        t.row([
            format!("{es} (exponent)"),
            sig3(pe),
            exponent_text(all),
            exponent_text(ver),
        ]);
        t.row([
            format!("R^2 ({})", q.normalized()),
            sig3(pr2),
            r2_text(all),
            r2_text(ver),
        ]);
    }
    t.row([
        "lambda (Eq. 8), mean ± sd (n)".to_string(),
        format!("~{}", sig3(PAPER_LAMBDA)),
        mean_sd(res.lambda),
        "-".into(),
    ]);
    t
}

/// Fits against the other abscissae, compactly.
fn compact_table(fits: &[FitRecord]) -> Table {
    let mut t = Table::new([
        "reading".to_string(),
        "abscissa".into(),
        "cases".into(),
        "prefactor".into(),
        boot_or_ols("exponent"),
        "R^2".into(),
    ]);
    for f in fits.iter().filter(|f| f.abscissa != "nu_c0") {
        let q = if f.quantity == "E" {
            Quantity::Modulus
        } else {
            Quantity::Strength
        };
        let name = format!(
            "{} {} ({})",
            f.quantity,
            f.reading,
            filter_name(f.verdict_only, q)
        );
        match &f.fit {
            Some(s) => t.row([
                name,
                f.abscissa.to_string(),
                s.points.to_string(),
                sig3(s.prefactor),
                with_interval(s.exponent, s.exponent_boot, s.exponent_ols),
                sig3(s.r2),
            ]),
            None => t.row([
                name,
                f.abscissa.to_string(),
                f.used.to_string(),
                "no fit".into(),
                f.error.clone().unwrap_or_default(),
                "-".into(),
            ]),
        }
    }
    t
}

/// Write the section of one set and return its fits.
pub fn section(doc: &mut Doc, set: &FitSet, opts: &ScalingOptions) -> SetResult {
    let done = set.complete();
    let failed = set
        .cases
        .iter()
        .filter(|c| matches!(c.status, CaseStatus::Failed(_)))
        .count();
    let missing = set
        .cases
        .iter()
        .filter(|c| matches!(c.status, CaseStatus::Missing(_)))
        .count();
    let points_of = group_by(done.iter().copied(), |(c, _)| state_point(c));
    doc.h2(&format!("Scaling: {}", set.label()));
    doc.para(&format!(
        "{} state points, {} complete realizations ({} failed, {} missing). \
         Fits of ln(y) on ln(x) (`analysis::scaling_fit`): OLS intervals treat every realization as independent; \
         the cluster bootstrap ({} replicates, seed {}) resamples whole state points and is the interval to quote \
         for a fit of at least {} state points; below that the OLS interval is quoted, marked \"OLS\".",
        points_of.len(),
        done.len(),
        failed,
        missing,
        opts.replicates,
        opts.seed,
        opts.min_clusters.max(3)
    ));
    let mut fits = Vec::new();
    for a in &ABSCISSAE {
        for r in E_READINGS.iter().chain(&SIGMA_READINGS) {
            for verdict_only in [false, true] {
                fits.push(fit(&done, r, a, verdict_only, opts));
            }
        }
    }
    bootstrap_notes(doc, &fits);
    let lambda = spread_of(done.iter().map(|(c, _)| *c), |c| c.measured()?.lambda);
    let res = SetResult {
        set: set.label(),
        group: set.group.clone(),
        n: set.n,
        seating: set.seating.clone(),
        variant: set.variant.clone(),
        state_points: points_of.len(),
        complete: done.len(),
        failed,
        missing,
        bond_radius_ratio: set.param("bond.radius_ratio"),
        lambda,
        fits,
    };

    doc.h3("The paper's values and this set's default fits (abscissa nu_c0)");
    doc.table(&paper_table(&res));
    for q in [Quantity::Modulus, Quantity::Strength] {
        let qname = if q == Quantity::Modulus {
            "E"
        } else {
            "sigma_c"
        };
        let rows: Vec<&FitRecord> = res
            .fits
            .iter()
            .filter(|f| f.abscissa == "nu_c0" && f.quantity == qname)
            .collect();
        doc.h3(&format!(
            "{} = prefactor nu_c0^exponent, every reading (nu_c0 = {})",
            q.normalized(),
            ABSCISSAE[0].meaning
        ));
        doc.table(&full_table(&rows, q));
    }
    doc.h3("Other abscissae");
    doc.para(
        &ABSCISSAE[1..]
            .iter()
            .map(|a| format!("`{}` = {}", a.name, a.meaning))
            .collect::<Vec<_>>()
            .join("; "),
    );
    doc.table(&compact_table(&res.fits));

    state_point_tables(doc, &points_of, &res);
    figures(doc, set, &done, &res);
    case_table(doc, &done);
    res
}

/// Why some fits quote OLS, and how many resamples had no slope.
fn bootstrap_notes(doc: &mut Doc, fits: &[FitRecord]) {
    let fitted = || fits.iter().filter_map(|f| f.fit.as_ref());
    let withheld: Vec<&ScalingFit> = fitted()
        .filter(|f| f.bootstrap_withheld.is_some())
        .collect();
    if let Some(why) = withheld.first().and_then(|f| f.bootstrap_withheld.as_ref()) {
        doc.para(&format!(
            "{} of {} fits quote OLS (for example: {why}).",
            withheld.len(),
            fitted().count()
        ));
    }
    let (degenerate, kept) =
        fitted().fold((0, 0), |(d, k), f| (d + f.degenerate, k + f.replicates));
    if degenerate > 0 {
        doc.para(&format!(
            "Bootstrap resamples whose points all shared one abscissa (no slope) were redrawn: \
             {degenerate}, beside {kept} kept over this section's fits (per fit in report.json, `degenerate`)."
        ));
    }
}

/// Per state point: seeds, z_c0, nu_c0, E/E_fit, sigma_c/sigma_fit, lambda;
/// lambda overall and its correlations.
fn state_point_tables(
    doc: &mut Doc,
    points_of: &[(String, Vec<(&CaseEntry, &Measured)>)],
    res: &SetResult,
) {
    doc.h3("State points: mean ± sd (realizations) over the paper's fits and lambda");
    doc.para(
        "E_fit = 1.92e-3 E_b nu_c0^4.91 and sigma_fit = 4.1e-3 sigma_t nu_c0^3.04 at each case's own nu_c0 \
         (default readings: E tangent, sigma_c sustained).",
    );
    let mut t = Table::new([
        "(phi, tau)",
        "complete",
        "z_c0",
        "nu_c0",
        "E/E_fit",
        "sigma_c/sigma_fit",
        "lambda",
    ]);
    for (sp, cs) in points_of {
        let cases = || cs.iter().map(|(c, _)| *c);
        t.row([
            sp.clone(),
            cs.len().to_string(),
            mean_sd(spread_of(cases(), |c| Some(c.measured()?.z_c0))),
            mean_sd(spread_of(cases(), |c| Some(c.measured()?.nu_c0))),
            mean_sd(spread_of(cases(), |c| {
                E_DEFAULT.over_paper_fit(c.measured()?)
            })),
            mean_sd(spread_of(cases(), |c| {
                SIGMA_DEFAULT.over_paper_fit(c.measured()?)
            })),
            mean_sd(spread_of(cases(), |c| c.measured()?.lambda)),
        ]);
    }
    let all = || {
        points_of
            .iter()
            .flat_map(|(_, v)| v.iter().map(|(c, _)| *c))
    };
    t.row([
        "all".to_string(),
        all().count().to_string(),
        mean_sd(spread_of(all(), |c| Some(c.measured()?.z_c0))),
        mean_sd(spread_of(all(), |c| Some(c.measured()?.nu_c0))),
        mean_sd(spread_of(all(), |c| {
            E_DEFAULT.over_paper_fit(c.measured()?)
        })),
        mean_sd(spread_of(all(), |c| {
            SIGMA_DEFAULT.over_paper_fit(c.measured()?)
        })),
        mean_sd(res.lambda),
    ]);
    doc.table(&t);

    doc.h3("lambda against the initial state");
    let lam: Vec<(&Measured, f64, f64)> = points_of
        .iter()
        .flat_map(|(_, v)| v.iter())
        .filter_map(|(c, m)| m.lambda.map(|l| (*m, c.id.tau, l)))
        .collect();
    let mut t = Table::new(["variable", "Pearson r with lambda", "pairs"]);
    let rows: [(&str, Vec<(f64, f64)>); 3] = [
        (
            "phi0 (phi0_wall)",
            lam.iter().map(|(m, _, l)| (m.phi0_wall, *l)).collect(),
        ),
        ("tau", lam.iter().map(|(_, tau, l)| (*tau, *l)).collect()),
        ("nu_c0", lam.iter().map(|(m, _, l)| (m.nu_c0, *l)).collect()),
    ];
    for (name, pairs) in rows {
        t.row([
            name.to_string(),
            opt(pearson(&pairs)),
            pairs.len().to_string(),
        ]);
    }
    doc.table(&t);
}

/// Fig. 8 for the set: E/E_b and sigma_c/sigma_t against nu_c0 (with this
/// fit and the paper's) and against z_c0.
fn figures(doc: &mut Doc, set: &FitSet, done: &[(&CaseEntry, &Measured)], res: &SetResult) {
    for (q, r, tag) in [
        (Quantity::Modulus, &E_DEFAULT, "a"),
        (Quantity::Strength, &SIGMA_DEFAULT, "b"),
    ] {
        let (ps, es) = q.symbols();
        let (pa, pe, _) = q.paper();
        let mut ok_nu = Vec::new();
        let mut bad_nu = Vec::new();
        let mut ok_z = Vec::new();
        let mut bad_z = Vec::new();
        for (_, m) in done {
            let Some(y) = r.normalized(m) else { continue };
            if q.verdict(m) {
                ok_nu.push((m.nu_c0, y));
                ok_z.push((m.z_c0, y));
            } else {
                bad_nu.push((m.nu_c0, y));
                bad_z.push((m.z_c0, y));
            }
        }
        let xs: Vec<f64> = ok_nu
            .iter()
            .chain(&bad_nu)
            .map(|p| p.0)
            .filter(|x| *x > 0.0)
            .collect();
        let caption = format!(
            "Fig. 8{tag}: {} vs nu_c0 and z_c0 ({} {}), {}",
            q.normalized(),
            if q == Quantity::Modulus {
                "E"
            } else {
                "sigma_c"
            },
            r.name,
            set.label()
        );
        if xs.is_empty() {
            doc.skip(&caption, "no complete case with this reading");
            continue;
        }
        let (x0, x1) = xs
            .iter()
            .fold((f64::INFINITY, 0.0f64), |a, x| (a.0.min(*x), a.1.max(*x)));
        let line = |a: f64, e: f64| -> Vec<(f64, f64)> {
            (0..=40)
                .map(|k| {
                    let x = x0 * (x1 / x0).powf(k as f64 / 40.0);
                    (x, a * x.powf(e))
                })
                .collect()
        };
        let verdict = q.verdict_name();
        let mut left = Panel::new(
            format!("{} vs nu_c0", q.normalized()),
            Axis::log("nu_c0 = z_c0 phi0 (-)"),
            Axis::log(format!("{} (-)", q.normalized())),
        )
        .legend(Legend::LowerRight)
        .with(Layer::new(format!("{verdict} true"), ok_nu, Mark::Markers).color(0))
        .with(Layer::new(format!("{verdict} false"), bad_nu, Mark::Hollow).color(1));
        if let Some(f) = res.find(q, r.name, false).and_then(|f| f.fit.as_ref()) {
            left = left.with(
                Layer::new(
                    format!(
                        "fit: {ps} = {}, {es} = {}, R^2 = {}",
                        sig3(f.prefactor),
                        sig3(f.exponent),
                        sig3(f.r2)
                    ),
                    line(f.prefactor, f.exponent),
                    Mark::Line,
                )
                .color(2),
            );
        }
        left = left.with(
            Layer::new(
                format!("paper: {ps} = {}, {es} = {}", sig3(pa), sig3(pe)),
                line(pa, pe),
                Mark::Dashed,
            )
            .color(6),
        );
        let right = Panel::new(
            format!("{} vs z_c0", q.normalized()),
            Axis::log("z_c0 (bonds per sphere)"),
            Axis::log(format!("{} (-)", q.normalized())),
        )
        .legend(Legend::LowerRight)
        .with(Layer::new(format!("{verdict} true"), ok_z, Mark::Markers).color(0))
        .with(Layer::new(format!("{verdict} false"), bad_z, Mark::Hollow).color(1));
        let chart = Chart::new(caption.clone(), vec![left, right]);
        doc.figure(&format!("fig08{tag}_{}", set.slug()), &caption, &chart);
    }
}

/// Every case of the set, in a collapsed block.
fn case_table(doc: &mut Doc, done: &[(&CaseEntry, &Measured)]) {
    let mut t = Table::new([
        "case",
        "(phi, tau)",
        "seed",
        "z_c0",
        "nu_c0",
        "E (Pa)",
        "E/E_fit",
        "elastic regime",
        "sigma_c (Pa)",
        "sigma_c/sigma_fit",
        "collapse before densification",
        "lambda",
        "status",
    ]);
    for (c, m) in done {
        t.row([
            c.id.index.to_string(),
            state_point(c),
            c.id.seed.to_string(),
            sig3(m.z_c0),
            sig3(m.nu_c0),
            opt((E_DEFAULT.value)(m)),
            opt(E_DEFAULT.over_paper_fit(m)),
            m.elastic_regime.to_string(),
            opt((SIGMA_DEFAULT.value)(m)),
            opt(SIGMA_DEFAULT.over_paper_fit(m)),
            m.collapse_before_densification.to_string(),
            opt(m.lambda),
            m.status.clone(),
        ]);
    }
    doc.md
        .push_str("<details><summary>Every case of the set (default readings)</summary>\n\n");
    doc.table(&t);
    doc.md.push_str("</details>\n\n");
}
