//! The prepare step: the checks of a scene that read files, after the scene's own values are
//! validated section by section (`scene/validate.rs`, which reads nothing). Today that is a
//! Gmsh `mesh.file`: it is read whole, and missing groups, non-coinciding interface nodes, a
//! particle touching a wall or a channel box that disagrees with `[channel]` are input errors
//! (exit code 2) naming `mesh.file`. The file's geometry wins over `particle.centre`.
//!
//! [`issues`] is what `ekfsi` reports before anything runs: the validation's issues and the
//! file's, in the order of the scene file (the file's in the `[mesh]` section).

use crate::scene::{Scene, SceneIssue};
use std::path::Path;

/// The file checks of `scene` (none without a `mesh.file`).
pub fn check_files(scene: &Scene) -> Vec<SceneIssue> {
    let mut out = Vec::new();
    if let Some(file) = &scene.mesh.file {
        if let Err(e) = crate::system::gmsh::check_scene_file(
            file,
            scene.channel.length,
            scene.channel.height,
            scene.particle.centre,
        ) {
            out.push(SceneIssue {
                field: "mesh.file".into(),
                message: e,
            });
        }
    }
    out
}

/// Every issue of `scene`: [`Scene::validate`]'s and [`check_files`]'s, the file's in its
/// section's place (after the other `[mesh]` values, before `mesh.symmetric` and `[output]`).
pub fn issues(scene: &Scene) -> Vec<SceneIssue> {
    let mut v = scene.validate();
    let files = check_files(scene);
    if !files.is_empty() {
        let at = v
            .iter()
            .position(|i| i.field == "mesh.symmetric" || i.field.starts_with("output."))
            .unwrap_or(v.len());
        v.splice(at..at, files);
    }
    v
}

/// Reads, parses and checks a scene file ([`Scene::read`], then [`issues`]); a relative
/// `mesh.file` is resolved against the scene's folder. Errors: one line each, prefixed by the
/// file name.
pub fn load(path: &Path) -> Result<Scene, Vec<String>> {
    let scene = Scene::read(path)?;
    let name = path.display().to_string();
    let issues = issues(&scene);
    if issues.is_empty() {
        Ok(scene)
    } else {
        Err(issues.iter().map(|i| format!("{name}: {i}")).collect())
    }
}
