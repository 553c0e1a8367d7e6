use clap::Parser as _;

fn main() {
    let cli = shtool::cli::Cli::parse();
    if let Err(e) = shtool::cli::run(cli) {
        eprintln!("error: {}", shtool::cli::exit::message(&e));
        std::process::exit(shtool::cli::exit::code_for(&e));
    }
}
