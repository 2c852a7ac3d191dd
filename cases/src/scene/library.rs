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
        &[ $( ShippedScene { name: $name, figure: $fig, toml: include_str!(concat!("../../scenes/", $name, ".toml")) } ),* ]
    };
}

/// Every shipped scene.
pub const SCENES: &[ShippedScene] = shipped![
    "default" => Some(7),
    "fig10a_e20" => Some(10),
    "fig10b_e30" => Some(10),
    "fig11_zeta10" => Some(11),
    "fig11_zeta25" => Some(11),
    "fig11_zeta50" => Some(11),
    "fig12_d20" => Some(12),
    "fig12_d30" => Some(12),
    "fig12_d40" => Some(12),
    "fig12_d50" => Some(12),
    "fig12_eof_d20" => Some(12),
    "fig12_eof_d30" => Some(12),
    "fig12_eof_d40" => Some(12),
    "fig12_eof_d50" => Some(12),
    "fig2_ca0.025" => Some(2),
    "fig2_ca0.05" => Some(2),
    "fig2_ca0.1" => Some(2),
    "fig2_ca0.2" => Some(2),
    "fig3_d10um" => Some(3),
    "fig3_d20um" => Some(3),
    "fig3_d5um" => Some(3),
    "fig4_g25_dep" => Some(4),
    "fig4_g25_nodep" => Some(4),
    "fig4_g500_dep" => Some(4),
    "fig4_g500_nodep" => Some(4),
    "fig4_g50_dep" => Some(4),
    "fig4_g50_nodep" => Some(4),
    "fig5_dep" => Some(5),
    "fig5_nodep" => Some(5),
    "fig6_e10_dep" => Some(6),
    "fig6_e10_nodep" => Some(6),
    "fig6_e20_dep" => Some(6),
    "fig6_e20_nodep" => Some(6),
    "fig6_e30_dep" => Some(6),
    "fig6_e30_nodep" => Some(6),
    "fig6_e5_dep" => Some(6),
    "fig6_e5_nodep" => Some(6),
    "fig7a_g12.5" => Some(7),
    "fig7c_g50" => Some(7),
    "fig7d_g100" => Some(7),
    "fig8a_e20" => Some(8),
    "fig8b_e30" => Some(8),
    "fig9_flow" => Some(9),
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
