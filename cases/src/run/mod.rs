//! The one runner and its time loop, and what a run needs around it.
//!
//! | module | what it holds |
//! |---|---|
//! | [`runner`] | the time-window driver of any [`runner::CoupledStepper`]: retries with dt/2, time-error rejections, checkpoints, progress, series.csv and coupling.csv |
//! | [`stepper`] | the coupled system of a scene as a stepper ([`stepper::FsiStepper`]), and [`stepper::run_scene`] |
//! | [`checkpoint`] | the header of `checkpoint.bin` (magic number, format version, scene hash) |
//! | [`interrupt`] | SIGINT / SIGTERM: stop at the next window boundary with a checkpoint |
//! | [`runlog`] | the run folder's `ekfsi.log` |

pub mod checkpoint;
pub mod interrupt;
pub mod runlog;
pub mod runner;
pub mod stepper;
