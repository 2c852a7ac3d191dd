//! Gmsh `.msh` files given in a scene (`mesh.file`): readability check.
//!
//! Only the check is here: that the file exists, is readable and declares the ASCII 4.1 format
//! with physical names. Reading the mesh into a [`fem_kernel::mesh::TriMesh`] is the kernel's job.

use std::path::Path;

/// Checks that `path` is a readable Gmsh 4.1 ASCII file with a `$PhysicalNames` section.
/// The error is one line saying what is wrong and what is allowed.
pub fn check_readable(path: &Path) -> Result<(), String> {
    let text = std::fs::read(path).map_err(|e| {
        format!(
            "cannot read mesh file '{}': {e}; give a readable Gmsh 4.1 .msh file",
            path.display()
        )
    })?;
    let head = String::from_utf8_lossy(&text[..text.len().min(4096)]).to_string();
    let mut lines = head.lines().map(str::trim);
    if lines.next() != Some("$MeshFormat") {
        return Err(format!(
            "'{}' is not a Gmsh mesh (no $MeshFormat header); give a Gmsh 4.1 ASCII .msh file",
            path.display()
        ));
    }
    let fmt = lines.next().unwrap_or("");
    let mut it = fmt.split_whitespace();
    let version = it.next().unwrap_or("");
    let file_type = it.next().unwrap_or("");
    if !version.starts_with("4.1") {
        return Err(format!(
            "'{}' is Gmsh format {version}; only 4.1 is read (gmsh -format msh41)",
            path.display()
        ));
    }
    if file_type != "0" {
        return Err(format!(
            "'{}' is a binary .msh; save it as ASCII (gmsh -format msh41 -save_all 0, Binary=0)",
            path.display()
        ));
    }
    let all = String::from_utf8_lossy(&text);
    if !all.contains("$PhysicalNames") {
        return Err(format!(
            "'{}' has no $PhysicalNames; name the physical groups inlet, outlet, walls, interface",
            path.display()
        ));
    }
    for name in ["inlet", "outlet", "walls", "interface"] {
        if !all.contains(&format!("\"{name}\"")) {
            return Err(format!("'{}' has no physical group \"{name}\"; the groups inlet, outlet, walls, interface are required", path.display()));
        }
    }
    Ok(())
}
