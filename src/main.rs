use clap::Parser;
use origami_crawl::cli::{self, Cli};

fn main() {
    let parsed = Cli::parse();
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if let Err(e) = cli::run(parsed, &mut out) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}
