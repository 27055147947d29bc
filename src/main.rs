//! The aerorom command line: `serve` (the HTTP service), `realize` (the main job, in-process),
//! `openapi` (the published document).

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use serde_json::Value;

use aerorom::contract::dataset::{parse_dataset, DatasetLimits};
use aerorom::contract::jobs::engine_problem;
use aerorom::contract::model::run_realize;
use aerorom::contract::options::{check_against_dataset, parse_realize_options};
use aerorom::contract::{parse_json_lenient, Problem};
use aerorom::numerics::Monitor;

#[derive(Parser)]
#[command(
    name = "aerorom",
    version,
    about = "Reduced-order state-space models from frequency-response data"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the HTTP service (embedded SQLite store by default)
    Serve {
        /// configuration file in the format of config/default.toml
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Realize a dataset file and print its state space as JSON
    Realize {
        /// dataset in the format of POST /v1/datasets
        dataset: PathBuf,
        /// realize options as a JSON object, e.g. '{"order": 8}'
        #[arg(long)]
        options: Option<String>,
        /// Mach number(s) at which to instantiate a parametric model
        #[arg(long)]
        mach: Vec<f64>,
    },
    /// Print the OpenAPI document
    Openapi,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Serve { config } => match aerorom::service::serve(config) {
            Ok(()) => ExitCode::SUCCESS,
            Err(message) => {
                eprintln!("aerorom serve: {message}");
                ExitCode::FAILURE
            }
        },
        Command::Openapi => {
            println!("{}", aerorom::service::openapi_json());
            ExitCode::SUCCESS
        }
        Command::Realize {
            dataset,
            options,
            mach,
        } => match realize(&dataset, options.as_deref(), &mach) {
            Ok(output) => {
                println!("{output}");
                ExitCode::SUCCESS
            }
            Err(problem) => {
                let text = serde_json::to_string_pretty(&problem.to_json()).unwrap_or_default();
                eprintln!("{text}");
                ExitCode::from(if problem.status < 500 { 2 } else { 1 })
            }
        },
    }
}

/// Progress on standard error, for a person watching a terminal.
struct TerminalProgress {
    visible: bool,
}

impl Monitor for TerminalProgress {
    fn progress(&self, fraction: f64) {
        if self.visible {
            eprint!("\rrealizing: {:>3.0}%", 100.0 * fraction);
            if fraction >= 1.0 {
                eprintln!();
            }
        }
    }

    fn is_cancelled(&self) -> bool {
        false
    }
}

fn realize(path: &PathBuf, options: Option<&str>, mach: &[f64]) -> Result<String, Problem> {
    let bytes = std::fs::read(path).map_err(|e| {
        Problem::new(
            400,
            "cannot read the dataset",
            format!("{}: {e}", path.display()),
        )
    })?;
    let dataset = parse_dataset(&bytes, DatasetLimits::default())?;
    let options_value = options
        .map(|text| {
            parse_json_lenient(text.as_bytes()).map_err(|mut p| {
                p.detail = format!("--options: {}", p.detail);
                p
            })
        })
        .transpose()?;
    let options = parse_realize_options(options_value.as_ref())?;
    let parametric = dataset.parameter.is_some();
    check_against_dataset(&options, parametric)?;
    if parametric && mach.is_empty() {
        return Err(Problem::invalid_field(
            "--mach",
            "a parametric dataset needs at least one --mach",
        ));
    }
    if !parametric && !mach.is_empty() {
        return Err(Problem::invalid_field(
            "--mach",
            "only for a parametric dataset",
        ));
    }
    let monitor = TerminalProgress {
        visible: std::io::stderr().is_terminal(),
    };
    let model = run_realize(&dataset, &options, &monitor).map_err(engine_problem)?;
    let output: Value = if parametric {
        let instances: Result<Vec<Value>, Problem> = mach
            .iter()
            .map(|&m| {
                Ok(model
                    .instantiate(Some(m), None)?
                    .state_space_with_quality_json(None))
            })
            .collect();
        Value::Array(instances?)
    } else {
        model
            .instantiate(None, None)?
            .state_space_with_quality_json(None)
    };
    Ok(serde_json::to_string_pretty(&output).unwrap_or_default())
}
