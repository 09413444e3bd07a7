//! `rp-planner`: the command-line front end. Parses arguments and hands over to `cli::<verb>`.

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Trajectory planning for a welding robot and its workpiece positioner.
#[derive(Debug, Parser)]
#[command(name = "rp-planner", version, about)]
struct Arguments {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Forward kinematics, Jacobian, manipulability and singularity analysis at a configuration.
    Kin(cli::kin::KinArgs),
    /// Inverse kinematics with the positioner tilt fixed: every solution of a tool pose.
    Ik(cli::ik::IkArgs),
    /// Follow the problem's seam with a controller and write the per-step CSV.
    Run(cli::run::RunArgs),
    /// Manipulability map of a work-space section (or of tool angle against tilt): CSV and contour plot.
    Map(cli::map::MapArgs),
}

fn main() -> ExitCode {
    let arguments = Arguments::parse();
    let outcome = match arguments.command {
        Command::Kin(args) => cli::kin::run(&args),
        Command::Ik(args) => cli::ik::run(&args),
        Command::Run(args) => cli::run::run(&args),
        Command::Map(args) => cli::map::run(&args),
    };
    match outcome {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}
