use std::process::ExitCode;

use clap::Parser;
use clump::cli::run::Interrupted;
use clump::cli::{Cli, Command, UsageError, bench, paper, run};

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Run(args)) => run::execute(args).map(|_| ()),
        Some(Command::Bench(args)) => bench::execute(args),
        Some(Command::Paper(args)) => paper::execute(args),
        None => {
            eprintln!("clump: give a subcommand; see `clump --help`");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            if error.downcast_ref::<Interrupted>().is_some() {
                eprintln!("{error}");
                return ExitCode::from(130);
            }
            eprintln!("error: {error}");
            if error.downcast_ref::<UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
