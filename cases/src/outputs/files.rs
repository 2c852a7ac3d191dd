//! Run-folder outputs: atomic writes, CSV tables, the run folder's life cycle (`--force`, `--resume`).

use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, flushed, then renamed.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let res = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    res.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("cannot write '{}': {e}", path.display())
    })
}

/// Unit of every column of every CSV ekfsi writes, by column name, and whether the column
/// may be undefined in a row (written as an empty cell, never `inf` or `NaN`). Headers are
/// written `name [unit]` ([`header_cell`]; `[-]` is dimensionless) and read back by name alone.
/// `cases/README.md` lists the same table.
pub const COLUMN_UNITS: &[(&str, &str, bool)] = &[
    // series.csv
    ("t", "s", false),
    ("xc", "m", false),
    ("yc", "m", false),
    ("up", "m/s", false),
    ("vp", "m/s", false),
    ("theta_deg", "deg", false),
    ("bend", "-", false),
    ("stretch_D", "-", false),
    ("iters", "-", false),
    ("residual", "-", true),
    // coupling.csv
    ("window", "-", false),
    ("dt", "s", false),
    ("iterations", "-", false),
    ("residual_absolute", "-", false),
    ("qn_columns", "-", false),
    ("qn_filtered", "-", false),
    ("qn_dropped", "-", false),
    ("geometry_passes", "-", false),
    ("remeshed", "-", false),
    ("mesh_fallbacks", "-", false),
    ("backtracks", "-", false),
    ("retries", "-", false),
    ("rejections", "-", false),
    ("time_error", "-", true),
    ("min_det_j_solid", "-", true),
    ("min_det_j_fluid", "-", true),
    // coupling.csv: wall seconds per coupler stage (`coupler::Stage::TIMED`)
    ("mesh_s", "s", false),
    ("prepare_s", "s", false),
    ("fluid_s", "s", false),
    ("solid_s", "s", false),
    ("acceleration_s", "s", false),
    ("total_s", "s", false),
    // outlines.csv, interface.csv
    ("outline", "-", false),
    ("node", "-", false),
    ("vx", "m/s", false),
    ("vy", "m/s", false),
    ("x", "m", false),
    ("y", "m", false),
    // figure.csv, sweep and study summaries
    ("member", "-", false),
    ("status", "-", false),
    ("t_end", "s", true),
    ("mean_iters", "-", true),
    ("folder", "-", false),
    ("title", "-", false),
    ("t_reached", "s", true),
    ("reason", "-", false),
    ("level", "-", false),
    ("factor", "-", false),
    ("value", "scene unit", false),
    // study_<refine>.csv
    ("err_up", "m/s", true),
    ("err_theta_deg", "deg", true),
    ("err_bend", "-", true),
    ("rich_err_up", "m/s", true),
    ("rich_err_theta_deg", "deg", true),
    ("rich_err_bend", "-", true),
    ("wall_s", "s", false),
    ("windows", "-", false),
    ("mean_iterations", "-", false),
    // turek_hron series.csv / fsi1.csv
    ("ux_a", "m", false),
    ("uy_a", "m", false),
    ("drag", "N/m", false),
    ("lift", "N/m", false),
    ("fluid_nodes", "-", false),
    ("seconds", "s", false),
];

/// Unit of column `name` (None for a column not in [`COLUMN_UNITS`]).
pub fn unit_of(name: &str) -> Option<&'static str> {
    COLUMN_UNITS.iter().find(|c| c.0 == name).map(|c| c.1)
}

/// Whether column `name` may hold an undefined (empty) cell.
pub fn may_be_empty(name: &str) -> bool {
    COLUMN_UNITS.iter().any(|c| c.0 == name && c.2)
}

/// Header cell `name [unit]` (just `name` for a column not in the table: a sweep's key is
/// the scene field it varies, whose unit the scene template gives).
pub fn header_cell(name: &str) -> String {
    match unit_of(name) {
        Some(u) => format!("{name} [{u}]"),
        None => name.to_string(),
    }
}

/// Header line of `names` with units, newline-terminated.
pub fn header_line(names: &[&str]) -> String {
    let mut s = names
        .iter()
        .map(|n| header_cell(n))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    s
}

/// The column name of a header cell (`name [unit]` → `name`).
pub fn column_name(cell: &str) -> &str {
    let c = cell.trim();
    match c.find(" [") {
        Some(i) if c.ends_with(']') => &c[..i],
        _ => c,
    }
}

/// A CSV cell for a value that may be undefined: empty when not finite.
pub fn cell(v: f64) -> String {
    if v.is_finite() {
        format!("{v:?}")
    } else {
        String::new()
    }
}

/// A CSV table built in memory and written atomically. Every value is checked: a non-finite
/// value stops the caller with the column's name, except in the columns that may be
/// undefined ([`may_be_empty`]), where it is written as an empty cell.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct CsvTable {
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl CsvTable {
    pub fn new(header: &[&str]) -> Self {
        CsvTable {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row; refuses non-finite values, naming the column, except in columns that
    /// may be undefined (stored as NaN, written empty).
    pub fn push(&mut self, row: Vec<f64>) -> Result<(), String> {
        assert_eq!(
            row.len(),
            self.header.len(),
            "CSV row length matches the header"
        );
        let mut row = row;
        for (v, h) in row.iter_mut().zip(&self.header) {
            if !v.is_finite() {
                if may_be_empty(h) {
                    *v = f64::NAN;
                } else {
                    return Err(format!("non-finite value {v} in column '{h}'"));
                }
            }
        }
        self.rows.push(row);
        Ok(())
    }

    /// CSV text: header `name [unit]`, values in shortest round-trip form, undefined values
    /// as empty cells.
    pub fn to_text(&self) -> String {
        let names: Vec<&str> = self.header.iter().map(|s| s.as_str()).collect();
        let mut s = header_line(&names);
        for r in &self.rows {
            let cells: Vec<String> = r.iter().map(|v| cell(*v)).collect();
            s += &cells.join(",");
            s.push('\n');
        }
        s
    }

    pub fn write(&self, path: &Path) -> Result<(), String> {
        atomic_write(path, self.to_text().as_bytes())
    }

    /// Column by name (undefined cells are NaN).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[j]).collect())
    }
}

/// Reads a CSV written by [`CsvTable::to_text`] (header units are dropped from the names;
/// empty cells read as NaN).
pub fn read_csv(path: &Path) -> Result<CsvTable, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read '{}': {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(|s| column_name(s).to_string())
        .collect();
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let row: Result<Vec<f64>, _> = l
            .split(',')
            .map(|c| {
                let c = c.trim();
                if c.is_empty() {
                    Ok(f64::NAN)
                } else {
                    c.parse::<f64>()
                }
            })
            .collect();
        rows.push(row.map_err(|e| format!("'{}' line {}: {e}", path.display(), i + 2))?);
    }
    Ok(CsvTable { header, rows })
}

/// Marker file that makes a folder an ekfsi run folder (so `--force` may clear it; a folder
/// holding only a `run_summary.toml`, left by a run that failed before it wrote anything else,
/// counts too).
pub const RESOLVED_SCENE_FILE: &str = "scene.resolved.toml";
/// Checkpoint file name inside a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// File name of a run's summary inside its run folder (`members.rs` documents its fields).
pub const RUN_SUMMARY_FILE: &str = "run_summary.toml";

/// How to treat an existing run folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FolderMode {
    /// Fail if the folder exists and is not empty.
    New,
    /// Clear an existing ekfsi run folder (one holding `scene.resolved.toml`) or an empty one.
    Force,
    /// Continue from the folder's checkpoint.
    Resume,
}

/// Checks the run folder against the mode without touching anything (so errors write nothing).
pub fn check_folder(dir: &Path, mode: FolderMode) -> Result<(), String> {
    let exists = dir.exists();
    let empty = exists
        && std::fs::read_dir(dir)
            .map(|mut d| d.next().is_none())
            .unwrap_or(false);
    match mode {
        FolderMode::New if exists && !empty => Err(format!(
            "output folder '{}' already exists; pass --force to overwrite it, --resume to continue it, or choose another --out",
            dir.display()
        )),
        FolderMode::Force
            if exists
                && !empty
                && !dir.join(RESOLVED_SCENE_FILE).exists()
                && !dir.join(RUN_SUMMARY_FILE).exists() =>
        {
            Err(format!(
            "output folder '{}' exists and is not an ekfsi run folder (no {RESOLVED_SCENE_FILE}); --force only overwrites run folders: choose another --out",
            dir.display()
        ))
        }
        FolderMode::Resume if !dir.join(CHECKPOINT_FILE).exists() => Err(format!(
            "--resume: '{}' holds no {CHECKPOINT_FILE}; run without --resume (add --force to overwrite)",
            dir.display()
        )),
        _ if exists && !dir.is_dir() => Err(format!("output folder '{}' is a file; choose another --out", dir.display())),
        _ => Ok(()),
    }
}

/// Prepares the folder (after [`check_folder`] passed): clears it for `Force`, creates it.
pub fn prepare_folder(dir: &Path, mode: FolderMode) -> Result<(), String> {
    if mode == FolderMode::Force && dir.exists() {
        std::fs::remove_dir_all(dir)
            .map_err(|e| format!("--force: cannot clear '{}': {e}", dir.display()))?;
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| format!("cannot create output folder '{}': {e}", dir.display()))
}

/// `dir/name`.
pub fn in_dir(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Headers carry units and read back by name; an undefined diagnostic is an empty cell,
    /// a non-finite value elsewhere is refused with the column's name.
    #[test]
    fn csv_headers_carry_units_and_undefined_cells_are_empty() {
        let mut t = CsvTable::new(&["t", "iterations", "residual"]);
        t.push(vec![1e-3, 2.0, f64::INFINITY]).unwrap();
        t.push(vec![2e-3, 3.0, 1e-6]).unwrap();
        let e = t.push(vec![f64::NAN, 1.0, 0.0]).unwrap_err();
        assert!(e.contains("'t'"), "{e}");
        let text = t.to_text();
        assert!(
            text.starts_with("t [s],iterations [-],residual [-]\n"),
            "{text}"
        );
        assert!(text.contains("\n0.001,2.0,\n"), "{text}");
        assert!(!text.contains("inf") && !text.contains("NaN"), "{text}");
        let dir = std::env::temp_dir().join(format!("ekfsi-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        t.write(&dir.join("c.csv")).unwrap();
        let r = read_csv(&dir.join("c.csv")).unwrap();
        assert_eq!(r.header, ["t", "iterations", "residual"]);
        assert!(r.column("residual").unwrap()[0].is_nan());
        assert_eq!(r.column("t").unwrap(), [1e-3, 2e-3]);
        std::fs::remove_dir_all(&dir).ok();
    }

    /// `cases/README.md` lists every column of [`COLUMN_UNITS`] with the same unit.
    #[test]
    fn readme_lists_every_column_with_its_unit() {
        let readme = include_str!("../../README.md");
        for (name, unit, _) in COLUMN_UNITS {
            let tick = format!("`{name}`");
            let row = readme
                .lines()
                .filter(|l| l.starts_with("| `"))
                .find(|l| {
                    l.split('|')
                        .nth(1)
                        .is_some_and(|c| c.split(',').any(|n| n.trim() == tick))
                })
                .unwrap_or_else(|| panic!("cases/README.md has no row for column '{name}'"));
            let cell = row.split('|').nth(2).unwrap_or("").trim();
            assert_eq!(cell, *unit, "cases/README.md: unit of '{name}'");
        }
    }

    /// Every column of series.csv and coupling.csv has a unit.
    #[test]
    fn run_tables_have_units_for_every_column() {
        let t = crate::run::capsule::csv_headers();
        for (file, cols) in t {
            for c in cols {
                assert!(
                    unit_of(&c).is_some(),
                    "{file}: column '{c}' has no unit in COLUMN_UNITS"
                );
            }
        }
    }
}
