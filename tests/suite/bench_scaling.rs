//! `shsdem bench scaling --quick`: the size-scaling benchmark on tilings of
//! one packing (N = 512 and its 2x2x2 tiling, 4096). A tiling copies every
//! sphere's neighbourhood, so its bonds are 8 copies of the original's plus
//! those across the one interior z seam (cut by the walls in the original).

use crate::common;
use common::shsdem;

#[test]
fn scaling_bench_times_tilings_of_one_packing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("scaling.csv");
    let o = shsdem(&[
        "bench",
        "scaling",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let mut r = csv::Reader::from_path(&out).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 4, "two sizes at 1 and 2 threads");
    let f = |row: &csv::StringRecord, name: &str| -> f64 { row[col(name)].parse().unwrap() };
    let n: Vec<f64> = rows.iter().map(|x| f(x, "n")).collect();
    assert_eq!(n, [512.0, 512.0, 4096.0, 4096.0]);
    assert_eq!(&rows[2][col("tiles")], "2x2x2");
    let (b1, b8) = (f(&rows[0], "bonds"), f(&rows[2], "bonds"));
    assert!(b8 >= 8.0 * b1 && b8 < 8.8 * b1, "bonds {b1} -> {b8}");
    for row in &rows {
        let (best, mean) = (f(row, "ns_particle_step"), f(row, "ns_particle_step_mean"));
        assert!(best > 0.0 && best <= mean * (1.0 + 1e-12), "{row:?}");
        assert!(row[col("version")].starts_with("shsdem"));
    }
    // growth is relative to the smallest size at the same thread count
    assert_eq!(f(&rows[0], "growth"), 1.0);
    assert_eq!(f(&rows[1], "growth"), 1.0);
    let g = f(&rows[2], "growth");
    let expect = f(&rows[2], "ns_particle_step") / f(&rows[0], "ns_particle_step");
    assert!((g - expect).abs() < 1e-9 * expect);
}
