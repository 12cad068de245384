//! `pitwall study slurm` against a real single-node Slurm: munged, slurmctld and slurmd started
//! here on localhost (as root, every path under a scratch folder), the tiny study's two cells
//! submitted as an array job with sbatch, run by slurmd, and reported.
//!
//! `bash scripts/test.sh` (the README's test command) installs Debian's `slurm-wlm` and
//! `munge`. Without them (or without root) the test says so on stderr and passes on a
//! developer's machine; under `CI=true` it fails.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn have(cmd: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {cmd}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn short_hostname() -> String {
    run(Command::new("hostname").arg("-s")).trim().to_owned()
}

/// The daemons, stopped by the pids in their pid files when dropped.
struct Cluster {
    pid_files: Vec<PathBuf>,
    conf: PathBuf,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for pid_file in &self.pid_files {
            if let Ok(pid) = std::fs::read_to_string(pid_file) {
                let _ = Command::new("kill").arg(pid.trim()).status();
            }
        }
    }
}

fn wait_for(what: &str, limit: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < limit, "{what} within {limit:?}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

fn start_cluster(scratch: &Path) -> Cluster {
    let host = short_hostname();
    for d in ["state", "spool", "log"] {
        std::fs::create_dir_all(scratch.join(d)).unwrap();
    }
    // munge: the key and its run folder belong to the munge user, and the daemon runs as it
    // (with its default pid and log files, which that user can write). One already answering
    // is used as it is.
    let munge_ok = || {
        Command::new("sh")
            .args(["-c", "munge -n | unmunge"])
            .output()
            .is_ok_and(|o| o.status.success())
    };
    let mut pid_files = Vec::new();
    if !munge_ok() {
        std::fs::create_dir_all("/run/munge").unwrap();
        std::fs::create_dir_all("/var/log/munge").unwrap();
        run(Command::new("chown").args([
            "munge:munge",
            "/run/munge",
            "/var/log/munge",
            "/etc/munge/munge.key",
        ]));
        run(Command::new("chmod").args(["400", "/etc/munge/munge.key"]));
        run(Command::new("su").args(["-s", "/bin/sh", "munge", "-c", "munged --force"]));
        pid_files.push(PathBuf::from("/run/munge/munged.pid"));
        wait_for("munged to answer", Duration::from_secs(10), munge_ok);
    }
    let cpus = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let s = |d: &str| scratch.join(d).display().to_string();
    let conf = scratch.join("slurm.conf");
    std::fs::write(
        &conf,
        format!(
            "ClusterName=pitwall-test\nSlurmctldHost={host}(127.0.0.1)\nSlurmUser=root\nSlurmdUser=root\n\
             AuthType=auth/munge\nProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
             SwitchType=switch/none\nSelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n\
             JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
             MpiDefault=none\nReturnToService=2\nSlurmctldPort=46817\nSlurmdPort=46818\n\
             StateSaveLocation={}\nSlurmdSpoolDir={}\nSlurmctldPidFile={}/slurmctld.pid\n\
             SlurmdPidFile={}/slurmd.pid\nSlurmctldLogFile={}/slurmctld.log\nSlurmdLogFile={}/slurmd.log\n\
             NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory=2000 State=UNKNOWN\n\
             PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
            s("state"),
            s("spool"),
            s("state"),
            s("state"),
            s("log"),
            s("log")
        ),
    )
    .unwrap();
    pid_files.splice(0..0, [scratch.join("state/slurmd.pid"), scratch.join("state/slurmctld.pid")]);
    let cluster = Cluster { pid_files, conf: conf.clone() };
    run(Command::new("slurmctld").env("SLURM_CONF", &conf));
    run(Command::new("slurmd").env("SLURM_CONF", &conf));
    wait_for("the node to be idle", Duration::from_mins(1), || {
        Command::new("sinfo")
            .args(["-h", "-o", "%t"])
            .env("SLURM_CONF", &conf)
            .output()
            .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
    });
    cluster
}

#[test]
fn a_study_runs_as_a_slurm_array_job() {
    let missing: Vec<&str> =
        ["sbatch", "slurmctld", "slurmd", "munged"].into_iter().filter(|c| !have(c)).collect();
    let root = run(Command::new("id").arg("-u")).trim() == "0";
    if !missing.is_empty() || !root {
        let why = format!(
            "the Slurm test needs slurm-wlm and munge installed ({} missing) and root ({})",
            if missing.is_empty() { "none".into() } else { missing.join(", ") },
            if root { "yes" } else { "no" }
        );
        common::skip_or_fail(&format!("{why}; `bash scripts/test.sh` installs them"));
        return;
    }
    let scratch = tempfile::tempdir().unwrap();
    let cluster = start_cluster(scratch.path());
    let study = scratch.path().join("study");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny-study.toml");
    let script = run(Command::new(env!("CARGO_BIN_EXE_pitwall"))
        .args(["study", "slurm"])
        .arg(&fixture)
        .arg("--out")
        .arg(&study)
        .args(["--cpus-per-task", "1"]));
    assert!(script.contains("#SBATCH --array=0-1"), "{script}");
    let sbatch = scratch.path().join("study.sbatch");
    std::fs::write(&sbatch, &script).unwrap();
    let submitted =
        run(Command::new("sbatch").arg("--parsable").arg(&sbatch).env("SLURM_CONF", &cluster.conf));
    let job = submitted.trim().split(';').next().unwrap_or_default().to_owned();
    assert!(!job.is_empty(), "sbatch printed {submitted}");
    wait_for("the array job to finish", Duration::from_mins(15), || {
        Command::new("squeue")
            .args(["-h", "-j", &job])
            .env("SLURM_CONF", &cluster.conf)
            .output()
            .is_ok_and(|o| {
                o.status.success() && String::from_utf8_lossy(&o.stdout).trim().is_empty()
            })
    });
    let logs: Vec<String> = std::fs::read_dir(study.join("logs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("slurm-")))
        .map(|p| std::fs::read_to_string(p).unwrap_or_default())
        .collect();
    assert_eq!(logs.len(), 2, "one output file per array task: {logs:?}");
    let report =
        run(Command::new(env!("CARGO_BIN_EXE_pitwall")).args(["study", "report"]).arg(&study));
    assert!(report.contains("2 of 2 cells finished"), "{report}\n{logs:?}");
    assert!(
        report.contains("| 1 lap at 30 mph |") && report.contains("| 2 laps at 30 mph |"),
        "{report}"
    );
    assert!(study.join("results.csv").exists());
}
