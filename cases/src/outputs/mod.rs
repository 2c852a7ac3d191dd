//! What runs write and draw.
//!
//! | module | what it holds |
//! |---|---|
//! | [`files`] | atomic writes, CSV tables, run-folder rules (`--force`, `--resume`), the run folder's file names |
//! | [`plots`] | the pictures (plotters, PNG + SVG, shipped DejaVu font): charts on linear/log/twin axes, outlines in the channel, flow and field maps with colour bars, multi-panel figures |
//! | [`vtu`] | VTU frames of the fluid and the solid |
//! | [`shape`] | shape metrics from boundary nodes: centroid, long-axis angle, bend, stretch ratio |

pub mod files;
pub mod plots;
pub mod shape;
pub mod vtu;
