//! `clump paper TARGET --slurm DIR` and `--task I`: the job scripts, submitted to a real
//! single-node SLURM that this test starts (a private munged, slurmctld and slurmd, on ports of
//! their own), give the same runs and report as `clump paper` run in one process; and the array's
//! tasks run one by one without SLURM do too.
//!
//! The SLURM test needs the Debian packages slurm-wlm and munge and root (slurmd runs a job as
//! its user): without them it is skipped here and fails under CI (`common::skip`).

mod common;

use std::collections::BTreeMap;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{clump, scratch_dir, stderr};

const SLURM_PACKAGES: &str = "slurm-wlm munge";

/// Two systems of a few thousand particles, five runs in all: well under a second of work.
const TINY: &str = r#"
title = "Tiny: a granular gas and an aggregating gas"
description = "Two small 2D systems, for the tests of the job array."
dim = 2

[scale.quick]
runs = 2

[scale.paper]
runs = 2

[[case]]
label = "GGM"
model = "ggm"
e = 0.8
phi = 0.3
scale.quick = { box = 80, t_end = 1000 }
scale.paper = { box = 80, t_end = 1000 }

[[case]]
label = "BAM"
model = "bam"
phi = 0.2
scale.quick = { n = 2000, t_end = 1e8, runs = 3 }
scale.paper = { n = 2000, t_end = 1e8, runs = 3 }
"#;

/// The seed every command here passes (not the default, so that it is seen to travel).
const SEED: &str = "5";

fn text(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn succeeded(output: &Output, what: &str) {
    assert!(
        output.status.success(),
        "{what} failed ({}):\n{}\n{}",
        output.status,
        stdout(output),
        stderr(output)
    );
}

/// Writes the tiny target into `dir` and returns its path.
fn tiny_target(dir: &Path) -> PathBuf {
    let path = dir.join("tiny.toml");
    std::fs::write(&path, TINY).unwrap();
    path
}

/// `clump paper TARGET --out OUT --seed SEED` plus `extra`.
fn paper(target: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "paper",
        target.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--seed",
        SEED,
    ];
    args.extend_from_slice(extra);
    clump(&args)
}

/// Every run directory under `OUT/runs`, as `case/run-NNN`, with its time series.
fn runs(out: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut found = BTreeMap::new();
    for case in std::fs::read_dir(out.join("runs")).unwrap() {
        let case = case.unwrap().path();
        for run in std::fs::read_dir(&case).unwrap() {
            let run = run.unwrap().path();
            if !run.is_dir()
                || !run
                    .file_name()
                    .unwrap()
                    .to_str()
                    .unwrap()
                    .starts_with("run-")
            {
                continue;
            }
            let summary: serde_json::Value =
                serde_json::from_str(&text(&run.join("summary.json"))).unwrap();
            assert_ne!(
                summary["stopped_early"],
                "interrupted",
                "{} did not finish",
                run.display()
            );
            let name = format!(
                "{}/{}",
                case.file_name().unwrap().to_str().unwrap(),
                run.file_name().unwrap().to_str().unwrap()
            );
            found.insert(name, std::fs::read(run.join("timeseries.csv")).unwrap());
        }
    }
    found
}

/// The report `OUT/tiny.md` as it would read with `OUT` at `as_if`, without its line on how
/// it was made (the command line and the wall time).
fn report(out: &Path, as_if: &Path) -> String {
    text(&out.join("tiny.md"))
        .replace(out.to_str().unwrap(), as_if.to_str().unwrap())
        .lines()
        .filter(|l| !l.starts_with("Made by "))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The runs and report in `out` are exactly those of a local `clump paper` into `local`: five
/// finished runs with byte-identical time series, and the same report.
fn same_as_local(out: &Path, local: &Path) {
    let (ours, theirs) = (runs(out), runs(local));
    assert_eq!(
        ours.keys().collect::<Vec<_>>(),
        theirs.keys().collect::<Vec<_>>(),
        "the same run directories"
    );
    assert_eq!(ours.len(), 5, "2 + 3 runs: {:?}", ours.keys());
    for (run, series) in &ours {
        assert!(series == &theirs[run], "{run}: timeseries.csv differs");
    }
    let (a, b) = (report(out, local), report(local, local));
    assert!(
        a.contains("| GGM | GGM | 2 |") && a.contains("| BAM | BAM | 2 |"),
        "{a}"
    );
    assert_eq!(a, b, "the report differs from the local one");
}

#[test]
fn conflicting_flags_and_bad_tasks_are_refused_in_one_sentence() {
    let dir = scratch_dir("refused");
    let target = tiny_target(&dir);
    let out = dir.join("out");
    let jobs = dir.join("jobs");
    let jobs = jobs.to_str().unwrap();
    for (extra, wanted) in [
        (vec!["--slurm", jobs, "--task", "0"], "--slurm and --task"),
        (vec!["--slurm", jobs, "--dry-run"], "--slurm and --dry-run"),
        (vec!["--task", "0", "--dry-run"], "--task and --dry-run"),
        (
            vec!["--task", "5"],
            "--task 5 is out of range: tiny has 5 runs",
        ),
        (
            vec!["--slurm", &format!("{jobs}/a b")],
            "contains a space, quote, backslash, % or #",
        ),
    ] {
        let output = paper(&target, &out, &extra);
        let message = stderr(&output);
        assert_eq!(output.status.code(), Some(2), "{extra:?}: {message}");
        assert_eq!(message.trim().lines().count(), 1, "one sentence: {message}");
        assert!(message.contains(wanted), "{extra:?}: {message}");
    }
    assert!(
        !out.exists() && !Path::new(jobs).exists(),
        "nothing written"
    );
}

#[test]
fn the_tasks_run_one_by_one_then_the_report_reuses_them() {
    let dir = scratch_dir("tasks");
    let target = tiny_target(&dir);
    let (out, local) = (dir.join("out"), dir.join("local"));
    // Task 3 is the BAM's run 1: it alone is run, and no report is written.
    let output = paper(&target, &out, &["--task", "3"]);
    succeeded(&output, "--task 3");
    let bam = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect::<Vec<_>>();
    assert_eq!(bam.len(), 1, "{bam:?}");
    assert!(
        bam[0]
            .file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .starts_with("bam-")
    );
    assert!(bam[0].join("run-001/timeseries.csv").is_file());
    assert!(!bam[0].join("run-000").exists() && !bam[0].join("run-002").exists());
    assert!(!out.join("tiny.md").exists() && !out.join("tiny").exists());
    // Again: the finished run is kept.
    let output = paper(&target, &out, &["--task", "3"]);
    succeeded(&output, "--task 3 again");
    assert!(
        stderr(&output).contains("already done, kept"),
        "{}",
        stderr(&output)
    );
    for task in ["0", "1", "2", "4"] {
        succeeded(&paper(&target, &out, &["--task", task]), task);
    }
    let output = paper(&target, &out, &[]);
    succeeded(&output, "the report");
    assert_eq!(stderr(&output).matches("already done, kept").count(), 5);
    succeeded(&paper(&target, &local, &["--quiet"]), "the local run");
    same_as_local(&out, &local);
}

#[test]
fn the_scripts_name_absolute_paths_and_are_valid_shell() {
    let dir = scratch_dir("scripts");
    tiny_target(&dir);
    // Relative paths, from the scratch folder: the scripts must not depend on where they run.
    let output = common::command()
        .args([
            "paper",
            "tiny.toml",
            "--slurm",
            "jobs",
            "--out",
            "out",
            "--runs",
            "2",
        ])
        .current_dir(&dir)
        .output()
        .unwrap();
    succeeded(&output, "--slurm");
    let jobs = dir.join("jobs");
    let exe = std::fs::canonicalize(env!("CARGO_BIN_EXE_clump")).unwrap();
    let (exe, target, out) = (
        exe.to_str().unwrap(),
        dir.join("tiny.toml"),
        dir.join("out"),
    );
    let printed = stdout(&output);
    for file in ["runs.sbatch", "report.sbatch", "submit.sh"] {
        assert!(
            printed.contains(&format!("wrote {}: ", jobs.join(file).display())),
            "{printed}"
        );
        let check = Command::new("bash")
            .arg("-n")
            .arg(jobs.join(file))
            .output()
            .unwrap();
        succeeded(&check, &format!("bash -n {file}"));
    }
    assert!(
        printed.ends_with(&format!(
            "submit with: bash {}\n",
            jobs.join("submit.sh").display()
        )),
        "{printed}"
    );
    assert!(jobs.join("logs").is_dir());
    let command = format!(
        "exec {exe} paper {} --scale quick --out {} --seed 1 --runs 2",
        target.display(),
        out.display()
    );
    let runs = text(&jobs.join("runs.sbatch"));
    assert!(runs.contains("\n#SBATCH --array=0-3\n"), "{runs}");
    assert!(
        runs.contains(&format!("\n{command} --task \"$SLURM_ARRAY_TASK_ID\"\n")),
        "{runs}"
    );
    assert!(
        text(&jobs.join("report.sbatch")).ends_with(&format!("\n{command}\n")),
        "report.sbatch"
    );
    assert!(!out.exists(), "nothing ran");
}

/// A private single-node SLURM: munged, slurmctld and slurmd with their files in one folder,
/// stopped (and their jobs cancelled) when dropped, on failure too.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

/// The programs the test needs, as absolute paths (the daemons live in /usr/sbin, which a
/// user's PATH may lack), or the first one missing.
fn programs() -> Result<BTreeMap<&'static str, PathBuf>, &'static str> {
    let path = std::env::var("PATH").unwrap_or_default();
    let dirs: Vec<PathBuf> = std::env::split_paths(&path)
        .chain(["/usr/sbin", "/usr/bin", "/sbin", "/bin"].map(PathBuf::from))
        .collect();
    let mut found = BTreeMap::new();
    for name in [
        "munged",
        "slurmctld",
        "slurmd",
        "sbatch",
        "squeue",
        "sinfo",
        "scancel",
    ] {
        let path = dirs
            .iter()
            .map(|d| d.join(name))
            .find(|p| p.is_file())
            .ok_or(name)?;
        found.insert(name, path);
    }
    Ok(found)
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() == 0 }
}

/// A TCP port that nothing listens on now.
fn free_port(taken: &[u16]) -> u16 {
    loop {
        let listener = TcpListener::bind("0.0.0.0:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        if !taken.contains(&port) {
            return port;
        }
    }
}

impl Cluster {
    fn start(programs: &BTreeMap<&'static str, PathBuf>) -> Self {
        // Under /tmp rather than the target folder: slurmd and munged make Unix sockets here,
        // whose paths must stay short (108 bytes).
        let dir = PathBuf::from(format!("/tmp/clump-slurm-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for sub in ["", "state", "spool"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        use std::os::unix::fs::PermissionsExt as _;
        // munged wants its socket's folder searchable by all and its key readable by itself.
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let mut key = vec![0u8; 1024];
        use std::io::Read as _;
        std::fs::File::open("/dev/urandom")
            .unwrap()
            .read_exact(&mut key)
            .unwrap();
        let key_file = dir.join("munge.key");
        std::fs::write(&key_file, key).unwrap();
        std::fs::set_permissions(&key_file, std::fs::Permissions::from_mode(0o600)).unwrap();

        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .map(|h| h.trim().split('.').next().unwrap_or("").to_string())
            .unwrap_or_default();
        assert!(!host.is_empty(), "this machine has no hostname");
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let ctld_port = free_port(&[]);
        let slurmd_port = free_port(&[ctld_port]);
        let d = dir.display();
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=clumptest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={ctld_port}
SlurmdPort={slurmd_port}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={d}/munge.socket
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerParameters=batch_sched_delay=0
MpiDefault=none
ReturnToService=2
SlurmdParameters=config_overrides
MailProg=/bin/true
NodeName={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN
PartitionName=clumptest Nodes={host} Default=YES MaxTime=INFINITE State=UP
"
            ),
        )
        .unwrap();
        let mut cluster = Cluster {
            dir: dir.clone(),
            conf,
            daemons: Vec::new(),
        };
        cluster.daemon(
            "munged",
            Command::new(&programs["munged"]).args([
                "--foreground",
                &format!("--socket={d}/munge.socket"),
                &format!("--key-file={d}/munge.key"),
                &format!("--log-file={d}/munged.log"),
                &format!("--pid-file={d}/munged.pid"),
                &format!("--seed-file={d}/munged.seed"),
            ]),
        );
        cluster.wait_for("munged's socket", Duration::from_secs(20), |c| {
            c.dir.join("munge.socket").exists()
        });
        let mut ctld = Command::new(&programs["slurmctld"]);
        ctld.args(["-D", "-i"]);
        cluster.daemon("slurmctld", &mut ctld);
        let mut slurmd = Command::new(&programs["slurmd"]);
        slurmd.arg("-D");
        cluster.daemon("slurmd", &mut slurmd);
        let sinfo = programs["sinfo"].clone();
        cluster.wait_for("the node to be idle", Duration::from_secs(60), |c| {
            let o = c.command(&sinfo).args(["-h", "-N", "-o", "%T"]).output();
            o.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        cluster
    }

    /// `program` with this cluster's configuration.
    fn command(&self, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut command = Command::new(program);
        command.env("SLURM_CONF", &self.conf);
        command
    }

    fn daemon(&mut self, name: &'static str, command: &mut Command) {
        let log = std::fs::File::create(self.dir.join(format!("{name}.out"))).unwrap();
        let child = command
            .env("SLURM_CONF", &self.conf)
            .stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("{name} does not start: {e}"));
        self.daemons.push((name, child));
    }

    /// Waits until `ready`, failing with the daemons' logs if one has exited or `timeout`
    /// has passed.
    fn wait_for(&mut self, what: &str, timeout: Duration, ready: impl Fn(&Self) -> bool) {
        let started = Instant::now();
        while !ready(self) {
            let exited = self
                .daemons
                .iter_mut()
                .find_map(|(name, child)| Some((*name, child.try_wait().unwrap()?)));
            if let Some((name, status)) = exited {
                panic!("{name} exited ({status}) before {what}:\n{}", self.logs());
            }
            assert!(
                started.elapsed() < timeout,
                "no {what} after {timeout:?}:\n{}",
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// The end of each daemon's output and log, for failure messages.
    fn logs(&self) -> String {
        let mut s = String::new();
        for file in [
            "munged.out",
            "munged.log",
            "slurmctld.out",
            "slurmctld.log",
            "slurmd.out",
            "slurmd.log",
        ] {
            let text = std::fs::read_to_string(self.dir.join(file)).unwrap_or_default();
            let lines: Vec<&str> = text.lines().collect();
            let tail = lines[lines.len().saturating_sub(15)..].join("\n");
            s.push_str(&format!("--- {file}\n{tail}\n"));
        }
        s
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Cancel what is left (the cluster is ours alone), give the jobs a moment to go, then
        // stop the daemons: TERM, and KILL whatever still runs after ten seconds.
        if let Ok(programs) = programs() {
            let _ = self
                .command(&programs["scancel"])
                .args(["--full", "--user", "root"])
                .output();
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(10) {
                let left = self.command(&programs["squeue"]).args(["-h"]).output();
                if !left.is_ok_and(|o| o.status.success() && o.stdout.is_empty()) {
                    std::thread::sleep(Duration::from_millis(200));
                } else {
                    break;
                }
            }
        }
        for (_, child) in self.daemons.iter().rev() {
            // SAFETY: kill(2) with a child's pid, which is not reaped before the wait below.
            unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
        }
        let started = Instant::now();
        for (_, child) in self.daemons.iter_mut().rev() {
            while child.try_wait().ok().flatten().is_none()
                && started.elapsed() < Duration::from_secs(10)
            {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
        if std::thread::panicking() {
            eprintln!(
                "the SLURM daemons' files are kept in {}",
                self.dir.display()
            );
        } else {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

#[test]
fn a_target_submitted_to_slurm_gives_the_runs_and_report_of_a_local_run() {
    const TEST: &str = "a_target_submitted_to_slurm_gives_the_runs_and_report_of_a_local_run";
    let programs = match programs() {
        Ok(p) => p,
        Err(missing) => {
            return common::skip(TEST, &format!("{missing} is not installed"), SLURM_PACKAGES);
        }
    };
    if !is_root() {
        return common::skip(
            TEST,
            "it must run as root (slurmd starts the jobs as their user, here root)",
            SLURM_PACKAGES,
        );
    }
    let started = Instant::now();
    let cluster = Cluster::start(&programs);
    let up = started.elapsed();

    let dir = scratch_dir("submitted");
    let target = tiny_target(&dir);
    let (out, jobs, local) = (dir.join("out"), dir.join("jobs"), dir.join("local"));
    let output = paper(&target, &out, &["--slurm", jobs.to_str().unwrap()]);
    succeeded(&output, "--slurm");
    let submit = jobs.join("submit.sh");
    assert!(
        stdout(&output).contains(&format!("submit with: bash {}", submit.display())),
        "{}",
        stdout(&output)
    );
    let output = cluster.command("bash").arg(&submit).output().unwrap();
    succeeded(&output, "submit.sh");
    let said = stdout(&output);
    let array = said
        .strip_prefix("runs: job array ")
        .and_then(|s| s.split_whitespace().next())
        .unwrap_or_else(|| panic!("no job id in: {said}"))
        .to_string();

    // Wait for the queue to empty, and fail at once if a task failed: the report then waits
    // for ever (DependencyNeverSatisfied).
    let submitted = Instant::now();
    let squeue = programs["squeue"].clone();
    let md = out.join("tiny.md");
    let jobs_logs = jobs.join("logs");
    let logs = |c: &Cluster| {
        let mut s = c.logs();
        for entry in std::fs::read_dir(&jobs_logs).into_iter().flatten() {
            let path = entry.unwrap().path();
            s.push_str(&format!("--- {}\n{}\n", path.display(), text(&path)));
        }
        s
    };
    loop {
        let queue = cluster
            .command(&squeue)
            .args(["-h", "-o", "%i %T %r"])
            .output()
            .unwrap();
        let queue = stdout(&queue);
        if queue.contains("DependencyNeverSatisfied") {
            panic!("a task of the array failed:\n{queue}\n{}", logs(&cluster));
        }
        if queue.trim().is_empty() {
            break;
        }
        if submitted.elapsed() > Duration::from_secs(300) {
            panic!(
                "the jobs did not finish in 5 minutes:\n{queue}\n{}",
                logs(&cluster)
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let ran = submitted.elapsed();
    assert!(md.is_file(), "no report:\n{}", logs(&cluster));
    // The jobs are done: stop the daemons before the local run.
    drop(cluster);

    // Each task ran its run (its log says so); the report job ran none and kept all five.
    for task in 0..5 {
        let log = text(&jobs_logs.join(format!("{array}_{task}.out")));
        assert!(log.contains(&format!("task {task} of 5: ")), "{log}");
        assert!(!log.contains("already done"), "{log}");
    }
    let report_log = std::fs::read_dir(&jobs_logs)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.file_name()
                .unwrap()
                .to_str()
                .unwrap()
                .starts_with("report-")
        })
        .expect("the report job's log");
    let report_log = text(&report_log);
    assert_eq!(
        report_log.matches("already done, kept").count(),
        5,
        "{report_log}"
    );

    let output = paper(&target, &local, &["--quiet"]);
    succeeded(&output, "the local clump paper");
    same_as_local(&out, &local);
    eprintln!(
        "SLURM up in {:.1} s; the array and the report ran in {:.1} s",
        up.as_secs_f64(),
        ran.as_secs_f64()
    );
}
