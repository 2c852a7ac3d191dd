// Large blocks (factors, matrices) in transparent huge pages: fewer page faults in a
// direct solve (`fem_kernel::alloc`, README "Speed").
#[global_allocator]
static ALLOC: fem_kernel::alloc::HugePageAllocator = fem_kernel::alloc::HugePageAllocator;

fn main() {
    std::process::exit(cases::commands::cli::main());
}
