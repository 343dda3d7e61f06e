use shsdem::experiment::*;
use std::sync::atomic::AtomicBool;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let p = shsdem::shs::Packing::load(std::path::Path::new(&args[1])).unwrap();
    let f: f64 = args[2].parse().unwrap();
    let emax: f64 = args[3].parse().unwrap();
    let seating = if args.get(4).map(|s| s.as_str()) == Some("touch") { Seating::Touch } else { Seating::Grip };
    let speed: f64 = args.get(5).map(|s| s.parse().unwrap()).unwrap_or(0.01);
    let mut params = ExperimentParams::default();
    params.solver.dt_factor = f;
    params.compression.strain_max = emax;
    params.compression.seating = seating;
    params.compression.wall_speed = speed;
    params.compression.output_strain_interval = 1e-3;
    let mut s = prepare(&p, &params).unwrap();
    eprintln!("{:?} dt {:e}", s.info, s.sim.dt());
    let stop = AtomicBool::new(false);
    let run = compress(&mut s, &params, &stop, &mut Silent);
    eprintln!("status {:?} steps {} wall {:.1} s ns/ps {:.1}", run.status, run.steps, run.wall_seconds, run.ns_per_particle_step(s.info.n));
    let mut w = csv::Writer::from_path(&args[6]).unwrap();
    for r in &run.rows { w.serialize(r).unwrap(); }
}
