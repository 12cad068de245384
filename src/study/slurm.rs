//! The Slurm array job of a study: one array task per cell, each running
//! `pitwall study cell DIR ID` into the shared study folder, on the cores Slurm gives it.

use std::fmt::Write as _;
use std::path::Path;

/// What the script asks Slurm for.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// Cores per task (the cell's threads).
    pub cpus_per_task: u32,
    /// Memory per task, e.g. `8G` (none: the cluster's default).
    pub mem: Option<String>,
    /// Wall-time limit per task, e.g. `02:00:00`.
    pub time: Option<String>,
    /// Partition.
    pub partition: Option<String>,
    /// At most this many tasks at once (none: as many as Slurm allows).
    pub max_running: Option<u32>,
}

/// The sbatch script for `cells` cells of the study in `study_dir`, run by the binary `exe`
/// (both absolute, since tasks start in whatever folder Slurm gives them).
pub fn script(name: &str, study_dir: &Path, exe: &Path, cells: usize, o: &SlurmOptions) -> String {
    let mut s = String::from("#!/bin/bash\n");
    let job: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
    let _ = writeln!(s, "#SBATCH --job-name=pitwall-{job}");
    let throttle = o.max_running.map_or_else(String::new, |m| format!("%{m}"));
    let _ = writeln!(s, "#SBATCH --array=0-{}{throttle}", cells.saturating_sub(1));
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", o.cpus_per_task.max(1));
    if let Some(mem) = &o.mem {
        let _ = writeln!(s, "#SBATCH --mem={mem}");
    }
    if let Some(time) = &o.time {
        let _ = writeln!(s, "#SBATCH --time={time}");
    }
    if let Some(p) = &o.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    let _ = writeln!(s, "#SBATCH --output={}", quote(&study_dir.join("logs/slurm-%A_%a.out")));
    let _ = write!(
        s,
        "# One task per cell of study `{name}` ({cells} cells). Submit with `sbatch`; when the\n\
         # array has finished, `pitwall study report DIR` writes the tables and plots (a finished\n\
         # cell is never redone, so resubmitting runs only what is missing).\n\
         set -euo pipefail\n\
         export PITWALL_THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"\n\
         export RAYON_NUM_THREADS=\"$PITWALL_THREADS\"\n\
         exec {} study cell {} \"$SLURM_ARRAY_TASK_ID\"\n",
        quote(exe),
        quote(study_dir)
    );
    s
}

/// A path in single quotes for the shell.
fn quote(path: &Path) -> String {
    format!("'{}'", path.display().to_string().replace('\'', r"'\''"))
}
