//! The `weave` command-line tool.

mod bench_mpc;
mod simulate;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "weave", version, about = "Bi-level control of highway weaving sections: simulator and controllers")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run one simulation and write metrics, cumulative counts, aggregates (and trajectories).
    Simulate(simulate::SimulateArgs),
    /// Check a scenario file; names the offending field on error.
    Validate {
        /// Scenario TOML file.
        file: std::path::PathBuf,
    },
    /// Speed benchmarks.
    Bench {
        #[command(subcommand)]
        what: BenchCmd,
    },
}

#[derive(Subcommand)]
enum BenchCmd {
    /// Vehicle-updates per second and real-time factor of the default hour, HVs only, one core.
    Sim(simulate::BenchSimArgs),
    /// Record the MPC QPs of a short run, save the set, and time the solver per QP and decision.
    Mpc(bench_mpc::BenchMpcArgs),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Cmd::Simulate(a) => simulate::simulate(a),
        Cmd::Validate { file } => {
            let spec = weave_sim::ScenarioSpec::from_file(&file)?;
            println!(
                "{}: valid scenario `{}` ({} s + {} s warm-up)",
                file.display(),
                spec.name,
                spec.duration_s,
                spec.warmup_s
            );
            Ok(())
        }
        Cmd::Bench { what: BenchCmd::Sim(a) } => simulate::bench_sim(a),
        Cmd::Bench { what: BenchCmd::Mpc(a) } => bench_mpc::bench_mpc(a),
    }
}
