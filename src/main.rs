use clap::Parser;
use origami_crawl::cli::{self, Cli, CliError};
use std::io::Write;

fn main() {
    let parsed = match Cli::try_parse() {
        Ok(parsed) => parsed,
        Err(e) => std::process::exit(cli::report_usage(e)),
    };
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let result = cli::run(parsed, &mut out).and_then(|()| out.flush().map_err(CliError::from));
    match result {
        Ok(()) => {}
        // A closed stdout (`… | head`) ends the program quietly.
        Err(CliError::Output(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "error: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
