//! The sweep file (TOML) and its expansion into cases.
//!
//! ```toml
//! [sweep]
//! name = "paper"                  # used in the report and the Slurm job name
//! description = "..."
//!
//! [defaults]                      # every case, unless a group says otherwise
//! n = 2048                        # spheres (a list in a group: one case each)
//! passes = 3000                   # sampler passes
//! seeds = [1, 2, 3]               # realizations
//! seating = "grip"                # or ["grip", "touch"]
//! [defaults.params]               # any [material] [solver] [compression]
//! compression.strain_max = 0.5    # [analysis] [bond] keys of `compress --params`
//!
//! [[group]]
//! name = "named points"
//! points = [[0.2, 0.14], [0.3, 0.13]]   # (phi, tau) pairs, and/or
//! phi = [0.25, 0.3]                      # phi x tau products
//! tau = [0.11]
//! [[group.variant]]                      # optional: parameter variants
//! label = "Eb5MPa"
//! params = { material = { bond_modulus = 5e6, contact_modulus = 5e6 } }
//! ```
//!
//! A file may also run the groups of other sweep files first, with a
//! parameter overlay (`[[base]] file = "../sensitivity.toml"`, `params =
//! {...}`; see [`BaseSweep`]): the same study under another protocol
//! without copying it.
//!
//! A group expands to state points x n x seating x variants x seeds, in
//! that order; the cases of all groups are numbered from 0 in file order
//! (the `--case k` and Slurm array index). Each case's identity is a hash of
//! what determines its result (state point, seed, n, passes and the merged
//! parameters, without the thread count, which does not change a bit), so a
//! changed file reruns only the cases it changed.

use crate::error::{Error, Result};
use crate::experiment::ExperimentParams;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One value or a list of them.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum OneOrMany<T> {
    One(T),
    Many(Vec<T>),
}

impl<T: Clone> OneOrMany<T> {
    fn to_vec(&self) -> Vec<T> {
        match self {
            OneOrMany::One(v) => vec![v.clone()],
            OneOrMany::Many(v) => v.clone(),
        }
    }
}

/// `[sweep]`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepHeader {
    /// Name of the sweep (report title, Slurm job name).
    #[serde(default)]
    pub name: String,
    /// Free text for the report.
    #[serde(default)]
    pub description: String,
}

/// Fields a group may set (`[defaults]` has the same, without points).
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFields {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub n: Option<OneOrMany<usize>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub passes: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seeds: Option<OneOrMany<u64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seating: Option<OneOrMany<String>>,
    /// Parameter overrides (the `compress --params` TOML as a table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub params: Option<toml::Table>,
}

/// A parameter variant of a group.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Short label (file names, report tables).
    pub label: String,
    /// Parameter overrides on top of the group's.
    #[serde(default)]
    pub params: toml::Table,
}

/// `[[group]]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Group {
    /// Name (report sections).
    pub name: String,
    /// Explicit (phi, tau) state points.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<[f64; 2]>,
    /// phi values of a phi x tau product.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub phi: Vec<f64>,
    /// tau values of a phi x tau product.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tau: Vec<f64>,
    #[serde(flatten)]
    pub fields: CaseFields,
    /// Parameter variants (default: one, without overrides).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variant: Vec<Variant>,
    /// How `shsdem report` presents the group.
    #[serde(default)]
    pub report: GroupReport,
}

/// What a group is for, in the report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReportKind {
    /// Power laws across state points (Eqs. 6-7, Fig. 8).
    #[default]
    Scaling,
    /// E and sigma_c against N (Fig. 9).
    FiniteSize,
    /// E and sigma_c against the sampler's passes.
    Protocol,
    /// E and sigma_c against a parameter (Figs. 11-13).
    Sensitivity,
    /// Every reading's error against the group's most converged setting,
    /// against the run's cost, and whether a failing setting was reported
    /// (issue 12: `accuracy.csv`, the Pareto and stability charts).
    Accuracy,
    /// The static tangent E against the explicit runs of the same packing
    /// (`shsdem study statics`: variants `small-strain` and the
    /// `reference`, default `explicit`); `shsdem report` leaves it out.
    Statics,
}

/// `[group.report]`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroupReport {
    pub kind: ReportKind,
    /// Sensitivity: the parameter path (e.g. "bond.modulus", or the earlier
    /// "material.bond_modulus") whose
    /// value in each variant is the abscissa.
    pub x: Option<String>,
    /// Axis label of `x` (with units).
    pub x_label: Option<String>,
    /// Accuracy: the setting every other is compared with (a variant label,
    /// or `N<n>` in a group that varies N); default the group's first.
    pub reference: Option<String>,
}

/// `[[base]]`: another sweep file whose groups this one runs, with a
/// parameter overlay. The overlay sits between the base file's
/// `[defaults.params]` and its groups' and variants' params, so a variant
/// keeps what it varies: `base = "../sensitivity.toml"` with
/// `params = { compression = { wall_speed = 0.02 } }` runs every
/// sensitivity case at 0.02 m/s.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BaseSweep {
    /// The base sweep file, relative to the file that names it.
    pub file: String,
    /// Parameters over the base file's defaults.
    #[serde(default)]
    pub params: toml::Table,
}

/// The whole file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    #[serde(default)]
    pub sweep: SweepHeader,
    /// Other sweep files whose groups come first, in order (see
    /// [`SweepConfig::load`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub base: Vec<BaseSweep>,
    #[serde(default)]
    pub defaults: CaseFields,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub group: Vec<Group>,
}

/// How deep `[[base]]` files may name further bases (a guard against a
/// file that names itself).
const MAX_BASE_DEPTH: usize = 4;

/// A sweep-file entry out of range (the entry's path is built at run time,
/// so it cannot be an [`Error::InvalidParameter`]).
fn bad(what: String, value: impl std::fmt::Display, range: &str) -> Error {
    Error::Other(format!(
        "invalid sweep entry {what} = {value}: must be {range}"
    ))
}

/// Defaults of a case where neither `[defaults]` nor the group says.
pub const DEFAULT_N: usize = 2048;
pub const DEFAULT_PASSES: u64 = 3000;

/// One packing + compression.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// Position in the expanded list (the `--case` index).
    pub index: usize,
    /// Group name.
    pub group: String,
    /// Variant label ("base" without variants).
    pub variant: String,
    pub phi: f64,
    pub tau: f64,
    pub seed: u64,
    pub n: usize,
    pub passes: u64,
    /// "grip" or "touch".
    pub seating: String,
    /// The merged parameter table (defaults, group, variant, seating).
    pub params: toml::Table,
    /// Hash of everything that determines the result (hex).
    pub hash: String,
}

impl Case {
    /// The experiment parameters of the case (validated), one solver thread
    /// unless the parameters ask for more.
    pub fn experiment_params(&self) -> Result<ExperimentParams> {
        let mut t = self.params.clone();
        let solver = t
            .entry("solver")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        if let toml::Value::Table(s) = solver {
            s.entry("threads").or_insert(toml::Value::Integer(1));
        }
        let text = toml::to_string(&t).map_err(|e| Error::Other(e.to_string()))?;
        let p = ExperimentParams::from_toml_str(&text).map_err(|e| {
            Error::Other(format!(
                "case {} ({}): invalid parameters: {e}",
                self.index,
                self.label()
            ))
        })?;
        p.validate()?;
        Ok(p)
    }

    /// A readable label: state point, N, seating, variant, seed.
    pub fn label(&self) -> String {
        case_label(
            self.phi,
            self.tau,
            self.n,
            &self.seating,
            &self.variant,
            self.seed,
        )
    }

    /// The directory name of the case: group, label and hash — not its
    /// position in the file, so that editing the file (a group added
    /// before it) leaves a finished case where it is; a changed case gets
    /// a new hash, so nothing of the old one is mixed in.
    pub fn dir_name(&self) -> String {
        format!(
            "{}-{}-{}",
            file_safe(&self.group),
            file_safe(&self.label()),
            &self.hash[..8]
        )
    }

    /// The directory name earlier versions gave the case
    /// (`cINDEX-LABEL-HASH`), whatever its index was then: the suffix after
    /// `cNNNN`.
    pub fn legacy_dir_suffix(&self) -> String {
        format!("-{}-{}", file_safe(&self.label()), &self.hash[..8])
    }

    /// Key of the packing this case needs (cases sharing it share the file).
    pub fn packing_key(&self) -> String {
        packing_key(self.n, self.phi, self.tau, self.seed, self.passes)
    }
}

/// `name` with every character other than letters, digits, `.`, `-` and
/// `_` replaced by `_` (a file name on any file system).
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || ".-_".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The name of a packing file in a sweep's `packings/` (without `.json`).
pub fn packing_key(n: usize, phi: f64, tau: f64, seed: u64, passes: u64) -> String {
    format!("N{n}-phi{phi}-tau{tau}-s{seed}-p{passes}")
}

/// The readable label of a case ([`Case::label`], `CaseId::label`).
pub fn case_label(phi: f64, tau: f64, n: usize, seating: &str, variant: &str, seed: u64) -> String {
    format!("phi{phi}-tau{tau}-N{n}-{seating}-{variant}-s{seed}")
}

/// Merge `over` into `base`, tables recursively, other values replaced.
pub fn merge_tables(base: &mut toml::Table, over: &toml::Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_tables(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The case fields of `[defaults]` and each `[[group]]` checked by key
/// before serde reads them (a group's fields are flattened into it, so
/// serde's own errors would name only the group): `n` and `seeds` whole
/// numbers or lists of them, `passes` a whole number, `seating` strings,
/// `points` pairs of numbers.
fn check_field_types(table: &toml::Table) -> std::result::Result<(), String> {
    use toml::Value;
    let whole = |v: &Value, min: i64| matches!(v, Value::Integer(i) if *i >= min);
    let one_or_many = |v: &Value, ok: &dyn Fn(&Value) -> bool| match v {
        Value::Array(a) => a.iter().all(ok),
        v => ok(v),
    };
    let check = |place: String, t: &toml::Table| -> std::result::Result<(), String> {
        let fail =
            |key: &str, v: &Value, want: &str| Err(format!("{place}: {key} = {v}: must be {want}"));
        if let Some(v) = t.get("n")
            && !one_or_many(v, &|x| whole(x, 1))
        {
            return fail("n", v, "a whole number of spheres >= 1, or a list of them");
        }
        if let Some(v) = t.get("passes")
            && !whole(v, 0)
        {
            return fail("passes", v, "a whole number of sampler passes >= 0");
        }
        if let Some(v) = t.get("seeds")
            && !one_or_many(v, &|x| whole(x, 0))
        {
            return fail("seeds", v, "a whole number >= 0, or a list of them");
        }
        if let Some(v) = t.get("seating")
            && !one_or_many(v, &|x| x.is_str())
        {
            return fail("seating", v, "\"grip\" or \"touch\", or a list of them");
        }
        if let Some(v) = t.get("points") {
            let number = |x: &Value| x.is_float() || x.is_integer();
            let Value::Array(points) = v else {
                return fail("points", v, "a list of [phi, tau] pairs");
            };
            for (k, p) in points.iter().enumerate() {
                let pair = matches!(p, Value::Array(a) if a.len() == 2 && a.iter().all(number));
                if !pair {
                    return fail(
                        &format!("points[{k}]"),
                        p,
                        "a pair [phi, tau] of two numbers",
                    );
                }
            }
        }
        Ok(())
    };
    if let Some(toml::Value::Table(d)) = table.get("defaults") {
        check("[defaults]".into(), d)?;
    }
    if let Some(toml::Value::Array(groups)) = table.get("group") {
        for (k, g) in groups.iter().enumerate() {
            if let toml::Value::Table(g) = g {
                let name = g.get("name").and_then(|n| n.as_str()).unwrap_or("?");
                check(format!("group '{name}' (group[{k}])"), g)?;
            }
        }
    }
    Ok(())
}

/// FNV-1a of bytes, 64 bit.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The hash of a case's result-determining content: a canonical JSON
/// (keys sorted) of the state point, seed, n, passes and the parameters
/// without `solver.threads`.
fn case_hash(phi: f64, tau: f64, seed: u64, n: usize, passes: u64, params: &toml::Table) -> String {
    let mut p = params.clone();
    if let Some(toml::Value::Table(s)) = p.get_mut("solver") {
        s.remove("threads");
        if s.is_empty() {
            p.remove("solver");
        }
    }
    // serde_json's map is ordered by key: canonical
    let v = serde_json::json!({
        "phi": phi, "tau": tau, "seed": seed, "n": n, "passes": passes,
        "params": serde_json::to_value(&p).unwrap_or(serde_json::Value::Null),
    });
    let text = serde_json::to_string(&v).unwrap_or_default();
    let a = fnv1a(text.as_bytes());
    let b = fnv1a(format!("{a:016x}{text}").as_bytes());
    format!("{a:016x}{b:016x}")
}

impl SweepConfig {
    /// Parse TOML text; unknown keys and values of the wrong type are
    /// refused by name (`group[1].n: ...`), and so are two groups of one
    /// name.
    pub fn from_toml_str(text: &str) -> std::result::Result<Self, String> {
        let table: toml::Table = toml::from_str(text).map_err(|e| e.to_string())?;
        check_field_types(&table)?;
        let cfg: Self =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                let what = e.inner().to_string().replace(
                "data did not match any variant of untagged enum OneOrMany",
                "expected one value or a list of them (n, seeds: whole numbers; seating: strings)",
            );
                format!("{}: {what}", e.path())
            })?;
        if cfg.base.is_empty() {
            let mut names = std::collections::HashSet::new();
            for (k, g) in cfg.group.iter().enumerate() {
                if !names.insert(&g.name) {
                    return Err(format!(
                        "group[{k}].name = {:?}: two groups of one name (the report's sections, \
                         the case directories); give each group its own name",
                        g.name
                    ));
                }
            }
        }
        Ok(cfg)
    }

    /// Read a sweep file, its `[[base]]` files resolved.
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::load(path).map(|(cfg, _)| cfg)
    }

    /// Read a sweep file and resolve its `[[base]]` files: the result has
    /// no bases and no defaults, every group carries its own fields, and
    /// its cases are the base files' cases (same parameters, same hashes
    /// where an overlay is empty) followed by this file's. Also returns the
    /// text to keep in the manifest: the file as written when it names no
    /// base, else the resolved sweep as TOML (self-contained).
    pub fn load(path: &Path) -> Result<(Self, String)> {
        let (cfg, text) = Self::read(path, "")?;
        if cfg.base.is_empty() {
            return Ok((cfg, text));
        }
        let resolved = cfg.resolve(path)?;
        let resolved_text = toml::to_string(&resolved).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: format!("resolving its [[base]] files: {e}"),
        })?;
        Ok((resolved, resolved_text))
    }

    /// A sweep file as written (bases not resolved) and its text; `whose`
    /// says in an error which file named it.
    fn read(path: &Path, whose: &str) -> Result<(Self, String)> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let cfg = Self::from_toml_str(&text).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: format!("invalid sweep file{whose}: {e}"),
        })?;
        Ok((cfg, text))
    }

    /// This file with its bases' groups before its own, every group
    /// flattened (see [`SweepConfig::load`]).
    fn resolve(self, path: &Path) -> Result<Self> {
        let header = self.sweep.clone();
        let groups = self.groups_under(path, 0, &[])?;
        let mut names = std::collections::HashSet::new();
        for g in &groups {
            if !names.insert(g.name.clone()) {
                return Err(bad(
                    format!("{}: group name", path.display()),
                    &g.name,
                    "unique across the file and its [[base]] files (the report's sections)",
                ));
            }
        }
        Ok(Self {
            sweep: header,
            base: Vec::new(),
            defaults: CaseFields::default(),
            group: groups,
        })
    }

    /// The groups of this file's bases, then its own, with the defaults
    /// folded in: fields a group leaves out take this file's defaults, and
    /// its params are defaults < `overlays` (in order: the overlay of the
    /// entry that named this file first, the top file's last) < group
    /// (variants and seating still come after, in `cases`). So an overlay
    /// nearer the top wins, and a variant keeps what it varies.
    fn groups_under(
        self,
        path: &Path,
        depth: usize,
        overlays: &[toml::Table],
    ) -> Result<Vec<Group>> {
        if depth > MAX_BASE_DEPTH {
            return Err(bad(
                format!("{}: [[base]]", path.display()),
                format!("nesting deeper than {MAX_BASE_DEPTH}"),
                "a chain of at most 4 base files (does a file name itself?)",
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut groups = Vec::new();
        for b in &self.base {
            let file = dir.join(&b.file);
            let whose = format!(" (a [[base]] of {})", path.display());
            let (base, _) = Self::read(&file, &whose)?;
            let mut chain = vec![b.params.clone()];
            chain.extend_from_slice(overlays);
            groups.extend(base.groups_under(&file, depth + 1, &chain)?);
        }
        let d = self.defaults;
        groups.extend(self.group.into_iter().map(|mut g| {
            let f = &mut g.fields;
            f.n = f.n.take().or_else(|| d.n.clone());
            f.passes = f.passes.or(d.passes);
            f.seeds = f.seeds.take().or_else(|| d.seeds.clone());
            f.seating = f.seating.take().or_else(|| d.seating.clone());
            let mut params = d.params.clone().unwrap_or_default();
            for o in overlays {
                merge_tables(&mut params, o);
            }
            if let Some(p) = &f.params {
                merge_tables(&mut params, p);
            }
            f.params = (!params.is_empty()).then_some(params);
            g
        }));
        Ok(groups)
    }

    /// All cases, numbered in file order; every case's parameters are
    /// validated (an error names the group and the case).
    pub fn cases(&self) -> Result<Vec<Case>> {
        if !self.base.is_empty() {
            return Err(Error::Other(
                "a sweep with [[base]] files must be read with SweepConfig::load, \
                 which resolves them"
                    .into(),
            ));
        }
        if self.group.is_empty() {
            return Err(Error::invalid(
                "group",
                "none",
                "at least one [[group]] with state points",
            ));
        }
        let mut out = Vec::new();
        for g in &self.group {
            let pick = |a: &Option<OneOrMany<usize>>, b: &Option<OneOrMany<usize>>| {
                a.as_ref().or(b.as_ref()).map(|v| v.to_vec())
            };
            let ns = pick(&g.fields.n, &self.defaults.n).unwrap_or(vec![DEFAULT_N]);
            let seeds = g
                .fields
                .seeds
                .as_ref()
                .or(self.defaults.seeds.as_ref())
                .map(|v| v.to_vec())
                .unwrap_or(vec![1]);
            let seatings = g
                .fields
                .seating
                .as_ref()
                .or(self.defaults.seating.as_ref())
                .map(|v| v.to_vec())
                .unwrap_or(vec!["grip".to_string()]);
            let passes = g
                .fields
                .passes
                .or(self.defaults.passes)
                .unwrap_or(DEFAULT_PASSES);
            let mut points: Vec<(f64, f64)> = g.points.iter().map(|p| (p[0], p[1])).collect();
            if g.phi.is_empty() != g.tau.is_empty() {
                return Err(bad(
                    format!("group '{}': phi/tau", g.name),
                    format!("{} phi, {} tau values", g.phi.len(), g.tau.len()),
                    "both lists or neither (their product is taken)",
                ));
            }
            for &phi in &g.phi {
                for &tau in &g.tau {
                    points.push((phi, tau));
                }
            }
            if points.is_empty() {
                return Err(bad(
                    format!("group '{}'", g.name),
                    "no state points",
                    "`points = [[phi, tau], ...]` or `phi = [...]` with `tau = [...]`",
                ));
            }
            // what the sampler would refuse, refused now, by group and key
            for &(phi, tau) in &points {
                for &n in &ns {
                    let sampler = crate::shs::SamplerConfig {
                        n,
                        phi,
                        tau,
                        passes,
                        ..Default::default()
                    };
                    sampler.validate().map_err(|e| {
                        Error::Other(format!(
                            "invalid sweep entry in group '{}': state point (phi {phi}, tau {tau}) \
                             with n = {n}, passes = {passes}: {e}",
                            g.name
                        ))
                    })?;
                }
            }
            if ns.is_empty() || seeds.is_empty() || seatings.is_empty() {
                return Err(bad(
                    format!("group '{}': n/seeds/seating", g.name),
                    "an empty list",
                    "at least one value each",
                ));
            }
            for s in &seatings {
                if s != "grip" && s != "touch" {
                    return Err(bad(
                        format!("group '{}': seating", g.name),
                        s,
                        "\"grip\" or \"touch\"",
                    ));
                }
            }
            let base_variant = [Variant {
                label: "base".into(),
                params: toml::Table::new(),
            }];
            let variants: &[Variant] = if g.variant.is_empty() {
                &base_variant
            } else {
                &g.variant
            };
            let mut labels = std::collections::HashSet::new();
            for v in variants {
                if !labels.insert(&v.label) {
                    return Err(bad(
                        format!("group '{}': variant label", g.name),
                        &v.label,
                        "unique within the group",
                    ));
                }
            }
            for &(phi, tau) in &points {
                for &n in &ns {
                    for seating in &seatings {
                        for v in variants {
                            for &seed in &seeds {
                                let mut params = self.defaults.params.clone().unwrap_or_default();
                                if let Some(p) = &g.fields.params {
                                    merge_tables(&mut params, p);
                                }
                                merge_tables(&mut params, &v.params);
                                let mut seat = toml::Table::new();
                                let mut comp = toml::Table::new();
                                comp.insert("seating".into(), toml::Value::String(seating.clone()));
                                seat.insert("compression".into(), toml::Value::Table(comp));
                                merge_tables(&mut params, &seat);
                                let hash = case_hash(phi, tau, seed, n, passes, &params);
                                let case = Case {
                                    index: out.len(),
                                    group: g.name.clone(),
                                    variant: v.label.clone(),
                                    phi,
                                    tau,
                                    seed,
                                    n,
                                    passes,
                                    seating: seating.clone(),
                                    params,
                                    hash,
                                };
                                case.experiment_params().map_err(|e| {
                                    Error::Other(format!(
                                        "group '{}', case {} ({}): {e}",
                                        g.name,
                                        case.index,
                                        case.label()
                                    ))
                                })?;
                                out.push(case);
                            }
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
[sweep]
name = "t"
[defaults]
n = 512
seeds = [1, 2]
[defaults.params]
compression.strain_max = 0.2
[[group]]
name = "a"
points = [[0.3, 0.13]]
phi = [0.2, 0.25]
tau = [0.14]
seating = ["grip", "touch"]
[[group]]
name = "b"
points = [[0.3, 0.13]]
n = [256, 1024]
seeds = 5
[[group.variant]]
label = "soft"
params = { material = { bond_modulus = 5e6 } }
[[group.variant]]
label = "stiff"
params = { material = { bond_modulus = 2e7 }, compression = { strain_max = 0.3 } }
"#;

    #[test]
    fn expands_in_file_order_with_merged_params() {
        let c = SweepConfig::from_toml_str(TEXT).unwrap();
        let cases = c.cases().unwrap();
        // a: 3 points x 2 seatings x 2 seeds; b: 2 n x 2 variants x 1 seed
        assert_eq!(cases.len(), 12 + 4);
        assert!(cases.iter().enumerate().all(|(k, c)| c.index == k));
        assert_eq!((cases[0].phi, cases[0].tau, cases[0].seed), (0.3, 0.13, 1));
        assert_eq!(cases[1].seed, 2);
        assert_eq!(cases[2].seating, "touch");
        assert_eq!((cases[4].phi, cases[4].tau), (0.2, 0.14));
        let b0 = &cases[12];
        assert_eq!((b0.n, b0.variant.as_str(), b0.seed), (256, "soft", 5));
        let p = b0.experiment_params().unwrap();
        assert_eq!(p.bond.modulus(), 5e6);
        assert_eq!(p.compression.strain_max, 0.2);
        assert_eq!(p.solver.threads, 1);
        let p = cases[13].experiment_params().unwrap();
        assert_eq!((p.bond.modulus(), p.compression.strain_max), (2e7, 0.3));
        let p = cases[2].experiment_params().unwrap();
        assert_eq!(p.compression.seating, crate::experiment::Seating::Touch);
        // the experiment's solver defaults are kept
        assert_eq!(
            p.solver.dt_factor,
            ExperimentParams::default().solver.dt_factor
        );
    }

    #[test]
    fn hash_changes_only_with_the_case() {
        let a = SweepConfig::from_toml_str(TEXT).unwrap().cases().unwrap();
        let changed = TEXT.replace("bond_modulus = 2e7", "bond_modulus = 3e7");
        let b = SweepConfig::from_toml_str(&changed)
            .unwrap()
            .cases()
            .unwrap();
        let differ: Vec<usize> = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| x.hash != y.hash)
            .map(|(x, _)| x.index)
            .collect();
        assert_eq!(differ, vec![13, 15], "only the 'stiff' cases changed");
        // threads do not change a bit, so not the hash either
        let threads = TEXT.replace(
            "compression.strain_max = 0.2",
            "compression.strain_max = 0.2\nsolver.threads = 2",
        );
        let c = SweepConfig::from_toml_str(&threads)
            .unwrap()
            .cases()
            .unwrap();
        assert!(a.iter().zip(&c).all(|(x, y)| x.hash == y.hash));
        // distinct cases, distinct hashes and directories
        let mut dirs: Vec<String> = a.iter().map(|c| c.dir_name()).collect();
        dirs.sort();
        dirs.dedup();
        assert_eq!(dirs.len(), a.len());
    }

    #[test]
    fn bad_files_are_refused_by_name() {
        let e = SweepConfig::from_toml_str("[[group]]\nname = \"x\"\npoint = [[0.3, 0.1]]\n")
            .unwrap_err();
        assert!(e.contains("point"), "{e}");
        let c = SweepConfig::from_toml_str("[[group]]\nname = \"x\"\n").unwrap();
        assert!(
            c.cases()
                .unwrap_err()
                .to_string()
                .contains("no state points")
        );
        let c = SweepConfig::from_toml_str(
            "[[group]]\nname = \"x\"\npoints = [[0.3, 0.13]]\nseating = \"tight\"\n",
        )
        .unwrap();
        assert!(c.cases().unwrap_err().to_string().contains("seating"));
        let c = SweepConfig::from_toml_str(
            "[[group]]\nname = \"x\"\npoints = [[0.3, 0.13]]\n[group.params]\nmaterial.friction = -1.0\n",
        )
        .unwrap();
        let e = c.cases().unwrap_err().to_string();
        assert!(e.contains("friction") && e.contains("case 0"), "{e}");
        assert!(SweepConfig::from_toml_str("").unwrap().cases().is_err());
    }

    /// A file with bases: the bases' cases first with their own defaults
    /// and the overlay between those and the groups' params; the resolved
    /// manifest text parses back to the same cases; an empty overlay keeps
    /// the base's hashes.
    #[test]
    fn a_base_file_runs_its_groups_under_the_overlay() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        std::fs::write(dir.path().join("base.toml"), TEXT).unwrap();
        let top = r#"
[sweep]
name = "fast"
[[base]]
file = "../base.toml"
params = { compression = { wall_speed = 0.02, strain_max = 0.4 }, material = { bond_modulus = 1e6 } }
[defaults]
seeds = 7
[[group]]
name = "own"
points = [[0.25, 0.11]]
"#;
        let path = dir.path().join("sub/fast.toml");
        std::fs::write(&path, top).unwrap();
        let (cfg, text) = SweepConfig::load(&path).unwrap();
        let cases = cfg.cases().unwrap();
        let plain = SweepConfig::from_toml_str(TEXT).unwrap().cases().unwrap();
        assert_eq!(cases.len(), plain.len() + 1);
        for (c, p) in cases.iter().zip(&plain) {
            assert_eq!(
                (c.group.as_str(), c.n, c.seed),
                (p.group.as_str(), p.n, p.seed)
            );
            let e = c.experiment_params().unwrap();
            assert_eq!(e.compression.wall_speed, 0.02);
            // a variant keeps what it varies; the base's defaults yield
            let expect_e = match c.variant.as_str() {
                "soft" => 5e6,
                "stiff" => 2e7,
                _ => 1e6,
            };
            assert_eq!(e.bond.modulus(), expect_e, "{}", c.label());
            let strain = if c.variant == "stiff" { 0.3 } else { 0.4 };
            assert_eq!(e.compression.strain_max, strain, "{}", c.label());
        }
        let own = cases.last().unwrap();
        assert_eq!((own.group.as_str(), own.seed, own.n), ("own", 7, DEFAULT_N));
        // the manifest's text stands alone
        let again = SweepConfig::from_toml_str(&text).unwrap().cases().unwrap();
        assert_eq!(again, cases);
        // an empty overlay: the base's own cases, hash for hash
        let same = dir.path().join("same.toml");
        std::fs::write(&same, "[[base]]\nfile = \"base.toml\"\n").unwrap();
        let (cfg, _) = SweepConfig::load(&same).unwrap();
        let hashes: Vec<_> = cfg.cases().unwrap().into_iter().map(|c| c.hash).collect();
        let expect: Vec<_> = plain.into_iter().map(|c| c.hash).collect();
        assert_eq!(hashes, expect);
    }

    #[test]
    fn bad_base_files_are_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.toml");
        std::fs::write(&path, "[[base]]\nfile = \"missing.toml\"\n").unwrap();
        let e = SweepConfig::load(&path).unwrap_err().to_string();
        assert!(e.contains("missing.toml"), "{e}");
        // a file that names itself
        std::fs::write(&path, "[[base]]\nfile = \"a.toml\"\n").unwrap();
        let e = SweepConfig::load(&path).unwrap_err().to_string();
        assert!(e.contains("nesting"), "{e}");
        // the same group twice
        std::fs::write(dir.path().join("b.toml"), TEXT).unwrap();
        std::fs::write(
            &path,
            "[[base]]\nfile = \"b.toml\"\n[[base]]\nfile = \"b.toml\"\n",
        )
        .unwrap();
        let e = SweepConfig::load(&path).unwrap_err().to_string();
        assert!(e.contains("group name = a"), "{e}");
        // an unresolved file's cases are refused, not silently short
        let c = SweepConfig::from_toml_str("[[base]]\nfile = \"b.toml\"\n").unwrap();
        assert!(
            c.cases()
                .unwrap_err()
                .to_string()
                .contains("SweepConfig::load")
        );
    }
}
