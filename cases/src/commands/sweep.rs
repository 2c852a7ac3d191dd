//! `ekfsi sweep SCENE --vary key=v1,v2,...`: one member per value, one folder each plus
//! `summary.csv`; run here in parallel where cores allow, or as one SLURM job array
//! (`cases/src/commands/batch.rs`).

use crate::commands::batch::{EngineOptions, Kind, Manifest, SweepInfo};
use crate::commands::members::{last_row_cells, MemberState, MemberStatus, LAST_ROW_COLUMNS};
use crate::error::CommandError;
use crate::outputs::files::atomic_write;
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

/// Runs the sweep (local engine) or submits it (slurm).
pub fn sweep(
    base: &Scene,
    vary: &str,
    out: &Path,
    force: bool,
    eng: &EngineOptions,
) -> Result<(), CommandError> {
    let fail = |m: String| Err(CommandError::input(m));
    let (key, values) = match parse_vary(vary) {
        Ok(kv) => kv,
        Err(e) => return fail(e),
    };
    let mut members: Vec<(String, Scene)> = Vec::new();
    for v in &values {
        let s = match base.with_value(&key, v) {
            Ok(s) => s,
            Err(e) => return fail(e),
        };
        let issues = crate::system::prepare::issues(&s);
        if let Some(i) = issues.first() {
            return fail(format!("--vary {key}={v}: {i}"));
        }
        let folder = member_folder(&key, v);
        if let Some((other, _)) = members.iter().find(|m| m.0 == folder) {
            return fail(format!(
                "--vary {key}: two values give the member folder '{other}'; give each value once"
            ));
        }
        members.push((folder, s));
    }
    let manifest = Manifest {
        kind: Kind::Sweep,
        engine: eng.engine,
        title: base.title.clone(),
        members: Vec::new(),
        sweep: Some(SweepInfo {
            key: key.clone(),
            values: values.clone(),
        }),
        figure: None,
        study: None,
        submissions: Vec::new(),
    };
    crate::commands::batch::start(manifest, &members, out, force, eng, finish_batch)
}

/// The sweep's tables for [`crate::commands::batch`] ([`crate::commands::batch::WriteTables`]).
pub fn finish_batch(
    dir: &Path,
    m: &Manifest,
    _scenes: &[Scene],
    st: &[MemberStatus],
) -> Result<(), String> {
    let s = m
        .sweep
        .as_ref()
        .ok_or("batch.toml of a sweep has no [sweep] table")?;
    write_summary(dir, &s.key, &s.values, &m.members, st)
}

/// Writes `summary.csv` of a sweep: one row per value, in order, with the member's last
/// series.csv row (ok and failed members; a failed one's values stop where it stopped), mean
/// coupling iterations, its folder, and its status (`ok`, `failed`, `missing`, `running`), the
/// simulated time it reached (s) and why it is not ok.
pub fn write_summary(
    dir: &Path,
    key: &str,
    values: &[String],
    folders: &[String],
    status: &[MemberStatus],
) -> Result<(), String> {
    let mut columns = vec![key, "status"];
    columns.extend(LAST_ROW_COLUMNS);
    columns.extend(["mean_iters", "folder", "t_reached", "reason"]);
    let mut csv = crate::outputs::files::header_line(&columns);
    for ((v, folder), st) in values.iter().zip(folders).zip(status) {
        let shown = matches!(st.state, MemberState::Ok | MemberState::Failed);
        let member = dir.join(folder);
        let last = shown
            .then(|| crate::outputs::files::read_csv(&member.join("series.csv")).ok())
            .flatten()
            .and_then(|t| t.rows.last().cloned());
        let iters = shown
            .then(|| crate::outputs::files::read_csv(&member.join("coupling.csv")).ok())
            .flatten()
            .and_then(|t| t.column("iterations"))
            .filter(|c| !c.is_empty())
            .map(|c| c.iter().sum::<f64>() / c.len() as f64);
        let cells = last_row_cells(last.as_deref());
        let (state, reached, reason) = st.csv_cells();
        csv += &format!(
            "{},{state},{cells},{},{folder},{reached},{reason}\n",
            v.replace(',', ";"),
            iters.map(|x| format!("{x:?}")).unwrap_or_default()
        );
    }
    atomic_write(&dir.join("summary.csv"), csv.as_bytes())?;
    println!(
        "sweep: {} members, summary in {}",
        values.len(),
        dir.join("summary.csv").display()
    );
    Ok(())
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
