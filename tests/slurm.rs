//! A single-node Slurm cluster on localhost for the tests of the Slurm backend, started
//! from Debian's `slurm-wlm` and `munge` without systemd, everything in a scratch
//! directory of its own: a MUNGE daemon on its own socket (as the `munge` user), then
//! `slurmctld` and `slurmd` as root on free ports, with a `slurm.conf` of a unique cluster
//! name (`SlurmUser=root`, `proctrack/linuxproc`, `task/none`, `select/cons_tres` with
//! `CR_CPU`, the node's CPUs and half its memory, a scheduler pass every second, a
//! requeue delay of 5 s, `jobcomp/filetxt` for the jobs' exit codes without a database,
//! and `MaxArraySize=2`, so that a batch of three runs is split into two arrays).
//! [`Cluster`] stops it when dropped, whatever the test did: its jobs are cancelled, then
//! the daemons are ended by their pid files.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use crate::{unique, Scratch};

/// The programs the cluster needs, in the order they are looked for.
const PROGRAMS: [&str; 9] = [
    "munged",
    "mungekey",
    "runuser",
    "slurmctld",
    "slurmd",
    "sbatch",
    "squeue",
    "scontrol",
    "scancel",
];

/// Where `program` is: on `PATH`, or in the system directories a root shell has there.
pub fn find(program: &str) -> Option<PathBuf> {
    let path = std::env::var("PATH").unwrap_or_default();
    let found = path
        .split(':')
        .chain(["/usr/sbin", "/sbin", "/usr/bin", "/bin"])
        .map(|d| Path::new(d).join(program))
        .find(|p| p.is_file());
    found
}

/// Why the cluster cannot be started here, if it cannot: a missing program, or not root.
pub fn unavailable() -> Option<String> {
    let missing: Vec<&str> = PROGRAMS
        .iter()
        .copied()
        .filter(|p| find(p).is_none())
        .collect();
    if !missing.is_empty() {
        return Some(format!(
            "{} not found (install them with `apt-get install -y slurm-wlm munge`, as .ci/run does)",
            missing.join(", ")
        ));
    }
    let uid = Command::new("id").arg("-u").output().ok();
    if uid.is_none_or(|o| String::from_utf8_lossy(&o.stdout).trim() != "0") {
        return Some(
            "the daemons run as root (SlurmUser=root) and MUNGE as `munge`: run as root".into(),
        );
    }
    None
}

/// A free TCP port on localhost (bound and released; the daemons take it at once).
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// Half the machine's memory in MB, the node's `RealMemory`.
fn half_memory_mb() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|k| k.parse::<u64>().ok())
        })
        .map_or(1000, |kib| kib / 2048)
}

/// A running single-node cluster.
pub struct Cluster {
    /// Its scratch directory: configuration, state, spool, logs, MUNGE's socket.
    pub dir: Scratch,
    /// Its `slurm.conf`, for `SLURM_CONF`.
    pub conf: PathBuf,
    /// How long the start took.
    pub started_in: Duration,
}

impl Cluster {
    /// Starts the daemons and waits until the node is idle (at most 30 s).
    pub fn start() -> Cluster {
        let t = Instant::now();
        let dir = Scratch::new("slurm");
        let mut cluster = Cluster {
            conf: dir.join("slurm.conf"),
            dir,
            started_in: Duration::ZERO,
        };
        let d = cluster.dir.0.clone();
        let munge = d.join("munge");
        for sub in ["state", "spool", "log"] {
            std::fs::create_dir_all(d.join(sub)).expect("cluster directories");
        }
        std::fs::create_dir_all(&munge).expect("munge directory");
        // The directory of the socket must be searchable by all; munged refuses it otherwise.
        run(Command::new("chmod").arg("755").arg(&d).arg(&munge));
        let key = munge.join("munge.key");
        run(Command::new(find("mungekey").expect("mungekey"))
            .arg("--create")
            .arg(format!("--keyfile={}", key.display())));
        run(Command::new("chown")
            .arg("-R")
            .arg("munge:munge")
            .arg(&munge));
        run(Command::new(find("runuser").expect("runuser"))
            .args(["-u", "munge", "--"])
            .arg(find("munged").expect("munged"))
            .arg(format!("--socket={}", munge.join("munge.sock").display()))
            .arg(format!("--key-file={}", key.display()))
            .arg(format!("--pid-file={}", munge.join("munged.pid").display()))
            .arg(format!("--log-file={}", munge.join("munged.log").display()))
            .arg(format!(
                "--seed-file={}",
                munge.join("munged.seed").display()
            )));
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let conf = format!(
            "ClusterName={name}\n\
             SlurmctldHost=localhost\n\
             SlurmctldPort={ctld}\n\
             SlurmdPort={slurmd}\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             CredType=cred/munge\n\
             AuthInfo=socket={socket},cred_expire=5\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU\n\
             MpiDefault=none\n\
             SwitchType=switch/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             JobCompType=jobcomp/filetxt\n\
             JobCompLoc={d}/log/jobcomp.txt\n\
             SchedulerParameters=sched_interval=1,batch_sched_delay=0\n\
             MaxArraySize=2\n\
             SlurmctldPidFile={d}/state/slurmctld.pid\n\
             SlurmdPidFile={d}/state/slurmd.pid\n\
             SlurmdSpoolDir={d}/spool\n\
             StateSaveLocation={d}/state\n\
             SlurmctldLogFile={d}/log/slurmctld.log\n\
             SlurmdLogFile={d}/log/slurmd.log\n\
             ReturnToService=2\n\
             KillWait=5\n\
             NodeName=localhost CPUs={cpus} RealMemory={mem} State=UNKNOWN\n\
             PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP\n",
            name = unique("chimney").replace('-', "_"),
            ctld = free_port(),
            slurmd = free_port(),
            socket = munge.join("munge.sock").display(),
            d = d.display(),
            mem = half_memory_mb(),
        );
        std::fs::write(&cluster.conf, conf).expect("slurm.conf");
        run(cluster.command("slurmctld").arg("-i"));
        run(cluster.command("slurmd").args(["-N", "localhost"]));
        let idle = cluster.wait_for(Duration::from_secs(30), |c| {
            let o = c.command("sinfo").args(["-h", "-o", "%t"]).output().ok();
            o.is_some_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        assert!(
            idle,
            "the Slurm node did not become idle within 30 s; logs in {}",
            d.join("log").display()
        );
        cluster.started_in = t.elapsed();
        cluster
    }

    /// A command of the cluster's (`sbatch`, `squeue`, …, or `lbm-service` calling them),
    /// with `SLURM_CONF` set to its configuration.
    pub fn command(&self, program: &str) -> Command {
        let path = find(program).unwrap_or_else(|| PathBuf::from(program));
        let mut c = Command::new(path);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// The same for a program given by path.
    pub fn with_conf(&self, mut c: Command) -> Command {
        c.env("SLURM_CONF", &self.conf);
        c
    }

    /// Polls `done` every 200 ms for at most `limit`; whether it became true.
    pub fn wait_for(&self, limit: Duration, done: impl Fn(&Cluster) -> bool) -> bool {
        let t = Instant::now();
        while t.elapsed() < limit {
            if done(self) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
        false
    }

    /// The job completion log (`jobcomp/filetxt`): a line per ended job.
    pub fn completions(&self) -> String {
        std::fs::read_to_string(self.dir.join("log/jobcomp.txt")).unwrap_or_default()
    }

    /// Whether the queue is empty.
    pub fn queue_empty(&self) -> bool {
        self.command("squeue")
            .args(["-h", "-o", "%i"])
            .output()
            .is_ok_and(|o| o.status.success() && o.stdout.is_empty())
    }
}

/// Runs a start-up command, failing the test with its output if it fails.
fn run(c: &mut Command) {
    let o = c
        .output()
        .unwrap_or_else(|e| panic!("cannot run {c:?}: {e}"));
    assert!(
        o.status.success(),
        "{c:?} failed ({}): {}{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Ends the process whose pid `file` holds: SIGTERM, then SIGKILL after 5 s.
fn stop(file: &Path) {
    let Some(pid) = std::fs::read_to_string(file)
        .ok()
        .and_then(|t| t.trim().parse::<u32>().ok())
    else {
        return;
    };
    let pid = pid.to_string();
    let _ = Command::new("kill").args(["-TERM", &pid]).status();
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(5) {
        let alive = Command::new("kill")
            .args(["-0", &pid])
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !alive {
            return;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = Command::new("kill").args(["-KILL", &pid]).status();
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Jobs first, so that no step daemon outlives slurmd; then the daemons.
        let _ = self.command("scancel").args(["--user", "root"]).status();
        self.wait_for(Duration::from_secs(15), Cluster::queue_empty);
        let d = self.dir.0.clone();
        stop(&d.join("state/slurmd.pid"));
        stop(&d.join("state/slurmctld.pid"));
        stop(&d.join("munge/munged.pid"));
    }
}
