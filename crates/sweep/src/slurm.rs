//! A sweep as a Slurm job array: one task per point, each running
//! `carve sweep-point DIR INDEX` on a filesystem the nodes share (`docs/cluster.md`).
//!
//! Per-task time and memory are estimated from the scenarios ([`estimate`]) unless given:
//! the run's steps (duration / time step) times a cost per step (per particle on the DEM
//! bed, plus the bed's settling when it is not cached), with a safety factor.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use crate::error::SweepError;
use crate::resolve::{Plan, Point};
use crate::run::{write_atomic, PointStatus};

/// Wall time of one linear-spring step on one core, s. Measured here: R600 (1.2 s at
/// 1e-4 s, 12,000 steps) in 1.13 s with the dev profile, 94 µs a step; the release
/// build is faster. [`TIME_FACTOR`] comes on top.
pub const SPRING_S_PER_STEP: f64 = 1e-4;
/// Wall time of one DEM step per particle on one core, s. Measured here: the reduced
/// R600 bed (`scenarios/paper/r600-dem-quick.ron`, 3,150 particles, 85,000 steps of
/// 1e-5 s) in 31.8 s on two shared cores with the dev profile, 1.2e-7 s per
/// particle-step, sleeping particles included; 5e-7 leaves room for an awake bed on one
/// core.
pub const DEM_S_PER_PARTICLE_STEP: f64 = 5e-7;
/// Safety factor on the estimated time.
pub const TIME_FACTOR: f64 = 3.0;
/// The shortest time asked for, s (start-up, file system, a slow node).
pub const MIN_TIME_S: u64 = 600;
/// Memory of a run without its particles and samples, MiB (the spring R600 run peaks
/// at 6.8 MB resident; the rest is room for the allocator and the node).
pub const BASE_MEM_MIB: u64 = 256;
/// Memory per DEM particle (state, neighbour lists, the cached bed), KiB (the reduced
/// bed above peaks at 15.5 MB resident for 3,150 particles, about 3 KiB each).
pub const MEM_KIB_PER_PARTICLE: u64 = 4;
/// Memory per output sample (kept in memory until the run ends), KiB.
pub const MEM_KIB_PER_SAMPLE: u64 = 2;

/// Time and memory a task asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Estimate {
    /// Wall time, s.
    pub time_s: u64,
    /// Memory, MiB.
    pub mem_mib: u64,
}

/// The estimate for one point on `cpus` cores (the DEM solver uses them; the spring
/// model does not).
pub fn estimate(point: &Point, cpus: usize) -> Estimate {
    let run_s = if point.particles > 0 {
        let steps = (point.steps + point.settle_steps) as f64;
        steps * point.particles as f64 * DEM_S_PER_PARTICLE_STEP / cpus.max(1) as f64
    } else {
        point.steps as f64 * SPRING_S_PER_STEP
    };
    let time_s = ((run_s * TIME_FACTOR).ceil() as u64).max(MIN_TIME_S);
    let mem_kib =
        point.particles as u64 * MEM_KIB_PER_PARTICLE + point.samples * MEM_KIB_PER_SAMPLE;
    Estimate {
        time_s,
        mem_mib: BASE_MEM_MIB + mem_kib.div_ceil(1024),
    }
}

/// The largest estimate over the plan's points (one array, one request per task).
pub fn estimate_plan(plan: &Plan, cpus: usize) -> Estimate {
    plan.points.iter().map(|p| estimate(p, cpus)).fold(
        Estimate {
            time_s: MIN_TIME_S,
            mem_mib: BASE_MEM_MIB,
        },
        |a, b| Estimate {
            time_s: a.time_s.max(b.time_s),
            mem_mib: a.mem_mib.max(b.mem_mib),
        },
    )
}

/// Seconds as Slurm's `D-HH:MM:SS`, rounded up to whole minutes.
pub fn format_time(s: u64) -> String {
    let m = s.div_ceil(60);
    let (d, h, m) = (m / 1440, (m / 60) % 24, m % 60);
    if d > 0 {
        format!("{d}-{h:02}:{m:02}:00")
    } else {
        format!("{h:02}:{m:02}:00")
    }
}

/// Checks a `--time` value: minutes, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM` or
/// `D-HH:MM:SS` (Slurm's forms).
pub fn check_time(t: &str) -> Result<(), SweepError> {
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    let num = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit());
    let parts: Vec<&str> = rest.split(':').collect();
    let ok = days.is_none_or(num) && parts.iter().all(|p| num(p)) && parts.len() <= 3;
    if ok {
        Ok(())
    } else {
        Err(SweepError::SlurmOption {
            option: "time".into(),
            value: t.into(),
            reason: "Slurm takes minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS".into(),
        })
    }
}

/// Checks a `--mem` value: a whole number with an optional unit K, M, G or T (MiB when
/// none, as Slurm reads it).
pub fn check_mem(m: &str) -> Result<(), SweepError> {
    let digits = m.trim_end_matches(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't']);
    let unit_len = m.len() - digits.len();
    if !digits.is_empty() && digits.chars().all(|c| c.is_ascii_digit()) && unit_len <= 1 {
        Ok(())
    } else {
        Err(SweepError::SlurmOption {
            option: "mem".into(),
            value: m.into(),
            reason: "Slurm takes a whole number with an optional unit K, M, G or T (e.g. 2G)"
                .into(),
        })
    }
}

/// The first `name` on the PATH, if any.
pub fn find_program(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|f| f.is_file())
}

/// Point indices as a job array's index list: runs joined, e.g. `0-3,5,7-9`.
pub fn array_spec(indices: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < indices.len() {
        let mut j = i;
        while j + 1 < indices.len() && indices[j + 1] == indices[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", indices[i], indices[j])
        } else {
            indices[i].to_string()
        });
        i = j + 1;
    }
    parts.join(",")
}

/// What a job array asks for and runs.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// Partition (`--partition`); default the cluster's.
    pub partition: Option<String>,
    /// Time per task, Slurm's format; default [`estimate_plan`]'s.
    pub time: Option<String>,
    /// Memory per task, Slurm's format; default [`estimate_plan`]'s.
    pub mem: Option<String>,
    /// Cores per task (`--cpus-per-task`; the DEM solver's threads).
    pub cpus_per_task: usize,
    /// The carve binary the tasks run (on the shared filesystem).
    pub carve: PathBuf,
    /// The tasks' working directory (`--chdir`; the DEM bed cache `.carve/beds` is
    /// relative to it).
    pub workdir: PathBuf,
}

fn absolute(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| {
        std::env::current_dir()
            .map(|d| d.join(p))
            .unwrap_or_else(|_| p.to_path_buf())
    })
}

/// Writes `out/sweep.sbatch`, a job array over `indices` (the unfinished points) of the
/// plan already written into `out`; returns its path. Logs go to `out/slurm/%A_%a.out`.
pub fn write_script(
    plan: &Plan,
    out: &Path,
    indices: &[usize],
    opts: &SlurmOptions,
) -> Result<PathBuf, SweepError> {
    let out_abs = absolute(out);
    let logs = out_abs.join("slurm");
    std::fs::create_dir_all(&logs).map_err(|source| SweepError::Write {
        path: logs.clone(),
        source,
    })?;
    let est = estimate_plan(plan, opts.cpus_per_task);
    let time = opts.time.clone().unwrap_or_else(|| format_time(est.time_s));
    let mem = opts
        .mem
        .clone()
        .unwrap_or_else(|| format!("{}M", est.mem_mib));
    let name: String = plan
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let quote = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', "'\\''"));
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str(&format!(
        "# carve sweep `{}`: {} of {} points, one array task each (docs/cluster.md).\n",
        plan.name,
        indices.len(),
        plan.points.len()
    ));
    s.push_str(&format!(
        "# Estimated per task: {} s, {} MiB (from the scenarios' steps and particles).\n",
        est.time_s, est.mem_mib
    ));
    s.push_str(&format!("#SBATCH --job-name=carve-{name}\n"));
    s.push_str(&format!("#SBATCH --array={}\n", array_spec(indices)));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!(
        "#SBATCH --cpus-per-task={}\n",
        opts.cpus_per_task.max(1)
    ));
    s.push_str(&format!("#SBATCH --time={time}\n"));
    s.push_str(&format!("#SBATCH --mem={mem}\n"));
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    s.push_str(&format!("#SBATCH --output={}/%A_%a.out\n", logs.display()));
    s.push_str(&format!(
        "#SBATCH --chdir={}\n",
        absolute(&opts.workdir).display()
    ));
    s.push_str("export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n");
    s.push_str(&format!(
        "exec {} sweep-point {} \"$SLURM_ARRAY_TASK_ID\"\n",
        quote(&opts.carve),
        quote(&out_abs)
    ));
    let path = out.join("sweep.sbatch");
    write_atomic(&path, s.as_bytes())?;
    Ok(path)
}

fn run_cmd(program: &Path, args: &[&str]) -> Result<String, SweepError> {
    let command = format!("{} {}", program.display(), args.join(" "));
    let o = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| SweepError::Slurm {
            command: command.clone(),
            status: "not started".into(),
            stderr: e.to_string(),
        })?;
    if !o.status.success() {
        return Err(SweepError::Slurm {
            command,
            status: o.status.to_string(),
            stderr: String::from_utf8_lossy(&o.stderr).trim().to_string(),
        });
    }
    Ok(String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// Submits `script` with `sbatch --parsable` (one call: the whole array or nothing);
/// returns the job id, also written to `out/slurm/job_id`.
pub fn submit(script: &Path, out: &Path) -> Result<String, SweepError> {
    let sbatch = find_program("sbatch").ok_or(SweepError::NoSlurm {
        program: "sbatch".into(),
    })?;
    let script = absolute(script);
    let text = run_cmd(&sbatch, &["--parsable", &script.display().to_string()])?;
    let job = text.split(';').next().unwrap_or("").trim().to_string();
    write_atomic(
        &out.join("slurm").join("job_id"),
        format!("{job}\n").as_bytes(),
    )?;
    Ok(job)
}

/// Waits until every point of `plan` in `out` is finished or failed, or the job has
/// left the queue (`squeue`), polling every `poll`; gives up after `timeout`.
/// `on_poll` gets the number of points still pending.
pub fn wait(
    plan: &Plan,
    out: &Path,
    job: &str,
    poll: Duration,
    timeout: Option<Duration>,
    on_poll: &mut dyn FnMut(usize),
) -> Result<(), SweepError> {
    let started = Instant::now();
    let squeue = find_program("squeue");
    loop {
        let pending = plan
            .points
            .iter()
            .filter(|p| PointStatus::of(out, &p.id) == PointStatus::Pending)
            .count();
        on_poll(pending);
        if pending == 0 {
            return Ok(());
        }
        if let Some(sq) = &squeue {
            // An empty listing: the array's tasks have all left the queue.
            if let Ok(list) = run_cmd(sq, &["-h", "-j", job, "-o", "%i"]) {
                if list.is_empty() {
                    return Ok(());
                }
            }
        }
        if let Some(t) = timeout {
            if started.elapsed() > t {
                return Err(SweepError::WaitTimeout {
                    job: job.into(),
                    waited_s: started.elapsed().as_secs(),
                    pending,
                });
            }
        }
        std::thread::sleep(poll);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs() {
        assert_eq!(array_spec(&[0, 1, 2, 3]), "0-3");
        assert_eq!(array_spec(&[0, 2, 3, 5, 7, 8, 9]), "0,2-3,5,7-9");
        assert_eq!(array_spec(&[4]), "4");
    }

    #[test]
    fn times_and_memory() {
        assert_eq!(format_time(600), "00:10:00");
        assert_eq!(format_time(601), "00:11:00");
        assert_eq!(format_time(90_000), "1-01:00:00");
        for ok in ["30", "10:00", "01:00:00", "1-00", "2-12:00:00"] {
            assert!(check_time(ok).is_ok(), "{ok}");
        }
        for bad in ["", "1h", "1:2:3:4", "a-01"] {
            assert!(check_time(bad).is_err(), "{bad}");
        }
        for ok in ["512", "512M", "2G"] {
            assert!(check_mem(ok).is_ok(), "{ok}");
        }
        for bad in ["", "2GB", "lots", "1.5G"] {
            assert!(check_mem(bad).is_err(), "{bad}");
        }
    }
}
