use clap::Parser as _;

fn main() {
    // Die quietly by SIGPIPE when the reader of stdout goes away (`shtool info … | head`), as
    // C tools do, instead of panicking in `println!` (Rust ignores SIGPIPE by default).
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = shtool::cli::Cli::parse();
    if let Err(e) = shtool::cli::run(cli) {
        eprintln!("error: {}", shtool::cli::exit::message(&e));
        std::process::exit(shtool::cli::exit::code_for(&e));
    }
}
