//! Every committed sweep file still expands into valid cases, in whichever
//! parameter layout it was written (the earlier `[material]` keys are
//! translated onto the laws' sections), and every sensitivity abscissa
//! (`report.x`) names a number in every case of its group: a renamed key
//! would otherwise leave a study without its x axis, silently.

use shsdem::sweep::SweepConfig;
use shsdem::sweep::config::ReportKind;
use std::path::PathBuf;

fn sweep_files() -> Vec<PathBuf> {
    let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/validation/sweeps"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn committed_sweep_files_expand_into_valid_cases() {
    let files = sweep_files();
    assert!(files.len() >= 10, "{files:?}");
    let mut checked_x = 0;
    for f in &files {
        let (cfg, _) = SweepConfig::load(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let cases = cfg
            .cases()
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(!cases.is_empty(), "{}", f.display());
        for c in &cases {
            let p = c
                .experiment_params()
                .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            let g = cfg.group.iter().find(|g| g.name == c.group);
            let Some(x) = g
                .filter(|g| g.report.kind == ReportKind::Sensitivity)
                .and_then(|g| g.report.x.as_deref())
            else {
                continue;
            };
            assert!(
                p.number_at(x).is_some(),
                "{}: case {} has no number at report.x = {x}",
                f.display(),
                c.label()
            );
            checked_x += 1;
        }
    }
    assert!(checked_x > 0, "no sensitivity abscissa was checked");
}
