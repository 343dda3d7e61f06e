//! The platen speed that varies (issue 12): the two-speed protocol
//! (`compression.consolidation`) and a ramped start
//! (`compression.start_ramp_strain`). Two-speed: the
//! platen runs at the wall speed until sigma_c is established, then speeds
//! up for the consolidation. Up to the switch the run is the one-speed run
//! bit for bit (so E and sigma_c are its readings); after it the platen
//! and its gripped spheres move at the ramped speed, rows keep their strain
//! spacing, the run ends at strain_max, and a checkpoint taken after the
//! switch resumes to the same curve.

use crate::common;
use shsdem::analysis::readings::{ReadingOptions, readings};
use shsdem::dem::System;
use shsdem::dem::laws::{LinearContact, ParallelBond};
use shsdem::experiment::compression::{LoopState, Observer, Resume};
use shsdem::experiment::setup::Member;
use shsdem::experiment::{
    CompressionRun, Consolidation, CurveColumns, CurveRow, ExperimentParams, RunStatus, Silent,
    Until, analyse, compress, compress_from, prepare,
};
use shsdem::shs::Packing;
use std::sync::atomic::AtomicBool;

const V1: f64 = 0.02;
const V2: f64 = 0.2;
const RAMP: f64 = 0.02;

fn packing() -> Packing {
    common::sampled_packing(256, 0.3, 0.13, 3, 600)
}

fn params(until: Until, consolidation: Option<Consolidation>) -> ExperimentParams {
    let mut pr = ExperimentParams::default();
    pr.compression.wall_speed = V1;
    pr.compression.strain_max = 0.3;
    pr.compression.output_strain_interval = 5e-4;
    pr.compression.bond_stress_strains = vec![];
    pr.compression.until = until;
    pr.compression.consolidation = consolidation;
    pr.validate().unwrap();
    pr
}

fn two_speed() -> Consolidation {
    Consolidation {
        speed: V2,
        ramp_strain: RAMP,
    }
}

fn run(
    p: &Packing,
    pr: &ExperimentParams,
) -> (
    CompressionRun,
    System<LinearContact, ParallelBond>,
    Vec<Member>,
) {
    let mut spec = prepare(p, pr).unwrap();
    let run = compress(&mut spec, pr, &AtomicBool::new(false), &mut Silent);
    assert_eq!(run.status, RunStatus::Completed);
    (run, spec.sim, spec.member)
}

/// Platen speed between two rows, m/s (H0 = 1 m: the box of a sampled packing).
fn speed(a: &CurveRow, b: &CurveRow) -> f64 {
    (b.strain - a.strain) / (b.time - a.time)
}

#[test]
fn speeds_up_after_sigma_c_with_the_one_speed_readings() {
    let p = packing();
    let (one, _, _) = run(&p, &params(Until::StrainMax, None));
    let (stop, _, _) = run(&p, &params(Until::Failure, None));
    let (two, sim, member) = run(&p, &params(Until::StrainMax, Some(two_speed())));

    // the switch is the row where a run until failure stops
    let switch = two.consolidation_from.expect("the run sped up");
    let k = stop.rows.len() - 1;
    assert_eq!(switch, stop.rows[k].strain);
    assert!(
        switch < 0.2,
        "sigma_c established at {switch}: the test needs room after it"
    );
    assert_eq!(one.consolidation_from, None);

    // up to the switch, the one-speed run's rows bit for bit
    for (a, b) in two.rows[..=k].iter().zip(&one.rows) {
        assert_eq!(a, b);
    }
    // so E, sigma_c and the first failure are its readings
    let pr1 = params(Until::StrainMax, None);
    let pr2 = params(Until::StrainMax, Some(two_speed()));
    let info = prepare(&p, &pr1).unwrap().info;
    let (a1, a2) = (analyse(&one, &info, &pr1), analyse(&two, &info, &pr2));
    assert_eq!(
        a1.modulus.as_ref().unwrap().modulus,
        a2.modulus.as_ref().unwrap().modulus
    );
    assert_eq!(a1.strength, a2.strength);
    let read = |r: &CompressionRun| {
        let c = CurveColumns::of(&r.rows);
        readings(
            &c.strain,
            &c.stress,
            &c.phi,
            &c.broken,
            info.phi0,
            &ReadingOptions::default(),
        )
    };
    let (r1, r2) = (read(&one), read(&two));
    assert_eq!(r1.e_tangent, r2.e_tangent);
    assert_eq!(r1.first_failure, r2.first_failure);
    assert_eq!(r1.sigma_c_sustained, r2.sigma_c_sustained);
    // and the consolidation is measured
    assert!(a2.consolidation.is_some(), "no lambda fit after the switch");

    // after it: the speed rises over the ramp, never above V2, then stays V2
    let after = &two.rows[k..];
    let mut last = V1;
    for w in after.windows(2) {
        let v = speed(&w[0], &w[1]);
        assert!(
            v >= last * (1.0 - 1e-9) && v <= V2 * (1.0 + 1e-9),
            "speed {v} after {last}"
        );
        if w[0].strain >= switch + RAMP {
            assert!((v / V2 - 1.0).abs() < 1e-9, "speed {v} past the ramp");
        }
        last = v;
    }
    // rows keep their strain spacing (each interval is rounded to whole
    // steps; the last one ends at strain_max)
    let dt = two.dt;
    let inner = &after[..after.len() - 1];
    for w in inner.windows(2) {
        let gap = w[1].strain - w[0].strain;
        let step = speed(&w[0], &w[1]) * dt;
        assert!((gap - 5e-4).abs() <= 0.5 * step + 1e-12, "rows {gap} apart");
    }
    // the run ends at strain_max, within one step's travel
    let end = two.rows.last().unwrap().strain;
    assert!(end >= 0.3 - 1e-12 && end <= 0.3 + V2 * dt, "ended at {end}");
    // the gripped top spheres moved with the wall
    let top: Vec<usize> = (0..member.len())
        .filter(|&i| member[i] == Member::Top)
        .collect();
    assert!(!top.is_empty());
    for i in top {
        assert_eq!(sim.state().velocity[i].z, -V2, "gripped sphere {i}");
    }

    // the steps: the switch's, the ramp at no less than V1 and the rest at V2
    let at_switch = stop.steps;
    let ramp_steps = RAMP / (V1 * dt);
    let rest_steps = (0.3 - switch - RAMP) / (V2 * dt);
    let most = at_switch as f64 + ramp_steps + rest_steps + after.len() as f64;
    assert!(
        (two.steps as f64) <= most && two.steps as f64 >= at_switch as f64 + rest_steps,
        "{} steps (switch at {at_switch}, at most {most})",
        two.steps
    );
    assert!(
        (two.steps as f64) < 0.7 * one.steps as f64,
        "{} against {}",
        two.steps,
        one.steps
    );
}

/// Saves the loop's and the system's state once, at the first row past
/// `at` (strain).
struct SaveAfter {
    at: f64,
    saved: Option<(String, String)>,
}

impl Observer for SaveAfter {
    fn row(&mut self, _: &[CurveRow], _: &System<LinearContact, ParallelBond>) {}
    fn checkpoint_due(&mut self, row: &CurveRow) -> bool {
        self.saved.is_none() && row.strain > self.at
    }
    fn checkpoint(&mut self, state: &LoopState, sim: &System<LinearContact, ParallelBond>) {
        self.saved = Some((
            serde_json::to_string(state).unwrap(),
            serde_json::to_string(&sim.save_state()).unwrap(),
        ));
    }
}

#[test]
fn a_checkpoint_in_the_ramp_resumes_to_the_same_curve() {
    let p = packing();
    let pr = params(Until::StrainMax, Some(two_speed()));
    let (straight, _, _) = run(&p, &pr);
    let switch = straight.consolidation_from.unwrap();
    let mut spec = prepare(&p, &pr).unwrap();
    let mut saver = SaveAfter {
        at: switch + 0.5 * RAMP,
        saved: None,
    };
    let first = compress(&mut spec, &pr, &AtomicBool::new(false), &mut saver);
    assert_eq!(first.rows, straight.rows);
    let (state, system) = saver.saved.expect("a checkpoint inside the ramp");
    let state: LoopState = serde_json::from_str(&state).unwrap();
    assert_eq!(state.loading.consolidation_from, Some(switch));
    let mut fresh = prepare(&p, &pr).unwrap();
    let resumed = compress_from(
        &mut fresh,
        &pr,
        &AtomicBool::new(false),
        &mut Silent,
        Resume {
            state,
            system: serde_json::from_str(&system).unwrap(),
        },
    )
    .unwrap();
    assert_eq!(resumed.rows, straight.rows);
    assert_eq!(resumed.steps, straight.steps);
}

#[test]
fn refused_where_it_cannot_apply_by_name() {
    // with the end at failure there is no consolidation to speed up
    let mut pr = params(Until::StrainMax, Some(two_speed()));
    pr.compression.until = Until::Failure;
    let e = pr.validate().unwrap_err().to_string();
    assert!(
        e.contains("consolidation") && e.contains("strain_max"),
        "{e}"
    );
    // slower than the wall speed
    let mut pr = params(Until::StrainMax, Some(two_speed()));
    pr.compression.consolidation.as_mut().unwrap().speed = 0.5 * V1;
    let e = pr.validate().unwrap_err().to_string();
    assert!(e.contains("consolidation.speed"), "{e}");
    // a ramp as long as the run
    let mut pr = params(Until::StrainMax, Some(two_speed()));
    pr.compression.consolidation.as_mut().unwrap().ramp_strain = 0.3;
    let e = pr.validate().unwrap_err().to_string();
    assert!(e.contains("consolidation.ramp_strain"), "{e}");
    // the peers run one speed: refused before anything is written
    let pr = params(Until::StrainMax, Some(two_speed()));
    let e = shsdem::peers::validate::peer_params(pr, shsdem::peers::Peer::Lammps, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("consolidation"), "{e}");
}

#[test]
fn the_parameter_file_takes_it_with_a_default_ramp() {
    let p = ExperimentParams::from_toml_str(
        "[compression]\nwall_speed = 0.02\nstrain_max = 0.5\nconsolidation = { speed = 0.2 }\n",
    )
    .unwrap();
    assert_eq!(
        p.compression.consolidation,
        Some(Consolidation {
            speed: 0.2,
            ramp_strain: shsdem::experiment::CONSOLIDATION_RAMP_STRAIN
        })
    );
    // a one-speed protocol writes no consolidation key: its records and
    // case keys are those written before the option existed
    let text = serde_json::to_string(&ExperimentParams::default()).unwrap();
    assert!(!text.contains("consolidation"), "{text}");
    assert!(!text.contains("start_ramp_strain"), "{text}");
}

#[test]
fn a_ramped_start_accelerates_from_rest_to_the_wall_speed() {
    let p = packing();
    let ramp = 0.01;
    let mut pr = params(Until::StrainMax, None);
    pr.compression.strain_max = 0.05;
    pr.compression.start_ramp_strain = Some(ramp);
    pr.validate().unwrap();
    let (run, _, _) = run(&p, &pr);
    let interval = pr.compression.output_strain_interval;
    // each row at the constant-acceleration ramp's speed of its middle,
    // then the wall speed
    for w in run.rows.windows(2).take(run.rows.len() - 2) {
        let v = speed(&w[0], &w[1]);
        let want = shsdem::experiment::params::start_ramp_speed(V1, ramp, interval, w[0].strain);
        assert!(
            (v / want - 1.0).abs() < 1e-9,
            "row at {}: {v} against {want}",
            w[0].strain
        );
        if w[0].strain >= ramp {
            assert!((v / V1 - 1.0).abs() < 1e-9, "{v} after the ramp");
        }
    }
    assert!(
        speed(&run.rows[0], &run.rows[1]) < 0.2 * V1,
        "the first row is not slow"
    );
    // the ramp's time: the staircase of row speeds (each interval is
    // rounded to whole steps), within 8 % of a constant acceleration's
    // (twice the time at full speed; the staircase at the middle of each
    // row is quicker in the first rows, where the speed is ~ sqrt(strain))
    let t_ramp = run
        .rows
        .iter()
        .find(|r| r.strain >= ramp - 1e-12)
        .map(|r| r.time)
        .unwrap();
    let rows_in_ramp = (ramp / interval).round() as usize;
    let staircase: f64 = (0..rows_in_ramp)
        .map(|k| {
            interval
                / shsdem::experiment::params::start_ramp_speed(
                    V1,
                    ramp,
                    interval,
                    k as f64 * interval,
                )
        })
        .sum();
    assert!(
        (t_ramp / staircase - 1.0).abs() < 0.01,
        "ramp took {t_ramp} s against the staircase's {staircase} s"
    );
    let constant = 2.0 * ramp / V1; // H0 = 1 m
    assert!(
        (t_ramp / constant - 1.0).abs() < 0.08,
        "ramp took {t_ramp} s against {constant} s"
    );
    let end = run.rows.last().unwrap().strain;
    assert!(
        end >= 0.05 - 1e-12 && end <= 0.05 + V1 * run.dt,
        "ended at {end}"
    );
    // refused out of range, and by the peers
    for bad in [0.0, 0.05, -0.01] {
        let mut q = pr.clone();
        q.compression.start_ramp_strain = Some(bad);
        let e = q.validate().unwrap_err().to_string();
        assert!(e.contains("start_ramp_strain"), "{bad}: {e}");
    }
    let e = shsdem::peers::validate::peer_params(pr, shsdem::peers::Peer::Lammps, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("start_ramp_strain"), "{e}");
}
