//! "No allocation inside a step" (beyond amortized growth of event and
//! neighbour arrays): a counting global allocator watches a
//! compressing bonded packing after a warm-up. Single-threaded so that only
//! the solver's own allocations are counted (rayon's pool bookkeeping is not
//! the solver's); the parallel path writes into the same preallocated slots.

use shsdem::dem::testpack::{radius_for, random_aggregate};
use shsdem::dem::{SolverParams, SystemBuilder, Wall};
use shsdem::space::PeriodicBox;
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
    let bx = PeriodicBox {
        lengths: [1.0; 3],
        periodic: [true, true, false],
    };
    let n = 400;
    let r = radius_for(n, 0.3, 1.0);
    let pos = random_aggregate(n, r, &bx, 0.0, 1.0, 3);
    let zmin = pos.iter().map(|p| p.z).fold(f64::INFINITY, f64::min) - r;
    let zmax = pos.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max) + r;
    // a fast wall so that contacts form, bonds break and the neighbour list
    // is rebuilt during the counted steps
    let mut sim = SystemBuilder::new(bx)
        .solver(SolverParams {
            threads: 1,
            ..Default::default()
        })
        .spheres(&pos, r)
        .bonds_by_gap(0.015)
        .wall(Wall::bottom(zmin, 0.0))
        .wall(Wall::top(zmax, -0.3))
        .build()
        .unwrap();
    sim.run(1000).unwrap();
    let broken_before = sim.broken_bonds();
    let top_before = sim.walls()[1].z;
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let result = sim.run(2000);
    COUNTING.store(false, Ordering::SeqCst);
    result.unwrap();
    let allocs = ALLOCS.load(Ordering::SeqCst);
    // the counted window really exercised the solver: the wall moved by
    // several radii (neighbour rebuilds) and the compression did something
    let travel = top_before - sim.walls()[1].z;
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
