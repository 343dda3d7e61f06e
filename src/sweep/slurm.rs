//! The Slurm job array of a sweep (`shsdem sweep FILE --out DIR --emit
//! slurm`): one task per case not yet complete, each running
//! `shsdem sweep FROZEN --out DIR --case K`, where FROZEN is a copy of the
//! resolved sweep kept under the sweep directory (named by its content
//! hash), so that editing the sweep file while the array runs cannot
//! re-index its cases. A task killed and requeued continues its case from
//! the case's checkpoint and appends to its log; `--then-report` adds a
//! job that runs `shsdem report DIR` once the array has ended.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// What the array is made of.
#[derive(Debug, Clone)]
pub struct SlurmPlan {
    /// The shsdem binary the tasks run.
    pub exe: PathBuf,
    /// The sweep directory.
    pub out: PathBuf,
    /// The job name (the sweep's name).
    pub name: String,
    /// The indices of the cases to run (those not complete).
    pub cases: Vec<usize>,
    /// `#SBATCH --KEY=VALUE` lines of the site (time, mem, account, ...).
    pub site: Vec<(String, String)>,
    /// Add a report job that depends on the array.
    pub then_report: bool,
}

/// Options the plan writes itself; `--sbatch` may not set them.
const OWN_KEYS: [&str; 5] = ["array", "output", "open-mode", "ntasks", "dependency"];

/// Parse a `--sbatch KEY=VALUE` site option (`KEY` as sbatch spells its
/// long options, without the dashes).
pub fn site_option(text: &str) -> Result<(String, String)> {
    let bad = |why: &str| {
        Error::Other(format!(
            "--sbatch {text:?}: {why} (give KEY=VALUE, e.g. --sbatch time=02:00:00 --sbatch account=proj42)"
        ))
    };
    let (k, v) = text.split_once('=').ok_or_else(|| bad("no '='"))?;
    let k = k.trim_start_matches('-');
    let key_ok = k.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !key_ok {
        return Err(bad(
            "KEY must be an sbatch option name (letters, digits, '-')",
        ));
    }
    if OWN_KEYS.contains(&k) {
        return Err(bad(&format!(
            "--{k} is set by the array itself (one of {})",
            OWN_KEYS.join(", ")
        )));
    }
    if v.is_empty() || v.contains(['\n', '\r', '"']) {
        return Err(bad("VALUE must be non-empty, on one line, without '\"'"));
    }
    Ok((k.to_string(), v.to_string()))
}

/// `0-3,7,9-11`: the indices (sorted) as Slurm's `--array` list.
pub fn array_list(indices: &[usize]) -> String {
    let mut v = indices.to_vec();
    v.sort_unstable();
    v.dedup();
    let mut parts = Vec::new();
    let mut k = 0;
    while k < v.len() {
        let start = v[k];
        while k + 1 < v.len() && v[k + 1] == v[k] + 1 {
            k += 1;
        }
        parts.push(if v[k] == start {
            start.to_string()
        } else {
            format!("{start}-{}", v[k])
        });
        k += 1;
    }
    parts.join(",")
}

/// A path made absolute (the scripts run from any directory).
fn abs(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Single-quoted for the shell.
pub fn shell_quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', r"'\''"))
}

/// Double-quoted for an `#SBATCH` line (sbatch reads quotes there).
fn sbatch_quote(s: &str) -> String {
    format!("\"{s}\"")
}

/// The files of the plan, written into the sweep directory.
#[derive(Debug, Clone)]
pub struct SlurmFiles {
    /// DIR/sweep.slurm: the array.
    pub array: PathBuf,
    /// DIR/report.slurm and DIR/submit.sh (with `--then-report`).
    pub report: Option<(PathBuf, PathBuf)>,
    /// The frozen sweep file the tasks read.
    pub frozen: PathBuf,
}

impl SlurmFiles {
    /// The command that submits what was written.
    pub fn submit_hint(&self) -> String {
        match &self.report {
            Some((_, submit)) => format!("bash {}", shell_quote(submit)),
            None => format!("sbatch {}", shell_quote(&self.array)),
        }
    }
}

impl SlurmPlan {
    fn site_lines(&self) -> String {
        self.site
            .iter()
            .map(|(k, v)| {
                let v = if v.contains(char::is_whitespace) {
                    sbatch_quote(v)
                } else {
                    v.clone()
                };
                format!("#SBATCH --{k}={v}\n")
            })
            .collect()
    }

    fn job(&self) -> &str {
        if self.name.is_empty() {
            "shsdem-sweep"
        } else {
            &self.name
        }
    }

    /// The array script, whose tasks read `frozen`.
    pub fn array_script(&self, frozen: &Path) -> String {
        let out = abs(&self.out);
        let logs = out.join("slurm");
        format!(
            "#!/bin/bash\n\
             # Slurm job array: one task per case of the sweep not complete when\n\
             # it was written ({count} cases). Submit with: sbatch {script}\n\
             # A task runs its case alone; a finished case is never recomputed,\n\
             # a requeued task continues its case from its checkpoint. Rerun\n\
             # `shsdem sweep ... --emit slurm` after a crash for what is left.\n\
             # Then: shsdem report {outdir}\n\
             #SBATCH --job-name={job}\n\
             #SBATCH --array={array}\n\
             #SBATCH --cpus-per-task=1\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --requeue\n\
             #SBATCH --open-mode=append\n\
             #SBATCH --output={log}\n\
             {site}\
             set -euo pipefail\n\
             mkdir -p {logs_q}\n\
             exec {exe} sweep {frozen} --out {outdir} --case \"$SLURM_ARRAY_TASK_ID\" --quiet\n",
            count = self.cases.len(),
            script = shell_quote(&out.join("sweep.slurm")),
            job = sbatch_quote(self.job()),
            array = array_list(&self.cases),
            log = sbatch_quote(&logs.join("%A_%a.out").display().to_string()),
            site = self.site_lines(),
            logs_q = shell_quote(&logs),
            exe = shell_quote(&abs(&self.exe)),
            frozen = shell_quote(&abs(frozen)),
            outdir = shell_quote(&out),
        )
    }

    /// The report job's script.
    pub fn report_script(&self) -> String {
        let out = abs(&self.out);
        format!(
            "#!/bin/bash\n\
             # The report of the sweep, once its array has ended (submit.sh\n\
             # submits it with --dependency=afterany on the array).\n\
             #SBATCH --job-name={job}\n\
             #SBATCH --cpus-per-task=1\n\
             #SBATCH --ntasks=1\n\
             #SBATCH --open-mode=append\n\
             #SBATCH --output={log}\n\
             {site}\
             set -euo pipefail\n\
             exec {exe} report {outdir}\n",
            job = sbatch_quote(&format!("{}-report", self.job())),
            log = sbatch_quote(
                &out.join("slurm")
                    .join("report-%j.out")
                    .display()
                    .to_string()
            ),
            site = self.site_lines(),
            exe = shell_quote(&abs(&self.exe)),
            outdir = shell_quote(&out),
        )
    }

    /// Write the scripts (and the frozen sweep, `resolved_text`) into the
    /// sweep directory.
    pub fn write(&self, resolved_text: &str) -> Result<SlurmFiles> {
        let slurm = self.out.join("slurm");
        std::fs::create_dir_all(&slurm).map_err(|e| Error::io(&slurm, e))?;
        let sum = super::config::fnv1a(resolved_text.as_bytes());
        let frozen = slurm.join(format!("sweep-{sum:016x}.toml"));
        if !frozen.is_file() {
            crate::io::write_atomic(&frozen, resolved_text.as_bytes())?;
        }
        let array = self.out.join("sweep.slurm");
        crate::io::write_atomic(&array, self.array_script(&frozen).as_bytes())?;
        let report = if self.then_report {
            let report = self.out.join("report.slurm");
            crate::io::write_atomic(&report, self.report_script().as_bytes())?;
            let submit = self.out.join("submit.sh");
            let text = format!(
                "#!/bin/bash\n\
                 # Submit the array, then the report once the array has ended.\n\
                 set -euo pipefail\n\
                 jid=$(sbatch --parsable {array})\n\
                 jid=${{jid%%;*}}\n\
                 echo \"array job $jid\"\n\
                 sbatch --dependency=afterany:\"$jid\" {report}\n",
                array = shell_quote(&abs(&array)),
                report = shell_quote(&abs(&report)),
            );
            crate::io::write_atomic(&submit, text.as_bytes())?;
            Some((report, submit))
        } else {
            None
        };
        Ok(SlurmFiles {
            array,
            report,
            frozen,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_lists_compress_runs() {
        assert_eq!(array_list(&[0, 1, 2, 3, 7, 9, 10, 11]), "0-3,7,9-11");
        assert_eq!(array_list(&[5]), "5");
        assert_eq!(array_list(&[4, 2, 3, 3]), "2-4");
    }

    #[test]
    fn site_options_are_checked_by_name() {
        assert_eq!(
            site_option("time=02:00:00").unwrap(),
            ("time".into(), "02:00:00".into())
        );
        assert_eq!(site_option("--mem=4G").unwrap().0, "mem");
        for bad in [
            "time",
            "=x",
            "array=0-3",
            "output=x",
            "qos=",
            "a b=c",
            "x=\"y\"",
        ] {
            let e = site_option(bad).unwrap_err().to_string();
            assert!(e.contains("--sbatch"), "{bad}: {e}");
        }
    }

    #[test]
    fn paths_with_spaces_and_quotes_are_quoted() {
        let plan = SlurmPlan {
            exe: "/opt/my tools/shsdem".into(),
            out: "/scratch/it's here".into(),
            name: "t".into(),
            cases: vec![1, 2, 5],
            site: vec![("constraint".into(), "a b".into())],
            then_report: true,
        };
        let s = plan.array_script(Path::new("/scratch/it's here/slurm/sweep-0.toml"));
        assert!(s.contains("#SBATCH --array=1-2,5\n"), "{s}");
        assert!(
            s.contains("#SBATCH --output=\"/scratch/it's here/slurm/%A_%a.out\"\n"),
            "{s}"
        );
        assert!(s.contains("#SBATCH --constraint=\"a b\"\n"), "{s}");
        assert!(
            s.contains(
                "exec '/opt/my tools/shsdem' sweep '/scratch/it'\\''s here/slurm/sweep-0.toml'"
            ),
            "{s}"
        );
        let r = plan.report_script();
        assert!(
            r.contains("exec '/opt/my tools/shsdem' report '/scratch/it'\\''s here'\n"),
            "{r}"
        );
    }
}
