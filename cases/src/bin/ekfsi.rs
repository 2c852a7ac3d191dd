fn main() {
    std::process::exit(cases::cli::main());
}
