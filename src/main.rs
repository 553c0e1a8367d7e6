use clap::Parser as _;

fn main() {
    let cli = shtool::cli::Cli::parse();
    if let Err(e) = shtool::cli::run(cli) {
        eprintln!("error: {e}");
        for cause in e.chain().skip(1) {
            eprintln!("  caused by: {cause}");
        }
        std::process::exit(shtool::cli::exit::code_for(&e));
    }
}
