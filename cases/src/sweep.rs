//! `ekfsi sweep SCENE --vary key=v1,v2,...`: one member per value, run in parallel where cores
//! allow, one folder each plus `summary.csv`.

use crate::output::{atomic_write, FolderMode};
use crate::runner::{RunError, RunOptions};
use crate::scene::Scene;
use std::path::Path;

/// Parses `key=v1,v2,...`. Values are TOML literals (numbers, booleans, quoted strings) or bare
/// words (taken as strings).
pub fn parse_vary(vary: &str) -> Result<(String, Vec<String>), String> {
    let (key, values) = vary.split_once('=').ok_or_else(|| {
        format!("--vary '{vary}': expected key=v1,v2,... (e.g. solid.shear_modulus=12.5,25,50)")
    })?;
    let key = key.trim().to_string();
    if key.is_empty() {
        return Err(format!("--vary '{vary}': the key before '=' is empty"));
    }
    // Split on commas outside brackets so arrays like [1e-6,0.0] stay whole.
    let mut vals = Vec::new();
    let (mut depth, mut cur) = (0i32, String::new());
    for ch in values.chars() {
        match ch {
            '[' => depth += 1,
            ']' => depth -= 1,
            _ => {}
        }
        if ch == ',' && depth == 0 {
            vals.push(cur.trim().to_string());
            cur.clear();
        } else {
            cur.push(ch);
        }
    }
    vals.push(cur.trim().to_string());
    if vals.iter().any(|v| v.is_empty()) {
        return Err(format!("--vary '{vary}': empty value in the list"));
    }
    Ok((key, vals))
}

/// Folder name of a member.
pub fn member_folder(key: &str, value: &str) -> String {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    let v: String = value
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' || c == '+' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("{leaf}={v}")
}

/// Runs the sweep; returns the exit code.
pub fn sweep(
    base: &Scene,
    vary: &str,
    out: &Path,
    force: bool,
    jobs: Option<usize>,
    quiet: bool,
) -> i32 {
    let fail = |m: String| {
        eprintln!("error: {m}");
        crate::cli::EXIT_INPUT
    };
    let (key, values) = match parse_vary(vary) {
        Ok(kv) => kv,
        Err(e) => return fail(e),
    };
    let mut members = Vec::new();
    for v in &values {
        let s = match base.with_value(&key, v) {
            Ok(s) => s,
            Err(e) => return fail(e),
        };
        let issues = s.validate();
        if let Some(i) = issues.first() {
            return fail(format!("--vary {key}={v}: {i}"));
        }
        members.push((v.clone(), s));
    }
    if out.exists()
        && std::fs::read_dir(out)
            .map(|mut d| d.next().is_some())
            .unwrap_or(true)
    {
        if !force {
            return fail(format!("sweep folder '{}' already exists; pass --force to overwrite it or choose another --out", out.display()));
        }
        if !out.join("summary.csv").exists() {
            return fail(format!("sweep folder '{}' exists and is not an ekfsi sweep folder (no summary.csv); choose another --out", out.display()));
        }
        if let Err(e) = std::fs::remove_dir_all(out) {
            return fail(format!("--force: cannot clear '{}': {e}", out.display()));
        }
    }
    if let Err(e) = std::fs::create_dir_all(out) {
        return fail(format!("cannot create '{}': {e}", out.display()));
    }
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let jobs = jobs.unwrap_or(cores.min(2)).max(1);
    eprintln!(
        "sweep {key} over {} values, {jobs} at a time",
        members.len()
    );
    let results = run_members(&members, out, &key, jobs, quiet);
    let mut csv =
        format!("{key},status,t_end,xc,yc,up,vp,theta_deg,bend,stretch_D,mean_iters,folder\n");
    let mut worst = 0;
    for ((v, _), (status, folder)) in members.iter().zip(&results) {
        let last = crate::output::read_csv(&out.join(folder).join("series.csv"))
            .ok()
            .and_then(|t| t.rows.last().cloned());
        let iters = crate::output::read_csv(&out.join(folder).join("coupling.csv"))
            .ok()
            .and_then(|t| t.column("iterations"))
            .map(|c| c.iter().sum::<f64>() / c.len().max(1) as f64);
        let cells = match last {
            Some(r) => format!(
                "{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
                r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]
            ),
            None => ",,,,,,,".into(),
        };
        let st = match status {
            Ok(_) => "ok".to_string(),
            Err(e) => {
                worst = crate::cli::EXIT_FAILED;
                format!("\"failed: {}\"", e.replace('"', "'"))
            }
        };
        csv += &format!(
            "{},{st},{cells},{},{folder}\n",
            v.replace(',', ";"),
            iters.map(|x| format!("{x:?}")).unwrap_or_default()
        );
    }
    if let Err(e) = atomic_write(&out.join("summary.csv"), csv.as_bytes()) {
        eprintln!("error: {e}");
        return crate::cli::EXIT_FAILED;
    }
    println!(
        "sweep done: {} members, summary in {}",
        members.len(),
        out.join("summary.csv").display()
    );
    worst
}

/// Runs members with at most `jobs` at a time; returns (status, folder name) per member.
pub fn run_members(
    members: &[(String, Scene)],
    out: &Path,
    key: &str,
    jobs: usize,
    quiet: bool,
) -> Vec<(Result<(), String>, String)> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(vec![None; members.len()]);
    std::thread::scope(|s| {
        for _ in 0..jobs.min(members.len()) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if i >= members.len() {
                    break;
                }
                let (v, scene) = &members[i];
                let folder = member_folder(key, v);
                let opts = RunOptions {
                    out: out.join(&folder),
                    mode: FolderMode::New,
                    quiet: quiet || jobs > 1,
                    stop_after_checkpoints: None,
                };
                let r = crate::fsi::run_scene(scene, &opts)
                    .map(|_| ())
                    .map_err(|e| match e {
                        RunError::Input(m) | RunError::Failed(m) => m,
                        RunError::Interrupted => "interrupted".into(),
                    });
                if let Err(e) = &r {
                    eprintln!("member {key}={v} failed: {e}");
                } else {
                    eprintln!("member {key}={v} done");
                }
                results.lock().unwrap()[i] = Some((r, folder));
            });
        }
    });
    results
        .into_inner()
        .unwrap()
        .into_iter()
        .map(|r| r.unwrap_or((Err("not run".into()), String::new())))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn vary_parsing() {
        let (k, v) = parse_vary("solid.shear_modulus=12.5,25,50").unwrap();
        assert_eq!(k, "solid.shear_modulus");
        assert_eq!(v, vec!["12.5", "25", "50"]);
        let (_, v) = parse_vary("particle.centre=[-20e-6,0.0],[-10e-6,0.0]").unwrap();
        assert_eq!(v.len(), 2);
        assert!(parse_vary("nokey").is_err());
        assert_eq!(
            member_folder("solid.shear_modulus", "12.5"),
            "shear_modulus=12.5"
        );
    }
}
