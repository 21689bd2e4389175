//! The `p3d` binary.

use std::io::{IsTerminal, Write};
use std::process::ExitCode;

use clap::Parser;
use p3d::cli::Cli;
use tracing_subscriber::EnvFilter;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let level = match cli.verbose {
        // A server's log is its output: where robots are placed, who connects and leaves,
        // maps loaded or refused, SIM_EXIT.
        0 if matches!(cli.command, p3d::cli::Commands::Sim(_)) => "warn,p3d_sim=info",
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(level));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        // Colour codes only for a terminal: in a log file or a pipe they are noise.
        .with_ansi(std::io::stderr().is_terminal())
        .init();
    match cli.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // Not eprintln!: with the terminal gone (SIGHUP) it would panic.
            let _ = writeln!(std::io::stderr(), "p3d: error: {e}");
            ExitCode::FAILURE
        }
    }
}
