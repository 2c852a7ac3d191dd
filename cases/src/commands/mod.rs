//! The commands of `ekfsi`: each returns `Result<_, CommandError>` (`error.rs`); [`cli`]
//! parses the flags and is the only place that exits with a code.
//!
//! | module | what it holds |
//! |---|---|
//! | [`cli`] | the command line (clap), the outcome → exit code mapping |
//! | [`members`] | `ekfsi run` recorded: a run's `run_summary.toml`, a member's status (ok, failed, missing, running) |
//! | [`batch`] | the members of a sweep, figure or study: one folder, run here or as a SLURM job array, collected into the command's tables |
//! | [`slurm`] | the job-array script, `sbatch`, and what `squeue` / `sacct` say about the tasks |
//! | [`sweep`] | `ekfsi sweep`: one member per value of a scene key, `summary.csv` |
//! | [`figures`] | `ekfsi figure N`: the seed's figures from the shipped scenes |
//! | [`study`] | `ekfsi study`: accuracy against cost on a ladder of resolutions; watched runs for the tests |
//! | [`bench`] | `ekfsi bench`: what a scene (or its pictures) costs on this machine |
//! | [`serve`] | `ekfsi serve fluid|solid`: one participant in its own process |

pub mod batch;
pub mod bench;
pub mod cli;
pub mod figures;
pub mod members;
pub mod serve;
pub mod slurm;
pub mod study;
pub mod sweep;
