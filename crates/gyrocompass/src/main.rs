//! `gyrocompass`: the command-line front end.
//!
//! Only this crate knows about the terminal, exit codes, output formats and plots; the numerics
//! live in `gyrocompass-core` and the file formats in `gyrocompass-io`.
//!
//! Exit status: 0 success, 1 bad data (the message names file:line:column), 2 bad usage
//! (including a missing input file).

mod cli;
mod cmd;
mod exit;
mod files;
mod output;

use std::io::Write;

use clap::error::ErrorKind;
use clap::Parser;

fn main() {
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => std::process::exit(clap_error(&e)),
    };
    let result = cmd::run(cli);
    std::process::exit(exit::report(result));
}

/// Help and version go out as clap renders them (exit 0 when asked for); an argument error
/// becomes one line `gyrocompass: what` and exit 2, like every other error.
fn clap_error(e: &clap::Error) -> i32 {
    match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            // A closed stdout (`gyrocompass --help | head -1`) is not an error.
            let _ = e.print();
            e.exit_code()
        }
        _ => {
            let _ = writeln!(
                std::io::stderr().lock(),
                "gyrocompass: {}",
                clap_one_line(&e.render().to_string())
            );
            exit::EXIT_USAGE
        }
    }
}

/// clap's message without its `error:` prefix, usage block and help hint, on one line.
fn clap_one_line(rendered: &str) -> String {
    rendered
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .map(|l| l.strip_prefix("error: ").unwrap_or(l))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    #[test]
    fn clap_messages_become_one_line() {
        let rendered = "error: the following required arguments were not provided:\n  --latitude <DEG>\n\nUsage: gyrocompass design --latitude <DEG>\n\nFor more information, try '--help'.\n";
        assert_eq!(
            super::clap_one_line(rendered),
            "the following required arguments were not provided: --latitude <DEG>"
        );
    }
}
