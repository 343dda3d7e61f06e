//! `shsdem bench peers --quick`: the native solver and LAMMPS BPM on one
//! scene in one invocation (N = 256, pfc, 1 thread): the per-step rows run
//! the same steps, the time-to-answer rows stop LAMMPS where the native run
//! stopped, and each row's ratio is its own two wall times. Needs the LAMMPS
//! wheel of `./validation/setup.sh` (run by CI); fails without it.

use crate::common;
use common::{num, read_csv_rows as read_csv, shsdem};

#[test]
fn peer_bench_rows_compare_the_same_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("peers.csv");
    let o = shsdem(&["bench", "peers", "--quick", "--out", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "bench peers failed (a missing peer: run ./validation/setup.sh)\n{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rows = read_csv(&out);
    let parts: Vec<&str> = rows.iter().map(|r| r["part"].as_str()).collect();
    assert_eq!(
        parts,
        ["per step", "time to answer", "static tangent"],
        "{rows:?}"
    );
    for r in &rows {
        assert!(r["program"].starts_with("shsdem"), "version recorded");
        let ratio = num(r, "peer_over_native");
        let (sn, sp) = (num(r, "seconds_native"), num(r, "seconds_peer"));
        assert!(sn > 0.0 && sp > 0.0, "{r:?}");
        assert!((ratio - sp / sn).abs() < 1e-9 * ratio, "{r:?}");
    }
    // identical settings: the same scene and steps, and the same E (the
    // pfc law beside bpm/rotational: within 2 %, tests/suite/peers_validate.rs)
    let step = &rows[0];
    assert_eq!(step["steps_native"], step["steps_peer"], "{step:?}");
    let (en, ep) = (num(step, "e_native"), num(step, "e_peer"));
    assert!((ep / en - 1.0).abs() < 0.02, "{step:?}");
    // time to answer: LAMMPS stopped where the native run stopped, both
    // with fewer steps than the paper protocol
    let fast = &rows[1];
    assert_eq!(fast["protocol"], "fast");
    let stop = num(fast, "strain_native");
    assert!(
        (num(fast, "strain_peer") - stop).abs() < 1e-3 * stop,
        "{fast:?}"
    );
    assert!(num(fast, "steps_native") < num(step, "steps_native"));
    // each code's fast E against its own paper-protocol E (the preset's
    // measured accuracy at N = 2048 is 0.4 %; a small packing is noisier)
    for k in ["e_error_native", "e_error_peer"] {
        assert!(num(fast, k).abs() < 0.05, "{k}: {fast:?}");
    }
    // the static tangent has an E and no steps
    let st = &rows[2];
    assert_eq!(num(st, "steps_native"), 0.0);
    assert!(num(st, "e_native") > 0.0);
    assert!(stdout.contains("wrote"), "{stdout}");
}
