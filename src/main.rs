use clap::Parser;
use origami_crawl::cli::{self, Cli, CliError};
use std::io::Write;

fn main() {
    quiet_panics();
    let code = match std::panic::catch_unwind(run) {
        Ok(code) => code,
        Err(payload) => report(&CliError::Failed(format!(
            "internal error: {} (a bug; please report it)",
            origami_crawl::error::panic_message(&*payload)
        ))),
    };
    std::process::exit(code);
}

fn run() -> i32 {
    let parsed = match Cli::try_parse() {
        Ok(parsed) => parsed,
        Err(e) => return cli::report_usage(e),
    };
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    match cli::run(parsed, &mut out).and_then(|()| out.flush().map_err(CliError::from)) {
        Ok(()) => 0,
        // A closed stdout (`… | head`) ends the program quietly.
        Err(e) if e.is_broken_pipe() => 0,
        Err(e) => report(&e),
    }
}

fn report(e: &CliError) -> i32 {
    let _ = writeln!(std::io::stderr(), "error: {e}");
    e.exit_code()
}

/// A panic is a bug; whoever catches it (here, or the sweep's task) reports it as the one
/// `error:` line, so the default hook's lines and backtrace note would only break that form.
/// RUST_BACKTRACE brings them back for debugging.
fn quiet_panics() {
    if std::env::var_os("RUST_BACKTRACE").is_none() {
        std::panic::set_hook(Box::new(|_| {}));
    }
}
