//! The `caustica` binary: a thin wrapper over [`caustica::cli::run`].

fn main() {
    caustica::memory::return_large_blocks_to_the_system();
    std::process::exit(caustica::cli::run(std::env::args_os().skip(1)));
}
