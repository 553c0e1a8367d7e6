use clap::Parser as _;

fn main() {
    let cli = shtool::cli::Cli::parse();
    if let Err(e) = shtool::cli::run(cli) {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
