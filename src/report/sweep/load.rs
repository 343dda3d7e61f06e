//! Reading a sweep directory: the manifest, the sweep file it carries, and
//! the record of every case it lists (complete, failed or missing).
//!
//! Only the cases of `sweep.json` are read: a changed sweep leaves old case
//! directories behind, and they are not part of it. A case whose record is
//! absent, unreadable or of another hash is missing or failed, never an
//! error of the report.

use crate::error::{Error, Result};
use crate::experiment::ExperimentParams;
use crate::sweep::config::{GroupReport, ReportKind};
use crate::sweep::record::CaseId;
use crate::sweep::{CaseRecord, Measured, SweepConfig};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// `sweep.json` as read back.
#[derive(Debug, Clone, Deserialize)]
pub struct ManifestIn {
    #[serde(default)]
    pub program: String,
    #[serde(default)]
    pub config_path: String,
    #[serde(default)]
    pub config_text: String,
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub cases: Vec<ManifestCaseIn>,
}

/// One case of the manifest.
#[derive(Debug, Clone, Deserialize)]
pub struct ManifestCaseIn {
    pub index: usize,
    pub dir: String,
    pub hash: String,
    #[serde(default)]
    pub label: String,
    #[serde(default)]
    pub group: String,
}

/// Where a case stands.
#[derive(Debug, Clone)]
pub enum CaseStatus {
    /// Record with measurements.
    Complete(Box<Measured>),
    /// Recorded failure (or an unreadable record), with the reason.
    Failed(String),
    /// Not run yet (or run with other inputs), with the reason.
    Missing(String),
}

/// One case of the sweep.
#[derive(Debug, Clone)]
pub struct CaseEntry {
    /// Its definition (from the record, else from the sweep file).
    pub id: CaseId,
    /// Its directory (absolute or relative to the working directory).
    pub dir: PathBuf,
    pub status: CaseStatus,
    /// The experiment parameters of the case, when the sweep file (or its
    /// case.json) gives them.
    pub params: Option<ExperimentParams>,
    /// The program that made its record (None without a readable one).
    pub program: Option<String>,
}

impl CaseEntry {
    /// The measurements of a complete case.
    pub fn measured(&self) -> Option<&Measured> {
        match &self.status {
            CaseStatus::Complete(m) => Some(m),
            _ => None,
        }
    }

    /// A parameter by dotted path ("bond.modulus", or the earlier
    /// "material.bond_modulus"), from the case's full parameter set
    /// (defaults included).
    pub fn param(&self, path: &str) -> Option<f64> {
        self.params.as_ref()?.number_at(path)
    }
}

/// A group of the sweep file and its role in the report.
#[derive(Debug, Clone)]
pub struct GroupInfo {
    pub name: String,
    pub report: GroupReport,
}

/// Everything the report reads.
#[derive(Debug, Clone)]
pub struct SweepData {
    pub root: PathBuf,
    pub manifest: ManifestIn,
    /// Groups in file order (from the sweep file; groups named only by
    /// cases are appended as scaling groups).
    pub groups: Vec<GroupInfo>,
    /// Why the sweep file could not be used, if it could not.
    pub config_problem: Option<String>,
    /// Cases in manifest order.
    pub cases: Vec<CaseEntry>,
}

impl SweepData {
    /// Counts: (complete, failed, missing).
    pub fn counts(&self) -> (usize, usize, usize) {
        let mut c = (0, 0, 0);
        for e in &self.cases {
            match e.status {
                CaseStatus::Complete(_) => c.0 += 1,
                CaseStatus::Failed(_) => c.1 += 1,
                CaseStatus::Missing(_) => c.2 += 1,
            }
        }
        c
    }

    /// The report role of a group (scaling when the file does not say).
    pub fn kind(&self, group: &str) -> ReportKind {
        self.group(group).map(|g| g.report.kind).unwrap_or_default()
    }

    pub fn group(&self, name: &str) -> Option<&GroupInfo> {
        self.groups.iter().find(|g| g.name == name)
    }

    /// The cases of one group, in manifest order.
    pub fn cases_of<'a>(&'a self, group: &'a str) -> impl Iterator<Item = &'a CaseEntry> + 'a {
        self.cases.iter().filter(move |c| c.id.group == group)
    }
}

/// Groups and their report tables from the raw TOML, for a file the
/// current `SweepConfig` refuses (written by another version).
fn groups_from_raw(text: &str) -> Vec<GroupInfo> {
    let Ok(t) = text.parse::<toml::Table>() else {
        return Vec::new();
    };
    let Some(toml::Value::Array(groups)) = t.get("group") else {
        return Vec::new();
    };
    groups
        .iter()
        .filter_map(|g| {
            let name = g.get("name")?.as_str()?.to_string();
            let report = g
                .get("report")
                .and_then(|r| r.clone().try_into::<GroupReport>().ok())
                .unwrap_or_default();
            Some(GroupInfo { name, report })
        })
        .collect()
}

/// The `params` table of a case.json, as full experiment parameters.
fn params_from_case_json(dir: &Path) -> Option<ExperimentParams> {
    let text = std::fs::read_to_string(dir.join("case.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let table: toml::Table = serde_json::from_value(v.get("params")?.clone()).ok()?;
    ExperimentParams::from_toml_str(&toml::to_string(&table).ok()?).ok()
}

/// A record from before the run's verdicts were kept in it: take them
/// from the case's summary.json (its `analysis.quasi_static`, and those of
/// its notes that are validity warnings); a record without a readable
/// summary keeps `None`.
fn with_verdicts(mut m: Measured, dir: &Path) -> Measured {
    if m.warnings.is_some() {
        return m;
    }
    let summary = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    if let Some(a) = summary.as_ref().and_then(|v| v.get("analysis")) {
        m.quasi_static = a.get("quasi_static").and_then(|q| q.as_bool());
        m.warnings = a.get("notes").and_then(|n| n.as_array()).map(|notes| {
            notes
                .iter()
                .filter_map(|n| n.as_str())
                .filter(|n| crate::experiment::summary::is_validity_warning(n))
                .map(str::to_string)
                .collect()
        });
    }
    m
}

/// Read `root/sweep.json` and the cases it lists.
pub fn load(root: &Path) -> Result<SweepData> {
    let mpath = root.join("sweep.json");
    let text = std::fs::read_to_string(&mpath).map_err(|e| Error::io(&mpath, e))?;
    let manifest: ManifestIn = serde_json::from_str(&text).map_err(|e| Error::Format {
        path: mpath.clone(),
        reason: format!("not a sweep manifest: {e}"),
    })?;
    let (config, config_problem) = match SweepConfig::from_toml_str(&manifest.config_text) {
        Ok(c) => (Some(c), None),
        Err(e) => (
            None,
            Some(format!("the sweep file in sweep.json does not parse: {e}")),
        ),
    };
    let mut groups: Vec<GroupInfo> = match &config {
        Some(c) => c
            .group
            .iter()
            .map(|g| GroupInfo {
                name: g.name.clone(),
                report: g.report.clone(),
            })
            .collect(),
        None => groups_from_raw(&manifest.config_text),
    };
    // the file's expansion gives every case's definition and parameters
    let (planned, expand_problem) = match config.as_ref().map(|c| c.cases()) {
        Some(Ok(v)) => (v, None),
        Some(Err(e)) => (
            Vec::new(),
            Some(format!("the sweep file does not expand: {e}")),
        ),
        None => (Vec::new(), None),
    };
    let config_problem = config_problem.or(expand_problem);
    // by index and hash: twins (same hash, other group) must keep their own
    // group and variant
    let planned: HashMap<(usize, &str), &crate::sweep::Case> = planned
        .iter()
        .map(|c| ((c.index, c.hash.as_str()), c))
        .collect();

    let mut cases = Vec::with_capacity(manifest.cases.len());
    for mc in &manifest.cases {
        let dir = root.join("cases").join(&mc.dir);
        let plan = planned.get(&(mc.index, mc.hash.as_str())).copied();
        let record = std::fs::read_to_string(dir.join("record.json"));
        let mut program = None;
        let (status, from_record) = match record {
            Err(_) if dir.exists() => (CaseStatus::Missing("no record.json".into()), None),
            Err(_) => (CaseStatus::Missing("not run".into()), None),
            Ok(t) => match serde_json::from_str::<CaseRecord>(&t) {
                Err(e) => (
                    CaseStatus::Failed(format!("record.json unreadable: {e}")),
                    None,
                ),
                Ok(r) if r.case.hash != mc.hash => (
                    CaseStatus::Missing("record of other inputs (hash differs)".into()),
                    None,
                ),
                Ok(r) => {
                    program = Some(r.program);
                    match (r.error, r.measured) {
                        (Some(e), _) => (CaseStatus::Failed(e), Some(r.case)),
                        (None, Some(m)) => (
                            CaseStatus::Complete(Box::new(with_verdicts(m, &dir))),
                            Some(r.case),
                        ),
                        (None, None) => (
                            CaseStatus::Failed("record without measurements".into()),
                            Some(r.case),
                        ),
                    }
                }
            },
        };
        let id = from_record
            .or_else(|| plan.map(CaseId::from))
            .unwrap_or_else(|| CaseId {
                index: mc.index,
                group: mc.group.clone(),
                variant: String::new(),
                phi: f64::NAN,
                tau: f64::NAN,
                seed: 0,
                n: 0,
                passes: 0,
                seating: String::new(),
                hash: mc.hash.clone(),
                dir: mc.dir.clone(),
            });
        let params = plan
            .and_then(|c| c.experiment_params().ok())
            .or_else(|| params_from_case_json(&dir));
        cases.push(CaseEntry {
            id,
            dir,
            status,
            params,
            program,
        });
    }
    for c in &cases {
        if !groups.iter().any(|g| g.name == c.id.group) {
            groups.push(GroupInfo {
                name: c.id.group.clone(),
                report: GroupReport::default(),
            });
        }
    }
    Ok(SweepData {
        root: root.to_path_buf(),
        manifest,
        groups,
        config_problem,
        cases,
    })
}
