//! Prints the free-floating coupling study (iterations per window vs dt and acceleration).
//! `cargo run --release -p coupler --example study [max_it]`
use coupler::scheme::SchemeKind;
use coupler::study::{format_study, free_floating_study, STUDY_ACCELERATIONS};

fn main() {
    let rows = free_floating_study(
        32,
        &[1e-3, 1e-4, 1e-5],
        &STUDY_ACCELERATIONS,
        SchemeKind::SerialImplicit,
        30,
        100,
    );
    println!("{}", format_study(&rows));
    let rows = free_floating_study(
        32,
        &[1e-3, 1e-4, 1e-5],
        &[
            "aitken",
            "iqn-ils-no-reuse",
            "iqn-ils",
            "iqn-ils-relaxed",
            "iqn-imvj",
            "rigid-mode",
        ],
        SchemeKind::ParallelImplicit,
        30,
        100,
    );
    println!("{}", format_study(&rows));
}
