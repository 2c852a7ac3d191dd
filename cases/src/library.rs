//! The scenes shipped in `cases/scenes/`, embedded in the binary so `ekfsi figure N` works from
//! any folder. One scene per member of each seed figure (2–12) plus the default (fig. 7b).

use crate::scene::Scene;

/// A shipped scene: file name (without `.toml`), the seed figure it belongs to, its TOML text.
#[derive(Clone, Copy, Debug)]
pub struct ShippedScene {
    pub name: &'static str,
    pub figure: Option<u32>,
    pub toml: &'static str,
}

macro_rules! shipped {
    ($( $name:literal => $fig:expr ),* $(,)?) => {
        &[ $( ShippedScene { name: $name, figure: $fig, toml: include_str!(concat!("../scenes/", $name, ".toml")) } ),* ]
    };
}

/// Every shipped scene.
pub const SCENES: &[ShippedScene] = shipped![
    "default" => None,
];

impl ShippedScene {
    pub fn parse(&self) -> Result<Scene, String> {
        Scene::from_toml_str(self.toml).map_err(|e| format!("{}.toml: {e}", self.name))
    }
}

/// Scenes of seed figure `n`, in file-name order.
pub fn figure_scenes(n: u32) -> Vec<ShippedScene> {
    let mut v: Vec<ShippedScene> = SCENES
        .iter()
        .copied()
        .filter(|s| s.figure == Some(n))
        .collect();
    v.sort_by_key(|s| s.name);
    v
}

/// A shipped scene by name.
pub fn by_name(name: &str) -> Option<ShippedScene> {
    SCENES.iter().copied().find(|s| s.name == name)
}
