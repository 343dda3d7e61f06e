//! The experiment pipeline as a library call (`experiment::run`): the files
//! and the outcome agree, progress reports arrive, a stop request ends the
//! run with every file written, and cases run from worker threads give the
//! same bits as one after the other (what a sweep runner does).

use crate::common;
use shsdem::experiment::{
    self, BondLawKind, CurveRow, ExperimentParams, Outcome, Progress, RunOptions, RunStatus,
    Schedule, SpecimenInfo,
};
use shsdem::shs::Packing;
use std::path::Path;
use std::sync::atomic::AtomicBool;

fn packing(seed: u64) -> Packing {
    common::sampled_packing(128, 0.3, 0.13, seed, 100)
}

/// A short run: to strain 0.02 at 0.02 m/s, rows every 1e-3.
fn params(law: BondLawKind) -> ExperimentParams {
    let mut p = ExperimentParams::default();
    p.compression.wall_speed = 0.02;
    p.compression.strain_max = 0.02;
    p.compression.output_strain_interval = 1e-3;
    p.compression.bond_stress_strains = vec![0.01];
    p.solver.threads = 1;
    p.bond = p.bond.with_law(law);
    p
}

fn run(p: &Packing, params: &ExperimentParams, dir: &Path) -> Outcome {
    experiment::run(p, "test", params, dir, RunOptions::default()).unwrap()
}

#[derive(Default)]
struct Count {
    started: Option<(usize, BondLawKind, u64)>,
    rows: Vec<u64>,
    finished: Option<RunStatus>,
}

impl Progress for Count {
    fn started(&mut self, info: &SpecimenInfo, law: BondLawKind, schedule: &Schedule) {
        self.started = Some((info.n, law, schedule.steps_total));
    }
    fn row(&mut self, row: &CurveRow) {
        self.rows.push(row.step);
    }
    fn finished(&mut self, status: &RunStatus) {
        self.finished = Some(status.clone());
    }
}

#[test]
fn run_writes_the_outputs_it_returns_and_reports_progress() {
    let dir = tempfile::tempdir().unwrap();
    let p = packing(2);
    let params = params(BondLawKind::Bpm);
    let mut count = Count::default();
    let out = experiment::run(
        &p,
        "test",
        &params,
        dir.path(),
        RunOptions {
            progress: Some(&mut count),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(out.status(), &RunStatus::Completed);
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    // every file listed exists, summary.json last, and the summary names them
    for f in &out.files {
        assert!(f.is_file(), "{}", f.display());
    }
    assert!(out.files.last().unwrap().ends_with("summary.json"));
    for name in [
        "curve.csv",
        "events.csv",
        "bond_stress_0.010.csv",
        "stress_strain.png",
    ] {
        assert!(out.summary.files.iter().any(|f| f == name), "{name}");
    }
    let on_disk: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(on_disk["steps"].as_u64().unwrap(), out.run.steps);
    assert_eq!(on_disk["params"]["bond"]["law"], "bpm");
    assert_eq!(on_disk["E"].as_f64(), out.summary.e);
    // progress: the start with the schedule, one report per row after the
    // first, the end
    let (n, law, steps_total) = count.started.expect("started");
    assert_eq!((n, law), (128, BondLawKind::Bpm));
    assert_eq!(steps_total, out.run.steps);
    let steps: Vec<u64> = out.run.rows[1..].iter().map(|r| r.step).collect();
    assert_eq!(count.rows, steps);
    assert_eq!(count.finished, Some(RunStatus::Completed));
    let curve = std::fs::read_to_string(dir.path().join("curve.csv")).unwrap();
    assert_eq!(curve.lines().count(), out.run.rows.len() + 1);
}

#[test]
fn a_stop_request_ends_the_run_with_every_file_written() {
    let dir = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(true);
    let out = experiment::run(
        &packing(2),
        "test",
        &params(BondLawKind::Pfc),
        dir.path(),
        RunOptions {
            stop: Some(&stop),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(matches!(out.status(), RunStatus::Interrupted { .. }));
    assert_eq!(out.run.steps, 0);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["status"], "interrupted");
    assert!(dir.path().join("curve.csv").is_file());
}

#[test]
fn bad_parameters_fail_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let mut params = params(BondLawKind::Pfc);
    params.compression.wall_speed = -1.0;
    let e = experiment::run(&packing(2), "test", &params, &out, RunOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("wall_speed"), "{e}");
    assert!(!out.exists());
}

/// Each case on its own worker thread, as a sweep runs them: the results
/// are those of the same cases run one after the other, bit for bit.
#[test]
fn cases_on_worker_threads_match_the_sequential_runs() {
    fn assert_send<T: Send>() {}
    assert_send::<Outcome>();
    assert_send::<RunOptions<'static>>();
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (packing(3), params(BondLawKind::Pfc)),
        (packing(4), params(BondLawKind::Central)),
    ];
    let sequential: Vec<Outcome> = cases
        .iter()
        .enumerate()
        .map(|(k, (p, pr))| run(p, pr, &dir.path().join(format!("seq{k}"))))
        .collect();
    let threaded: Vec<Outcome> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .iter()
            .enumerate()
            .map(|(k, (p, pr))| {
                let d = dir.path().join(format!("thr{k}"));
                s.spawn(move || run(p, pr, &d))
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (a, b) in sequential.iter().zip(&threaded) {
        let bits = |o: &Outcome| -> Vec<u64> {
            o.run
                .rows
                .iter()
                .flat_map(|r| [r.stress.to_bits(), r.strain.to_bits(), r.phi.to_bits()])
                .collect()
        };
        assert!(a.run.rows.len() > 10);
        assert_eq!(bits(a), bits(b));
        assert_eq!(a.summary.e.map(f64::to_bits), b.summary.e.map(f64::to_bits));
    }
    // the two cases differ (the comparison is not trivially true)
    assert_ne!(
        sequential[0].run.rows.last().unwrap().stress,
        sequential[1].run.rows.last().unwrap().stress
    );
}
