//! "No allocation inside a step" (beyond amortized growth of event and
//! neighbour arrays): a counting global allocator watches a
//! compressing bonded packing after a warm-up. Single-threaded so that only
//! the solver's own allocations are counted (rayon's pool bookkeeping is not
//! the solver's); the parallel path writes into the same preallocated slots.

mod common;

use shsdem::dem::SolverParams;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn steps_do_not_allocate_once_warm() {
    // a fast wall so that contacts form, bonds break and the neighbour list
    // is rebuilt during the counted steps
    let (mut sim, r) = common::pressed_aggregate(
        400,
        SolverParams {
            threads: 1,
            ..Default::default()
        },
    );
    sim.run(1000).unwrap();
    let broken_before = sim.broken_bonds();
    let top_before = sim.walls()[1].point.z;
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let result = sim.run(2000);
    COUNTING.store(false, Ordering::SeqCst);
    result.unwrap();
    let allocs = ALLOCS.load(Ordering::SeqCst);
    // the counted window really exercised the solver: the wall moved by
    // several radii (neighbour rebuilds) and the compression did something
    let travel = top_before - sim.walls()[1].point.z;
    assert!(travel > 2.0 * r, "wall moved only {travel} m");
    eprintln!(
        "2000 steps: {allocs} allocations, wall travel {:.2} R, bonds broken {} -> {}",
        travel / r,
        broken_before,
        sim.broken_bonds()
    );
    // A step that allocated would show at least 2000 here. What is allowed is
    // the amortized growth (capacity doubling) of the failure-event log and of
    // the neighbour-pair arrays while the packing compacts: a few dozen.
    assert!(allocs < 100, "{allocs} heap allocations in 2000 warm steps");
}
