fn main() {
    std::process::exit(cases::commands::cli::main());
}
