//! The run loop every loading shares: stepping in row intervals, the stop
//! flag, failure events, curve rows, bond-stress snapshots, dump frames,
//! checkpoints and the until-rule. What a loading does to the boundary and
//! what its rows measure is a [`Loading`]; the driver never names one.
//!
//! A row interval is a run of steps the loading plans from the state
//! reached ([`Loading::next_interval`]): it sets the boundary's velocities
//! for it (a platen's speed) and says where the interval and the run end.
//! The driver steps it in pieces of [`STOP_CHECK_STEPS`] (so a stop
//! request ends the run promptly), gives each failure event the strain of
//! its step by interpolating the loading's gauge linearly across the
//! interval, measures a row at the interval's end and hands it to the
//! observer. The state a resumed run needs ([`LoopState`]) holds the rows,
//! events and snapshots so far with the loading's own state.

use super::params::{AnalysisParams, BondParams, Until};
use super::probes::{BondStressRow, FailureCount, bond_stresses, travel_at};
use super::setup::Member;
use crate::analysis::compressive_strength_at_failure;
use crate::dem::laws::{BondLaw, ContactLaw, FailureMode};
use crate::dem::laws::{LinearContact, ParallelBond};
use crate::dem::{FailureEvent, System};
use crate::error::Error;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// One row of a loading's curve, as the driver reads it.
pub trait Row: Clone + Serialize + DeserializeOwned {
    /// The loading's strain (the one its schedule, snapshots and the
    /// failure rule go by), compression positive.
    fn strain(&self) -> f64;
    /// The loading's stress along its strain, Pa, compression positive.
    fn stress(&self) -> f64;
    /// Bonds broken so far, in either mode.
    fn broken(&self) -> usize;
}

/// One row interval of a loading: where it ends and where the run ends
/// (steps since the start of the system).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interval {
    /// The step of the next row.
    pub row_end: u64,
    /// The last step of the run at the present rate.
    pub last: u64,
}

/// A loading: the boundary's motion between rows and what a row measures.
pub trait Loading<B: BondLaw, C: ContactLaw> {
    /// A row of its curve.
    type Row: Row;
    /// What it must remember between rows besides the rows (saved in
    /// checkpoints, flattened into [`LoopState`]).
    type State: Clone + Default + Serialize + DeserializeOwned;
    /// Plan the next row interval from the state reached and set the
    /// boundary for it; `None` when the loading is complete.
    fn next_interval(&self, sim: &mut System<C, B>, state: &Self::State) -> Option<Interval>;
    /// A reading linear in the step within an interval (a platen's
    /// travel): failure events get their strain by interpolating it.
    fn gauge(&self, sim: &System<C, B>) -> f64;
    /// The strain at a gauge reading.
    fn strain_at(&self, gauge: f64) -> f64;
    /// A row of the curve on `sim`, with the failures counted so far and
    /// the loading's state.
    fn measure(&self, sim: &System<C, B>, broken: FailureCount, state: &Self::State) -> Self::Row;
    /// After each row (once the until-rule has not ended the run): update
    /// the loading's state.
    fn after_row(&self, _rows: &[Self::Row], _state: &mut Self::State) {}
    /// Steps between two control updates inside a row interval, at steps
    /// that are multiples of it (None: the boundary is set per row only).
    fn control_steps(&self) -> Option<u64> {
        None
    }
    /// A control update: read the state reached and reset the boundary's
    /// rates (a stress-controlled cell); called at every multiple of
    /// [`Loading::control_steps`].
    fn control(&self, _sim: &mut System<C, B>, _state: &mut Self::State) {}
}

/// What the driver does besides the loading, from the parameters.
pub struct DriverSettings<'a> {
    /// Steps between dump frames (0: none).
    pub dump_interval: u64,
    /// Strains at which to take the bond stresses (any order; those past
    /// `strain_max` are dropped).
    pub snapshot_strains: &'a [f64],
    /// The loading's final strain.
    pub strain_max: f64,
    /// Stop at `strain_max` or once the failure is established.
    pub until: Until,
    /// The failure rule's options.
    pub analysis: &'a AnalysisParams,
    /// The bond parameters (for the snapshots' stresses).
    pub bond: &'a BondParams,
}

/// The spheres' labels the driver passes on to outputs.
#[derive(Clone, Copy)]
pub struct Labels<'a> {
    /// Platen membership per sphere (all free in a cell).
    pub member: &'a [Member],
    /// Per sphere of the system: its index in the packing.
    pub packing_index: &'a [usize],
}

/// One row of `events.csv`: a bond failure.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct EventRow {
    /// Step.
    pub step: u64,
    /// Time, s.
    pub time: f64,
    /// The loading's strain at the failure.
    pub strain: f64,
    /// Bond index.
    pub bond: usize,
    /// First particle (its index in the packing).
    pub i: usize,
    /// Second particle (its index in the packing).
    pub j: usize,
    /// "tension" or "shear".
    pub mode: String,
    /// Contact point, m.
    pub x: f64,
    pub y: f64,
    pub z: f64,
    /// Eq. 4 at failure, Pa.
    pub sigma_t_max: f64,
    /// Eq. 5 at failure, Pa.
    pub sigma_s_max: f64,
    /// The law's largest load over strength at failure (>= 1; bpm: B).
    pub utilisation: f64,
    /// The criterion reached, in the law's words (pfc `tensile_stress_eq4`
    /// or `shear_stress_eq5`; bpm `summed_normal`, `summed_shear`,
    /// `summed_bending` or `summed_twist`, the dominant term of B).
    pub criterion: String,
    /// Elastic energy released, J.
    pub energy: f64,
}

/// The bond stresses at one requested strain.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BondStressSnapshot {
    /// Requested strain.
    pub target_strain: f64,
    /// Strain of the row where it was taken (within one output interval).
    pub strain: f64,
    /// Step.
    pub step: u64,
    /// Every intact bond.
    pub rows: Vec<BondStressRow>,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "lowercase")]
pub enum RunStatus {
    /// Reached `strain_max`.
    Completed,
    /// Stopped from outside (Ctrl-C, SIGTERM).
    Interrupted { reason: String },
    /// A stability check fired.
    Unstable { reason: String },
}

/// What the loop has measured so far: with the system's state, all a
/// resumed run needs to continue bit for bit. `S` is the loading's own
/// state; its fields sit beside these in the saved form.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(bound(
    serialize = "R: Serialize, S: Serialize",
    deserialize = "R: DeserializeOwned, S: DeserializeOwned"
))]
pub struct LoopState<R = super::compression::CurveRow, S = super::compression::PlatenState> {
    pub rows: Vec<R>,
    pub events: Vec<EventRow>,
    pub snapshots: Vec<BondStressSnapshot>,
    pub broken: FailureCount,
    /// Index of the next requested bond-stress strain.
    pub next_target: usize,
    /// Wall-clock time of the stepping so far, s.
    pub wall_seconds: f64,
    /// The loading's state.
    #[serde(flatten)]
    pub loading: S,
}

/// Called after every row and at every dump step of a run: the loop's hook
/// for what needs the solver state (dump frames, checkpoints).
pub trait Observer<
    B: BondLaw = ParallelBond,
    C: ContactLaw = LinearContact,
    R = super::compression::CurveRow,
    S = super::compression::PlatenState,
>
{
    /// A new row (the last of `rows`); `sim` is the state it was measured on.
    fn row(&mut self, rows: &[R], sim: &System<C, B>);
    /// After a row (not the last of the run): whether to call
    /// [`Observer::checkpoint`] now.
    fn checkpoint_due(&mut self, _row: &R) -> bool {
        false
    }
    /// The loop's state and the system after a row, to continue the run
    /// later.
    fn checkpoint(&mut self, _state: &LoopState<R, S>, _sim: &System<C, B>) {}
    /// A dump step (every `dump_interval` steps when that is not 0);
    /// `packing_index` maps the spheres of `sim` to the packing's indices.
    fn frame(&mut self, _sim: &System<C, B>, _member: &[Member], _packing_index: &[usize]) {}
}

/// An observer that does nothing.
pub struct Silent;

impl<B: BondLaw, C: ContactLaw, R, S> Observer<B, C, R, S> for Silent {
    fn row(&mut self, _: &[R], _: &System<C, B>) {}
}

/// Everything a run measured, whatever the loading.
#[derive(Debug, Clone)]
pub struct DriverRun<R, S> {
    /// The curve.
    pub rows: Vec<R>,
    /// Every failure.
    pub events: Vec<EventRow>,
    /// Bond stresses at the requested strains reached.
    pub snapshots: Vec<BondStressSnapshot>,
    /// How it ended.
    pub status: RunStatus,
    /// Steps done.
    pub steps: u64,
    /// Wall-clock time of the stepping, s.
    pub wall_seconds: f64,
    /// The loading's state at the end.
    pub loading: S,
}

/// Steps between two looks at the stop flag inside a row interval (a
/// fraction of a second at any size the CLI runs).
pub const STOP_CHECK_STEPS: u64 = 256;

fn interrupted() -> RunStatus {
    RunStatus::Interrupted {
        reason: "interrupted by a signal (Ctrl-C or SIGTERM)".into(),
    }
}

/// Whether the default sigma_c reading of `rows` is final: a sustained
/// drop with failures was found and the curve reaches past its sustain
/// window, so no later row can change it (the rule returns the first such
/// drop, and the load floor is fixed once a bond has broken).
pub fn failure_established<R: Row>(rows: &[R], analysis: &AnalysisParams) -> bool {
    let strain: Vec<f64> = rows.iter().map(Row::strain).collect();
    let stress: Vec<f64> = rows.iter().map(Row::stress).collect();
    let broken: Vec<usize> = rows.iter().map(Row::broken).collect();
    let last = strain.last().copied().unwrap_or(0.0);
    match compressive_strength_at_failure(&strain, &stress, &broken, &analysis.strength_options()) {
        Ok(s) => s
            .drop_index
            .is_some_and(|i| s.drop_found && last >= strain[i] + analysis.drop_sustain_strain),
        Err(_) => false,
    }
}

fn event_row(e: &FailureEvent, packing_index: &[usize], strain: f64, criterion: &str) -> EventRow {
    EventRow {
        step: e.step,
        time: e.time,
        strain,
        bond: e.bond,
        i: packing_index[e.i],
        j: packing_index[e.j],
        mode: match e.mode {
            FailureMode::Tension => "tension".into(),
            FailureMode::Shear => "shear".into(),
        },
        x: e.contact_point.x,
        y: e.contact_point.y,
        z: e.contact_point.z,
        sigma_t_max: e.sigma_t_max,
        sigma_s_max: e.sigma_s_max,
        utilisation: e.utilisation,
        criterion: criterion.to_string(),
        energy: e.energy,
    }
}

/// Run `loading` on `sim` to its end (or until `stop` is set, a stability
/// check fires or the until-rule ends it), from `resume` when given (the
/// system must already be in the state it was saved with). The
/// measurements so far are returned however it ended.
pub fn drive<B, C, L>(
    sim: &mut System<C, B>,
    loading: &L,
    labels: Labels<'_>,
    settings: &DriverSettings<'_>,
    stop: &AtomicBool,
    observer: &mut dyn Observer<B, C, L::Row, L::State>,
    resume: Option<LoopState<L::Row, L::State>>,
) -> DriverRun<L::Row, L::State>
where
    B: BondLaw,
    C: ContactLaw,
    L: Loading<B, C>,
{
    let mut targets: Vec<f64> = settings
        .snapshot_strains
        .iter()
        .copied()
        .filter(|&s| s <= settings.strain_max)
        .collect();
    targets.sort_by(f64::total_cmp);
    targets.dedup();
    let dump_interval = settings.dump_interval;
    let control = loading.control_steps().filter(|&k| k > 0);
    let resumed = resume.is_some();
    let mut ls = match resume {
        Some(state) => state,
        None => LoopState {
            rows: vec![loading.measure(sim, FailureCount::default(), &L::State::default())],
            events: Vec::new(),
            snapshots: Vec::new(),
            broken: FailureCount::default(),
            next_target: 0,
            wall_seconds: 0.0,
            loading: L::State::default(),
        },
    };
    let mut status = RunStatus::Completed;
    if dump_interval > 0 && !resumed {
        observer.frame(sim, labels.member, labels.packing_index);
    }
    loop {
        let now = sim.step_count();
        let gauge = loading.gauge(sim);
        let Some(Interval { row_end, last }) = loading.next_interval(sim, &ls.loading) else {
            break;
        };
        if stop.load(Ordering::Relaxed) {
            status = interrupted();
            break;
        }
        let start = (now, gauge);
        let mut until = row_end;
        if let Some(k) = now.checked_div(dump_interval) {
            until = until.min((k + 1) * dump_interval);
        }
        // in pieces, so a stop request ends the run within
        // STOP_CHECK_STEPS steps even with rows far apart
        let t1 = Instant::now();
        let mut result = Ok(());
        let mut stopped = false;
        while result.is_ok() && sim.step_count() < until {
            if stop.load(Ordering::Relaxed) {
                stopped = true;
                break;
            }
            let mut piece = (until - sim.step_count()).min(STOP_CHECK_STEPS);
            if let Some(k) = control {
                piece = piece.min(k - sim.step_count() % k);
            }
            result = sim.run(piece);
            if let Some(k) = control
                && result.is_ok()
                && sim.step_count() % k == 0
            {
                loading.control(sim, &mut ls.loading);
            }
        }
        ls.wall_seconds += t1.elapsed().as_secs_f64();
        let end = (sim.step_count(), loading.gauge(sim));
        for e in sim.drain_failure_events() {
            ls.broken.record(&e);
            let strain = loading.strain_at(travel_at(e.step, start, end));
            let criterion = sim.bond_law().criterion_name(e.criterion);
            ls.events
                .push(event_row(&e, labels.packing_index, strain, criterion));
        }
        if let Err(e) = result {
            let reason = match e {
                Error::Unstable { .. } => e.to_string(),
                other => format!("solver error: {other}"),
            };
            status = RunStatus::Unstable { reason };
            break;
        }
        if stopped {
            // the state moved past the last row: one more row, off the
            // schedule, so the curve ends where the events end
            if sim.step_count() > now {
                ls.rows.push(loading.measure(sim, ls.broken, &ls.loading));
                observer.row(&ls.rows, sim);
            }
            status = interrupted();
            break;
        }
        let now = sim.step_count();
        if dump_interval > 0 && now % dump_interval == 0 {
            observer.frame(sim, labels.member, labels.packing_index);
        }
        if now != row_end {
            continue;
        }
        let row = loading.measure(sim, ls.broken, &ls.loading);
        while ls.next_target < targets.len() && row.strain() >= targets[ls.next_target] - 1e-12 {
            ls.snapshots.push(BondStressSnapshot {
                target_strain: targets[ls.next_target],
                strain: row.strain(),
                step: sim.step_count(),
                rows: bond_stresses(sim, labels.packing_index, settings.bond),
            });
            ls.next_target += 1;
        }
        ls.rows.push(row);
        observer.row(&ls.rows, sim);
        if settings.until == Until::Failure && failure_established(&ls.rows, settings.analysis) {
            break;
        }
        loading.after_row(&ls.rows, &mut ls.loading);
        let row = ls.rows.last().expect("a row was just pushed");
        if now < last && observer.checkpoint_due(row) {
            observer.checkpoint(&ls, sim);
        }
    }
    DriverRun {
        rows: ls.rows,
        events: ls.events,
        snapshots: ls.snapshots,
        status,
        steps: sim.step_count(),
        wall_seconds: ls.wall_seconds,
        loading: ls.loading,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::compression::{CurveRow, PlatenState};

    /// The loading's state sits beside the loop's fields, as the
    /// consolidation switch did before the driver: checkpoints written
    /// before it read, and new ones are written the same way.
    #[test]
    fn the_loading_state_is_saved_in_the_earlier_layout() {
        let state = |from| LoopState::<CurveRow, PlatenState> {
            rows: Vec::new(),
            events: Vec::new(),
            snapshots: Vec::new(),
            broken: FailureCount::default(),
            next_target: 2,
            wall_seconds: 1.5,
            loading: PlatenState {
                consolidation_from: from,
            },
        };
        let before = r#"{"rows":[],"events":[],"snapshots":[],"broken":{"tension":0,"shear":0},"next_target":2,"wall_seconds":1.5"#;
        let switched = serde_json::to_string(&state(Some(0.25))).unwrap();
        assert_eq!(switched, format!("{before},\"consolidation_from\":0.25}}"));
        let one_speed = serde_json::to_string(&state(None)).unwrap();
        assert_eq!(one_speed, format!("{before}}}"));
        for text in [switched, one_speed] {
            let back: LoopState = serde_json::from_str(&text).unwrap();
            assert_eq!(serde_json::to_string(&back).unwrap(), text);
        }
    }
}
