use std::process::ExitCode;

use clap::Parser;
use clump::allocator::EngineAllocator;
use clump::cli::explore::{self, ExploreArgs};
use clump::cli::{Cli, Command, UsageError, analyze, bench, paper, render, run};
use clump::run::Interrupted;

#[global_allocator]
static ALLOCATOR: EngineAllocator = EngineAllocator;

fn main() -> ExitCode {
    clump::allocator::give_back_large_blocks();
    let cli = Cli::parse();
    let result = match &cli.command {
        Some(Command::Run(args)) => run::execute(args).map(|_| ()),
        Some(Command::Bench(args)) => bench::execute(args),
        Some(Command::Render(args)) => render::execute(args),
        Some(Command::Analyze(args)) => analyze::execute(args),
        Some(Command::Paper(args)) => paper::execute(args),
        Some(Command::Explore(args)) => explore::execute(args),
        // With no subcommand clump opens the explorer on its default system.
        None => explore::execute(&ExploreArgs::defaults()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            if error.downcast_ref::<Interrupted>().is_some() {
                eprintln!("{error}");
                return ExitCode::from(130);
            }
            // The whole chain: a context alone ("fig11: d = 2") does not say what went wrong.
            eprintln!("error: {error:#}");
            if error.downcast_ref::<UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}
