//! `shaketray`: the command-line front end of the shaketray kernel.
//!
//! - `run`: one 2D or 1D simulation; Phi(t) or the L span as CSV, snapshots as PNG, a
//!   summary JSON; a checkpoint every minute, from which `--resume` continues a killed run
//!   bit-exactly; SIGTERM or Ctrl-C saves one and stops.
//! - `sweep`: a grid of runs (the paper's Figs. 1, 2, 3, 6 or any grid), in parallel,
//!   resumable, shardable across machines.
//! - `merge`: put the points of sharded sweeps run elsewhere into one folder.
//! - `plot`: heat maps of a sweep, Phi(t) curves with snapshots, the seed scatter of
//!   replicates.
//! - `paper`: every figure of the paper into one folder.
//! - `export`: a state as a LAMMPS data file (`run --from-lammps` reads one back).
//! - `completions`, `man`: shell completions and manual pages.

mod checkpoint;
mod dump;
mod events;
mod export;
mod failure;
mod files;
mod flags;
mod grid;
mod heat_map;
mod lammps;
mod maps;
mod movie;
mod paper;
mod plot;
mod point;
mod progress;
mod replicates;
mod resume;
mod run;
mod run_writer;
mod scatter;
mod schedule;
mod series;
mod setup;
mod simulate;
mod snapshots;
mod stop;
mod style;
mod summary;
mod sweep;
mod systems;

use std::process::ExitCode;

use clap::{Args, CommandFactory, Parser, Subcommand};

use failure::Failure;

#[derive(Parser, Debug)]
#[command(
    name = "shaketray",
    version,
    about = "Binary granular mixtures on a horizontally oscillating tray (Fujii, Awazu and \
             Nishimori): runs, sweeps and the paper's figures",
    after_help = "Every model parameter defaults to the paper's value (MODEL.md). \
                  Examples:\n  shaketray run\n  shaketray run --dim 1 --n-l 8 --n-s 12\n  \
                  shaketray sweep --grid fig2 --out fig2\n  shaketray plot map fig2\n  \
                  shaketray paper --quick"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// One simulation: Phi(t) (2D) or the L span and x_ave^L (1D) as CSV, snapshots as
    /// PNG, a summary JSON; checkpoints, and --resume to continue a killed run.
    Run(run::RunArgs),
    /// A grid of simulations in parallel; finished points are kept and skipped on a rerun.
    Sweep(sweep::SweepArgs),
    /// Merge sweep folders (e.g. shards run on other machines) into one.
    Merge(sweep::MergeArgs),
    /// Figures from run and sweep folders.
    Plot(PlotArgs),
    /// Regenerate every figure of the paper (Figs. 1, 2, 3, 4, 6) into one folder.
    Paper(paper::PaperArgs),
    /// Write a state as a LAMMPS data file: a run's checkpoint, or a fresh placement.
    Export(export::ExportArgs),
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell).
    Completions(CompletionsArgs),
    /// Print the manual page (roff), or write one per command into a folder.
    Man(ManArgs),
}

#[derive(Args, Debug)]
struct CompletionsArgs {
    /// The shell
    shell: clap_complete::Shell,
}

#[derive(Args, Debug)]
struct ManArgs {
    /// Write shaketray.1 and a page per command (shaketray-run.1, ...) into this folder
    /// instead of printing shaketray.1
    #[arg(long, value_name = "DIR")]
    out: Option<std::path::PathBuf>,
}

fn completions(a: &CompletionsArgs) -> Result<(), Failure> {
    let mut cmd = Cli::command();
    clap_complete::generate(a.shell, &mut cmd, "shaketray", &mut std::io::stdout());
    Ok(())
}

fn man(a: &ManArgs) -> Result<(), Failure> {
    let cmd = Cli::command();
    match &a.out {
        Some(dir) => {
            files::create_dir(dir)?;
            clap_mangen::generate_to(cmd, dir)
                .map_err(|e| Failure::Io(format!("{}: {e}", dir.display())))?;
            let mut pages: Vec<String> = std::fs::read_dir(dir)
                .map_err(|e| Failure::Io(format!("{}: {e}", dir.display())))?
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".1"))
                .collect();
            pages.sort();
            for p in pages {
                println!("{}", dir.join(p).display());
            }
            Ok(())
        }
        None => clap_mangen::Man::new(cmd)
            .render(&mut std::io::stdout())
            .map_err(|e| Failure::Io(format!("stdout: {e}"))),
    }
}

#[derive(Args, Debug)]
struct PlotArgs {
    #[command(subcommand)]
    what: PlotCommand,
}

#[derive(Subcommand, Debug)]
enum PlotCommand {
    /// Heat map of a two-axis sweep (Figs. 2, 3, 6), with a colour bar.
    Map(maps::MapArgs),
    /// Phi(t) (or the 1D L spacing) of one or more runs, with snapshot panels (Fig. 4).
    Series(series::SeriesArgs),
    /// The final states of a sweep run with --save-states, side by side (Fig. 1).
    States(maps::StatesArgs),
    /// Phi_av of every seed of a sweep with a replicate axis, one row per state, with the
    /// seeds' mean and the paper's value in its regions.
    Replicates(replicates::ReplicatesArgs),
    /// movie.gif (and movie.mp4 with ffmpeg) of a run with --dump lammps, one frame per dump.
    Movie(MovieArgs),
}

#[derive(Args, Debug)]
struct MovieArgs {
    /// Run folder (with summary.json and dump.lammpstrj); the movie is written into it
    run: std::path::PathBuf,
}

fn movie(a: &MovieArgs) -> Result<(), Failure> {
    let summary: summary::RunSummary = files::read_json(&a.run.join(summary::SUMMARY))?;
    for f in movie::from_dump(&a.run, &summary.setup)? {
        println!("{}", a.run.join(f).display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => run::command(&a),
        Command::Sweep(a) => sweep::command(&a),
        Command::Merge(a) => sweep::merge_command(&a),
        Command::Plot(p) => match p.what {
            PlotCommand::Map(a) => maps::map_command(&a),
            PlotCommand::Series(a) => series::series_command(&a),
            PlotCommand::States(a) => maps::states_command(&a),
            PlotCommand::Replicates(a) => replicates::replicates_command(&a),
            PlotCommand::Movie(a) => movie(&a),
        },
        Command::Paper(a) => paper::command(&a),
        Command::Export(a) => export::command(&a),
        Command::Completions(a) => completions(&a),
        Command::Man(a) => man(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Stopped { signal, message }) => {
            eprintln!("stopped: {message}");
            ExitCode::from(u8::try_from(128 + signal).unwrap_or(1))
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(match e {
                Failure::Usage(_) => 2,
                _ => 1,
            })
        }
    }
}
