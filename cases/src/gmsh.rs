//! Gmsh `.msh` files given in a scene (`mesh.file`): readability check.
//!
//! Only the check is here: that the file exists, is readable, declares the ASCII 4.1 format with
//! physical names, and parses with the kernel's reader ([`fem_kernel::gmsh::read_msh`]).
//! Running a scene on a file mesh is not wired yet (the particle mesh and interface map would have
//! to come from the file too): `ekfsi run` rejects such a scene with exit code 2.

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
    if !String::from_utf8_lossy(&text).contains("$PhysicalNames") {
        return Err(format!(
            "'{}' has no $PhysicalNames; name the physical groups inlet, outlet, walls, interface",
            path.display()
        ));
    }
    // Full parse by the kernel's reader (P2 triangles, physical names as parts).
    let mesh =
        fem_kernel::gmsh::read_msh(path).map_err(|e| format!("cannot use mesh file: {e}"))?;
    if mesh.n_elements() == 0 {
        return Err(format!(
            "'{}' holds no triangles; give a 2D mesh of second-order triangles",
            path.display()
        ));
    }
    for name in ["inlet", "outlet", "interface"] {
        if mesh.part_id(name).is_none() {
            return Err(format!("'{}' has no physical group \"{name}\" (parts present: {:?}); inlet, outlet, interface and walls (or wall_bottom + wall_top) are required", path.display(), mesh.parts));
        }
    }
    if mesh.part_id("walls").is_none()
        && (mesh.part_id("wall_bottom").is_none() || mesh.part_id("wall_top").is_none())
    {
        return Err(format!("'{}' has no physical group \"walls\" nor \"wall_bottom\" + \"wall_top\" (parts present: {:?})", path.display(), mesh.parts));
    }
    Ok(())
}
