//! The SLURM engine's side of a batch: the job-array script, `sbatch`, and what `squeue` /
//! `sacct` say about the tasks. SLURM does the scheduling; ekfsi only writes the script and
//! reads the queue.
//!
//! One array task per member: task `k` runs member line `k + 1` of `members.txt` as
//! `ekfsi run scenes/<member>.toml --out <member>`, with `--resume` when the member folder
//! holds a checkpoint (a requeued or interrupted member continues; any other starts over with
//! `--force`). The task's output goes to `logs/<member>.log`, ended by `ekfsi exit <code>`;
//! SLURM's own messages (time limit, memory, cancel) to `logs/slurm-<job>_<task>.out`.

use crate::commands::members::TaskState;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// File name of the job-array script inside a batch folder.
pub const SCRIPT_FILE: &str = "slurm_array.sh";
/// Folder of the task logs inside a batch folder.
pub const LOG_DIR: &str = "logs";

/// Options passed through to `#SBATCH` lines.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (SLURM's format: minutes, `HH:MM:SS`, `D-HH:MM:SS`).
    pub time_limit: Option<String>,
    /// `--mem` (SLURM's format: `4G`, `500M`).
    pub mem: Option<String>,
    /// `--cpus-per-task` (default 1: a member runs on one core, as the local engine runs them).
    pub cpus_per_task: Option<u32>,
    /// `--requeue`: SLURM may requeue a preempted or failed-node task (it then resumes).
    pub requeue: bool,
    /// Extra `#SBATCH` lines (with or without the `#SBATCH` prefix), e.g. `--account=abc`.
    pub extra: Vec<String>,
}

impl SlurmOptions {
    /// Checks the values can be written as `#SBATCH` lines; the message names the option.
    pub fn check(&self) -> Result<(), String> {
        let fields = [
            ("--partition", self.partition.as_deref()),
            ("--time-limit", self.time_limit.as_deref()),
            ("--mem", self.mem.as_deref()),
        ];
        for (name, v) in fields {
            if let Some(v) = v {
                if v.trim().is_empty() || v.chars().any(|c| c.is_whitespace()) {
                    return Err(format!(
                        "{name} '{v}': give one word without spaces (it becomes an #SBATCH line)"
                    ));
                }
            }
        }
        if self.cpus_per_task == Some(0) {
            return Err("--cpus-per-task 0: give at least 1".into());
        }
        for l in &self.extra {
            if l.contains('\n') || l.trim().is_empty() {
                return Err(format!(
                    "--sbatch-line '{l}': give one non-empty line, e.g. --sbatch-line '--account=abc'"
                ));
            }
        }
        Ok(())
    }
}

/// Characters a batch folder path may not hold for the SLURM engine: `%` is a pattern in
/// `#SBATCH --output`, and the script quotes nothing else.
pub fn check_folder_path(dir: &Path) -> Result<(), String> {
    let s = dir.to_string_lossy();
    if let Some(c) = s
        .chars()
        .find(|c| c.is_whitespace() || matches!(c, '%' | '\'' | '"' | '$' | '`' | '\\'))
    {
        return Err(format!(
            "--out '{s}': the SLURM engine needs a folder path without '{c}' (it goes into #SBATCH --output and the job script); choose another --out"
        ));
    }
    Ok(())
}

/// The job-array script for `n` members of batch folder `dir` (absolute), running `ekfsi`.
pub fn script(dir: &Path, n: usize, job_name: &str, ekfsi: &Path, o: &SlurmOptions) -> String {
    let d = dir.display();
    let mut s = String::from("#!/bin/bash\n");
    s += &format!("#SBATCH --job-name={job_name}\n");
    s += &format!("#SBATCH --array=0-{}\n", n.saturating_sub(1));
    s += &format!("#SBATCH --output={d}/{LOG_DIR}/slurm-%A_%a.out\n");
    s += &format!("#SBATCH --cpus-per-task={}\n", o.cpus_per_task.unwrap_or(1));
    if let Some(p) = &o.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(t) = &o.time_limit {
        s += &format!("#SBATCH --time={t}\n");
    }
    if let Some(m) = &o.mem {
        s += &format!("#SBATCH --mem={m}\n");
    }
    if o.requeue {
        s += "#SBATCH --requeue\n";
    }
    for l in &o.extra {
        let l = l.trim();
        match l.strip_prefix("#SBATCH") {
            Some(rest) => s += &format!("#SBATCH {}\n", rest.trim()),
            None => s += &format!("#SBATCH {l}\n"),
        }
    }
    s += &format!(
        r#"#
# ekfsi job array: one task per member of {d}/members.txt.
# Written by ekfsi {version}; submitted with `sbatch {d}/{SCRIPT_FILE}` (unless --dry-run).
# Collect with `ekfsi collect {d}`; `ekfsi collect {d} --retry-failed` resubmits failed members.
# Site set-up (module load ..., environment) goes here, after the #SBATCH lines.
set -u
dir={d}
ekfsi="${{EKFSI:-{exe}}}"
task="${{SLURM_ARRAY_TASK_ID:?not an array task: submit with sbatch (or set SLURM_ARRAY_TASK_ID)}}"
member="$(sed -n "$((task + 1))p" "$dir/members.txt")"
if [ -z "$member" ]; then
    echo "error: array task $task has no member in $dir/members.txt" >&2
    exit 2
fi
log="$dir/{LOG_DIR}/$member.log"
# A member whose folder holds a checkpoint (preempted and requeued, or interrupted) resumes
# from it; any other starts over.
if [ -f "$dir/$member/checkpoint.bin" ]; then mode=--resume; else mode=--force; fi
echo "ekfsi task $task member $member job ${{SLURM_ARRAY_JOB_ID:-none}}_$task restart ${{SLURM_RESTART_COUNT:-0}} host $(hostname) $mode" >> "$log"
"$ekfsi" run "$dir/scenes/$member.toml" --out "$dir/$member" $mode --quiet >> "$log" 2>&1
code=$?
echo "ekfsi exit $code" >> "$log"
exit $code
"#,
        version = env!("CARGO_PKG_VERSION"),
        exe = ekfsi.display(),
    );
    s
}

/// A program on PATH.
pub fn on_path(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(program))
        .find(|p| p.is_file())
}

/// Submits `script` (optionally only array tasks `tasks`); returns the job id, or sbatch's
/// error in one line.
pub fn submit(script: &Path, tasks: Option<&[usize]>) -> Result<String, String> {
    let mut cmd = Command::new("sbatch");
    cmd.arg("--parsable");
    if let Some(t) = tasks {
        let list: Vec<String> = t.iter().map(|k| k.to_string()).collect();
        cmd.arg(format!("--array={}", list.join(",")));
    }
    cmd.arg(script);
    let out = cmd
        .output()
        .map_err(|e| format!("cannot run sbatch: {e}"))?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        let lines: Vec<&str> = stderr
            .lines()
            .map(|l| l.trim().trim_start_matches("sbatch: error: ").trim())
            .filter(|l| !l.is_empty())
            .collect();
        return Err(format!(
            "sbatch: {}",
            if lines.is_empty() {
                format!("exit {:?} with no message", out.status.code())
            } else {
                lines.join("; ")
            }
        ));
    }
    // --parsable: "jobid" or "jobid;cluster".
    let id = stdout
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| !l.is_empty())
        .and_then(|l| l.split(';').next())
        .unwrap_or("")
        .to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(format!("sbatch printed no job id ('{}')", stdout.trim()));
    }
    Ok(id)
}

/// Live array tasks of `script` as squeue lists them (`squeue -h -r -o %F|%K|%T|%o`), by task
/// index; `None` when squeue cannot be asked.
pub fn live_tasks(script: &Path) -> Option<HashMap<usize, TaskState>> {
    let mut cmd = Command::new("squeue");
    cmd.args(["-h", "-r", "-o", "%F|%K|%T|%o"]);
    // Only this user's jobs (a cluster's whole queue can be long): squeue takes the uid.
    let uid = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .and_then(|l| l.split_whitespace().nth(1).map(str::to_string))
        });
    if let Some(uid) = uid {
        cmd.args(["-u", &uid]);
    }
    let out = cmd.output().ok()?;
    if !out.status.success() {
        return None;
    }
    Some(parse_squeue(&String::from_utf8_lossy(&out.stdout), script))
}

/// Parses `squeue -h -r -o %F|%K|%T|%o` lines, keeping those whose command is `script` (the
/// same file, however the path was written).
pub fn parse_squeue(text: &str, script: &Path) -> HashMap<usize, TaskState> {
    let real = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let want = real(script);
    let name = script.file_name();
    let mut m = HashMap::new();
    for l in text.lines() {
        let f: Vec<&str> = l.trim().splitn(4, '|').collect();
        if f.len() != 4 {
            continue;
        }
        let cmd = Path::new(f[3].trim());
        if cmd.file_name() != name || (cmd != script && real(cmd) != want) {
            continue;
        }
        if let Ok(k) = f[1].trim().parse::<usize>() {
            m.insert(
                k,
                TaskState {
                    job: format!("{}_{k}", f[0].trim()),
                    state: f[2].trim().to_string(),
                },
            );
        }
    }
    m
}

/// Final states of the array tasks of `jobs` from sacct (`-X -n -P -o JobID,State`), by task
/// index, the latest job first wins; `None` when accounting is not available.
pub fn ended_tasks(jobs: &[String]) -> Option<HashMap<usize, TaskState>> {
    if jobs.is_empty() {
        return Some(HashMap::new());
    }
    let out = Command::new("sacct")
        .args(["-X", "-n", "-P", "-o", "JobID,State", "-j", &jobs.join(",")])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    Some(parse_sacct(&String::from_utf8_lossy(&out.stdout), jobs))
}

/// Parses `sacct -X -n -P -o JobID,State` lines (`1234_3|TIMEOUT`, `1234_[4-7]|PENDING`,
/// `1235_2|CANCELLED by 0`); a task of a later job in `jobs` overrides an earlier one.
pub fn parse_sacct(text: &str, jobs: &[String]) -> HashMap<usize, TaskState> {
    let mut by_job: Vec<(usize, usize, TaskState)> = Vec::new();
    for l in text.lines() {
        let f: Vec<&str> = l.trim().split('|').collect();
        if f.len() < 2 {
            continue;
        }
        let Some((job, task)) = f[0].split_once('_') else {
            continue;
        };
        let Some(order) = jobs.iter().position(|j| j == job) else {
            continue;
        };
        let Ok(k) = task.parse::<usize>() else {
            continue; // a pending range like [4-7]: squeue reports those
        };
        let state = f[1].split_whitespace().next().unwrap_or("").to_string();
        by_job.push((
            order,
            k,
            TaskState {
                job: f[0].to_string(),
                state,
            },
        ));
    }
    by_job.sort_by_key(|e| e.0);
    by_job.into_iter().map(|(_, k, s)| (k, s)).collect()
}

/// Job ids named by the task logs' headers (`... job 1234_3 ...`): jobs submitted by hand.
pub fn jobs_in_logs(log_dir: &Path) -> Vec<String> {
    let mut ids = Vec::new();
    let Ok(rd) = std::fs::read_dir(log_dir) else {
        return ids;
    };
    let mut names: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    for p in names {
        let name = p
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        // SLURM's own output files carry the job id in their names.
        if let Some(rest) = name.strip_prefix("slurm-") {
            if let Some((job, _)) = rest.split_once('_') {
                if job.chars().all(|c| c.is_ascii_digit()) && !ids.contains(&job.to_string()) {
                    ids.push(job.to_string());
                }
            }
        }
    }
    ids
}

/// SLURM's output file of the latest attempt of array task `task` in `log_dir`.
pub fn slurm_log_of(log_dir: &Path, task: usize) -> Option<PathBuf> {
    let suffix = format!("_{task}.out");
    std::fs::read_dir(log_dir)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .map(|n| {
                    let n = n.to_string_lossy();
                    n.starts_with("slurm-") && n.ends_with(&suffix)
                })
                .unwrap_or(false)
        })
        .max_by_key(|p| {
            std::fs::metadata(p)
                .and_then(|m| m.modified())
                .unwrap_or(std::time::SystemTime::UNIX_EPOCH)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn squeue_and_sacct_parsing() {
        let script = Path::new("/scratch/sw/slurm_array.sh");
        let sq = "41|0|RUNNING|/scratch/sw/slurm_array.sh\n41|3|PENDING|/scratch/sw/slurm_array.sh\n40|1|RUNNING|/other/slurm_array.sh\n";
        let m = parse_squeue(sq, script);
        assert_eq!(m.len(), 2);
        assert_eq!(m[&3].state, "PENDING");
        assert_eq!(m[&3].job, "41_3");
        let sa =
            "41_0|COMPLETED\n41_1|TIMEOUT\n41_[2-3]|PENDING\n42_1|CANCELLED by 0\n9_1|FAILED\n";
        let m = parse_sacct(sa, &["41".into(), "42".into()]);
        assert_eq!(m[&0].state, "COMPLETED");
        // The resubmission (job 42) wins for task 1.
        assert_eq!(m[&1].state, "CANCELLED");
        assert_eq!(m[&1].job, "42_1");
        assert!(!m.contains_key(&2));
    }

    #[test]
    fn script_has_the_options_and_one_task_per_member() {
        let o = SlurmOptions {
            partition: Some("short".into()),
            time_limit: Some("00:30:00".into()),
            mem: Some("2G".into()),
            cpus_per_task: Some(2),
            requeue: true,
            extra: vec!["--account=abc".into(), "#SBATCH --qos=low".into()],
        };
        o.check().unwrap();
        let s = script(
            Path::new("/scratch/sw"),
            4,
            "ekfsi-sweep",
            Path::new("/opt/ekfsi"),
            &o,
        );
        for l in [
            "#SBATCH --array=0-3\n",
            "#SBATCH --partition=short\n",
            "#SBATCH --time=00:30:00\n",
            "#SBATCH --mem=2G\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --requeue\n",
            "#SBATCH --account=abc\n",
            "#SBATCH --qos=low\n",
            "#SBATCH --output=/scratch/sw/logs/slurm-%A_%a.out\n",
            "ekfsi=\"${EKFSI:-/opt/ekfsi}\"\n",
        ] {
            assert!(s.contains(l), "missing {l:?} in\n{s}");
        }
        let bad = SlurmOptions {
            partition: Some("a b".into()),
            ..Default::default()
        };
        assert!(bad.check().unwrap_err().contains("--partition"));
        assert!(check_folder_path(Path::new("/x/my run")).is_err());
        assert!(check_folder_path(Path::new("/x/run%1")).is_err());
        assert!(check_folder_path(Path::new("/x/field_strength=5e3")).is_ok());
    }
}
