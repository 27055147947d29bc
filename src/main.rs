//! The aerorom command line: `serve` (the HTTP service), `realize` (the main job, in-process),
//! `reduce` (a model to a smaller one, in-process), `discretize` (a continuous model to a
//! discrete one, in-process), `compare` (methods side by side), `openapi`
//! (the published document).

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;

use aerorom::contract::dataset::{parse_dataset, DatasetLimits};
use aerorom::contract::discretize::{
    check_discretize_against_model, parse_discretize_options, run_discretize,
};
use aerorom::contract::jobs::engine_problem;
use aerorom::contract::model::run_realize;
use aerorom::contract::model::StoredModel;
use aerorom::contract::op4_dataset::{mkaero_cards, op4_dataset, Op4Fields, Op4Layout, Op4Request};
use aerorom::contract::options::{
    check_against_dataset, check_degree_against_dataset, parse_realize_options,
};
use aerorom::contract::quality::comparison_json;
use aerorom::contract::reduce::{
    check_against_model, parse_reduce_options, run_reduce, ModelFacts,
};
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
    /// Realize a dataset file (or a matrix of an OP4 file) and print its state space as JSON
    Realize {
        /// dataset in the format of POST /v1/datasets (or give --op4)
        #[arg(required_unless_present = "op4", conflicts_with = "op4")]
        dataset: Option<PathBuf>,
        /// realize options as a JSON object, e.g. '{"order": 8}'
        #[arg(long)]
        options: Option<String>,
        /// Mach number(s) at which to instantiate a parametric model (repeated or
        /// comma-separated); with --op4 also the Mach numbers of the matrix's blocks
        #[arg(long, value_delimiter = ',')]
        mach: Vec<f64>,
        /// an ASCII NASTRAN OUTPUT4 file instead of a dataset (as POST /v1/datasets with
        /// Content-Type application/x-nastran-op4)
        #[arg(long, requires = "matrix")]
        op4: Option<PathBuf>,
        /// with --op4: the name of the matrix in the file, e.g. QHH
        #[arg(long, requires = "op4")]
        matrix: Option<String>,
        /// with --op4: the reduced frequencies of the matrix's blocks, comma-separated
        #[arg(long, value_delimiter = ',', requires = "op4", required_unless_present_any = ["mkaero", "dataset"])]
        k: Vec<f64>,
        /// with --op4 in NASTRAN's layout (one record per (Mach, k), all of the same name):
        /// the MKAERO1 cards in file order as JSON, '[{"mach": [0.5], "k": [0.1, 0.3]}]'
        #[arg(long, requires = "op4", conflicts_with = "k")]
        mkaero: Option<String>,
        /// also write SVG plots of the model into this directory (created if missing):
        /// bode, sigma, poles, singular-values, error and, for a parametric model,
        /// mach-sweep, as GET /v1/models/{id}/plots/{kind}.svg draws them; a parametric
        /// model's bode, sigma and poles once per --mach, as KIND-mach-M.svg
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
    },
    /// Reduce a state-space model file and print the reduced state space as JSON
    Reduce {
        /// model in the format of POST /v1/models
        model: PathBuf,
        /// reduce options as a JSON object, e.g. '{"order": 20}' (order or tolerance required)
        #[arg(long)]
        options: Option<String>,
        /// Mach number of the instance to reduce (parametric models only; the same as
        /// `"mach"` in the options)
        #[arg(long)]
        mach: Option<f64>,
    },
    /// Discretize a continuous-time model file and print the discrete state space as JSON
    Discretize {
        /// model in the format of POST /v1/models
        model: PathBuf,
        /// discretize options as a JSON object, e.g. '{"sampling_time": 0.05}' (sampling_time
        /// required)
        #[arg(long)]
        options: Option<String>,
        /// Mach number of the instance to discretize (parametric models only; the same as
        /// `"mach"` in the options)
        #[arg(long)]
        mach: Option<f64>,
    },
    /// Assemble a structure with an aerodynamic model file (in reduced frequency) at one flight
    /// condition and print the aeroelastic state space in seconds as JSON
    Aeroelastic {
        /// aerodynamic model in the format of POST /v1/models
        model: PathBuf,
        /// aeroelastic options as a JSON object: structure, reference_length, density,
        /// velocity (all required), mach (parametric models)
        #[arg(long)]
        options: Option<String>,
        /// Mach number of the aerodynamic instance (parametric models only; the same as
        /// `"mach"` in the options)
        #[arg(long)]
        mach: Option<f64>,
    },
    /// Flutter analysis of a structure with a dataset (p-k) or a model (state space) file;
    /// prints the flutter result document
    Flutter {
        /// a dataset (POST /v1/datasets format) or a model (POST /v1/models format)
        input: PathBuf,
        /// flutter options as a JSON object: structure, reference_length, density,
        /// velocities (required), mach, method, tolerance
        #[arg(long)]
        options: Option<String>,
        /// Mach number(s) for a parametric input (repeated or comma-separated; the same as
        /// `"mach"` in the options)
        #[arg(long, value_delimiter = ',')]
        mach: Vec<f64>,
        /// an ASCII OUTPUT4 file whose MHH, KHH (and BHH) are the structure (instead of
        /// `"structure"` in the options), as POST /v1/structures reads it
        #[arg(long)]
        structure_op4: Option<PathBuf>,
    },
    /// Time response of a model file to piecewise-linear inputs; prints {"time", "outputs"}
    Simulate {
        /// model in the format of POST /v1/models
        model: PathBuf,
        /// JSON file: an array of n_steps rows of n_u inputs, or an object with `inputs` (and
        /// optionally `initial_state`)
        #[arg(long)]
        inputs: PathBuf,
        /// time step h in seconds between the input rows
        #[arg(long)]
        time_step: f64,
        /// Mach number of the instance (parametric models only)
        #[arg(long)]
        mach: Option<f64>,
    },
    /// Fit several methods at several numbers of states and print fit and held-out errors
    Compare {
        /// dataset in the format of POST /v1/datasets (non-parametric)
        dataset: PathBuf,
        /// comma-separated: loewner, minimum_state, roger
        #[arg(long, default_value = "loewner,minimum_state,roger")]
        methods: String,
        /// comma-separated numbers of states
        #[arg(long, default_value = "4,8,16")]
        states: String,
        /// further realize options shared by all methods, e.g. '{"polynomial_degree": 1}'
        #[arg(long)]
        options: Option<String>,
        /// print the table as JSON (the `quality.comparison` shape) instead of text
        #[arg(long)]
        json: bool,
    },
    /// Print the OpenAPI document
    Openapi,
    /// Write the option reference pages (realize.md, reduce.md, …) from the OpenAPI document
    /// into DIR (the repository's are in docs/)
    Docs { dir: PathBuf },
    /// Manage bearer tokens of the service
    Token {
        #[command(subcommand)]
        action: TokenAction,
    },
}

#[derive(Subcommand)]
enum TokenAction {
    /// Print {"secret", "config"}: a new secret (shown once) and the [[auth.tokens]] table
    /// to append to the configuration file
    Create {
        /// the token's name, unique; recorded as the owner of what it creates
        #[arg(long)]
        name: String,
        /// the tenant whose objects the token sees
        #[arg(long)]
        tenant: String,
        /// comma-separated: read, write, admin
        #[arg(long)]
        scopes: String,
    },
}

/// The option pages of the document this binary serves, written into `dir`.
fn write_option_docs(dir: &std::path::Path) -> Result<(), String> {
    let document: serde_json::Value = serde_json::from_str(&aerorom::service::openapi_json())
        .map_err(|e| format!("the OpenAPI document: {e}"))?;
    for (file, text) in aerorom::service::option_docs::pages(&document)? {
        let path = dir.join(file);
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    aerorom::numerics::threads::sequential_kernels();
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
        Command::Docs { dir } => match write_option_docs(&dir) {
            Ok(()) => ExitCode::SUCCESS,
            Err(message) => {
                eprintln!("aerorom docs: {message}");
                ExitCode::FAILURE
            }
        },
        Command::Token {
            action:
                TokenAction::Create {
                    name,
                    tenant,
                    scopes,
                },
        } => match aerorom::service::auth::create::create(&name, &tenant, &scopes) {
            Ok(json) => {
                println!("{json}");
                ExitCode::SUCCESS
            }
            Err(message) => {
                eprintln!("aerorom token create: {message}");
                ExitCode::from(2)
            }
        },
        Command::Realize {
            dataset,
            options,
            mach,
            op4,
            matrix,
            k,
            mkaero,
            plot,
        } => {
            let input = match (dataset, op4) {
                (_, Some(file)) => Input::Op4 {
                    file,
                    matrix: matrix.unwrap_or_default(),
                    k,
                    mkaero,
                },
                (Some(path), None) => Input::Dataset(path),
                (None, None) => Input::Dataset(PathBuf::new()),
            };
            report(realize(&input, options.as_deref(), &mach, plot.as_deref()))
        }
        Command::Reduce {
            model,
            options,
            mach,
        } => report(reduce(&model, options.as_deref(), mach)),
        Command::Discretize {
            model,
            options,
            mach,
        } => report(discretize(&model, options.as_deref(), mach)),
        Command::Aeroelastic {
            model,
            options,
            mach,
        } => report(aeroelastic(&model, options.as_deref(), mach)),
        Command::Flutter {
            input,
            options,
            mach,
            structure_op4,
        } => report(flutter(
            &input,
            options.as_deref(),
            &mach,
            structure_op4.as_ref(),
        )),
        Command::Simulate {
            model,
            inputs,
            time_step,
            mach,
        } => report(simulate(&model, &inputs, time_step, mach)),
        Command::Compare {
            dataset,
            methods,
            states,
            options,
            json,
        } => report(compare(
            &dataset,
            &methods,
            &states,
            options.as_deref(),
            json,
        )),
    }
}

/// Prints the output, or the problem document on standard error: exit 2 for invalid input.
fn report(result: Result<String, Problem>) -> ExitCode {
    match result {
        Ok(output) => {
            println!("{output}");
            ExitCode::SUCCESS
        }
        Err(problem) => {
            let text = serde_json::to_string_pretty(&problem.to_json()).unwrap_or_default();
            eprintln!("{text}");
            ExitCode::from(if problem.status < 500 { 2 } else { 1 })
        }
    }
}

/// `aerorom compare`: the same table as the realize option `compare`, for a person.
fn compare(
    path: &PathBuf,
    methods: &str,
    states: &str,
    options: Option<&str>,
    as_json: bool,
) -> Result<String, Problem> {
    let list = |text: &str| -> Vec<Value> {
        text.split(',')
            .map(str::trim)
            .filter(|t| !t.is_empty())
            .map(|t| t.parse::<u64>().map_or(Value::from(t), Value::from))
            .collect()
    };
    let mut options_value = read_options(options)?.unwrap_or_else(|| serde_json::json!({}));
    let Some(map) = options_value.as_object_mut() else {
        return Err(Problem::invalid_field("--options", "must be a JSON object"));
    };
    map.insert(
        "compare".into(),
        serde_json::json!({"methods": list(methods), "states": list(states)}),
    );
    let dataset = read_dataset(path)?;
    if dataset.parameter.is_some() {
        return Err(Problem::invalid_field(
            "dataset",
            "compare works on a non-parametric dataset",
        ));
    }
    let options = parse_realize_options(Some(&options_value)).map_err(|mut p| {
        for e in &mut p.errors {
            // the list's own entries (options.compare.methods[2]) are the flag's
            e.field = match e.field.as_str() {
                f if f.starts_with("options.compare.methods") => "--methods".into(),
                f if f.starts_with("options.compare.states") => "--states".into(),
                other => other.replacen("options.", "--options.", 1),
            };
        }
        p
    })?;
    let comparison = options
        .compare
        .clone()
        .unwrap_or(aerorom::numerics::jobs::Comparison {
            methods: Vec::new(),
            states: Vec::new(),
        });
    let response = aerorom::numerics::models::data::Response::from_data(&dataset.data, 0);
    let monitor = TerminalProgress::new("comparing");
    let rows = aerorom::numerics::jobs::realize::compare_methods(
        &response,
        &options.options,
        &comparison,
        &monitor,
    )
    .map_err(engine_problem)?;
    if as_json {
        let v: Vec<Value> = rows.iter().map(comparison_json).collect();
        return Ok(serde_json::to_string_pretty(&v).unwrap_or_default());
    }
    let mut out = format!(
        "{:<14} {:>6} {:>12} {:>12} {:>9}\n",
        "method", "states", "fit error", "held-out", "seconds"
    );
    let cell = |v: Option<f64>| v.map_or("-".to_string(), |e| format!("{e:.3e}"));
    for r in &rows {
        out.push_str(&format!(
            "{:<14} {:>6} {:>12} {:>12} {:>9.2}{}\n",
            r.method,
            r.states,
            cell(r.fit_error),
            cell(r.validation_error),
            r.seconds,
            r.note
                .as_ref()
                .map_or(String::new(), |n| format!("  ({n})")),
        ));
    }
    out.push_str(
        "fit error: worst ‖Ĥ − H‖_F/‖H‖_F at the data; held-out: the same at each interior \
         frequency, refitted without it\n",
    );
    Ok(out)
}

fn read_options(options: Option<&str>) -> Result<Option<Value>, Problem> {
    options
        .map(|text| {
            parse_json_lenient(text.as_bytes()).map_err(|mut p| {
                p.detail = format!("--options: {}", p.detail);
                p
            })
        })
        .transpose()
}

fn read_dataset(path: &PathBuf) -> Result<aerorom::contract::dataset::Dataset, Problem> {
    let bytes = std::fs::read(path).map_err(|e| {
        Problem::new(
            400,
            "cannot read the dataset",
            format!("{}: {e}", path.display()),
        )
    })?;
    parse_dataset(&bytes, DatasetLimits::default())
}

/// Progress on standard error for a person watching a terminal: one indicatif bar per stage
/// of the engine ("pencil", "singular values", "ODE form", …), each left finished on its line
/// when the next begins. Nothing when standard error is not a terminal, so logs and the
/// problem documents there stay plain.
struct TerminalProgress {
    what: &'static str,
    /// None when standard error is not a terminal
    bar: Option<Mutex<Option<ProgressBar>>>,
}

/// Steps of a bar: the fraction in thousandths.
const BAR_STEPS: u64 = 1000;

impl TerminalProgress {
    fn new(what: &'static str) -> Self {
        TerminalProgress {
            what,
            bar: std::io::stderr().is_terminal().then(|| Mutex::new(None)),
        }
    }

    fn start_bar(&self, stage: &str, position: u64) -> ProgressBar {
        let style = ProgressStyle::with_template("{prefix} {msg:<28} [{bar:32}] {percent:>3}%")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
        let bar = ProgressBar::new(BAR_STEPS)
            .with_style(style)
            .with_prefix(self.what)
            .with_message(stage.to_string());
        bar.set_position(position);
        bar
    }
}

impl Monitor for TerminalProgress {
    fn stage(&self, name: &'static str) {
        let Some(Ok(mut current)) = self.bar.as_ref().map(|b| b.lock()) else {
            return;
        };
        let position = current.as_ref().map_or(0, ProgressBar::position);
        if let Some(done) = current.take() {
            done.finish();
        }
        *current = Some(self.start_bar(name, position));
    }

    fn progress(&self, fraction: f64) {
        let Some(Ok(mut current)) = self.bar.as_ref().map(|b| b.lock()) else {
            return;
        };
        let bar = current.get_or_insert_with(|| self.start_bar("", 0));
        bar.set_position((fraction.clamp(0.0, 1.0) * BAR_STEPS as f64) as u64);
    }

    fn is_cancelled(&self) -> bool {
        false
    }
}

impl Drop for TerminalProgress {
    fn drop(&mut self) {
        if let Some(Ok(mut current)) = self.bar.as_ref().map(|b| b.lock()) {
            if let Some(bar) = current.take() {
                bar.finish();
            }
        }
    }
}

/// What `aerorom realize` reads.
enum Input {
    Dataset(PathBuf),
    Op4 {
        file: PathBuf,
        matrix: String,
        k: Vec<f64>,
        mkaero: Option<String>,
    },
}

/// The matrix of an OP4 file as a dataset, as `POST /v1/datasets` reads it; errors name the
/// command's options.
fn read_op4_dataset(
    file: &PathBuf,
    matrix: &str,
    k: &[f64],
    mkaero: Option<&str>,
    mach: &[f64],
) -> Result<aerorom::contract::dataset::Dataset, Problem> {
    let bytes = std::fs::read(file).map_err(|e| {
        Problem::new(
            400,
            "cannot read the OP4 file",
            format!("{}: {e}", file.display()),
        )
    })?;
    let fields = Op4Fields::COMMAND_LINE;
    let layout = match mkaero {
        Some(cards) => Op4Layout::Records {
            mkaero: mkaero_cards(cards, fields.mkaero)?,
        },
        None => Op4Layout::Wide {
            k: k.to_vec(),
            mach: (!mach.is_empty()).then(|| mach.to_vec()),
        },
    };
    let request = Op4Request {
        matrix: matrix.to_string(),
        layout,
        name: None,
        fields,
    };
    op4_dataset(&bytes, &request, DatasetLimits::default()).map(|(dataset, _)| dataset)
}

fn realize(
    input: &Input,
    options: Option<&str>,
    mach: &[f64],
    plot: Option<&Path>,
) -> Result<String, Problem> {
    let dataset = match input {
        Input::Dataset(path) => read_dataset(path)?,
        Input::Op4 {
            file,
            matrix,
            k,
            mkaero,
        } => read_op4_dataset(file, matrix, k, mkaero.as_deref(), mach)?,
    };
    // one Mach number of an OP4 file's blocks makes a non-parametric dataset, realized as is
    let mach: &[f64] = match input {
        Input::Op4 { .. } if dataset.parameter.is_none() => &[],
        _ => mach,
    };
    let options_value = read_options(options)?;
    let options = parse_realize_options(options_value.as_ref())?;
    let parametric = dataset.parameter.is_some();
    check_against_dataset(&options, parametric)?;
    check_degree_against_dataset(&options, dataset.data.samples.len())?;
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
    let monitor = TerminalProgress::new("realizing");
    let model = run_realize(&dataset, &options, &monitor).map_err(engine_problem)?;
    if let Some(dir) = plot {
        write_plots(dir, &model, &dataset, mach)?;
    }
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

/// `aerorom reduce`: the reduce job in-process on a model file in the format of
/// `POST /v1/models`; prints the reduced state space with its quality block.
fn reduce(path: &PathBuf, options: Option<&str>, mach: Option<f64>) -> Result<String, Problem> {
    let Some(mut options) = read_options(options)? else {
        return Err(Problem::invalid_field(
            "--options",
            "is required: a JSON object with `order` or `tolerance`, e.g. '{\"order\": 20}'",
        ));
    };
    with_mach(&mut options, mach)?;
    let model = read_model(path)?;
    let named = |p| mach_named(p, mach);
    let job = parse_reduce_options(Some(&options)).map_err(named)?;
    check_against_model(&job, &ModelFacts::of(&model), "time").map_err(named)?;
    let monitor = TerminalProgress::new("reducing");
    let reduced = run_reduce(&model, &job, "time", &monitor).map_err(named)?;
    let output = reduced
        .instantiate(None, None)?
        .state_space_with_quality_json(None);
    Ok(serde_json::to_string_pretty(&output).unwrap_or_default())
}

/// `aerorom discretize`: the discretize job in-process on a model file in the format of
/// `POST /v1/models`; prints the discrete state space with its quality block. Errors about
/// the model itself name `model` (the file).
fn discretize(path: &PathBuf, options: Option<&str>, mach: Option<f64>) -> Result<String, Problem> {
    let Some(mut options) = read_options(options)? else {
        return Err(Problem::invalid_field(
            "--options",
            "is required: a JSON object with `sampling_time` (seconds), e.g. \
             '{\"sampling_time\": 0.05}'",
        ));
    };
    with_mach(&mut options, mach)?;
    let model = read_model(path)?;
    let named = |p| mach_named(p, mach);
    let job = parse_discretize_options(Some(&options)).map_err(named)?;
    check_discretize_against_model(&job, &ModelFacts::of(&model), "model").map_err(named)?;
    let monitor = TerminalProgress::new("discretizing");
    let discrete = run_discretize(&model, &job, "model", &monitor).map_err(named)?;
    let output = discrete
        .instantiate(None, None)?
        .state_space_with_quality_json(None);
    Ok(serde_json::to_string_pretty(&output).unwrap_or_default())
}

/// `aerorom aeroelastic`: the aeroelastic job in-process; prints the aeroelastic state space.
fn aeroelastic(
    path: &PathBuf,
    options: Option<&str>,
    mach: Option<f64>,
) -> Result<String, Problem> {
    use aerorom::contract::aeroelastic::{parse_aeroelastic_options, run_aeroelastic};
    let Some(mut options) = read_options(options)? else {
        return Err(Problem::invalid_field(
            "--options",
            "is required: a JSON object with structure, reference_length, density and velocity",
        ));
    };
    with_mach(&mut options, mach)?;
    let model = read_model(path)?;
    let named = |p| mach_named(p, mach);
    let job = parse_aeroelastic_options(Some(&options)).map_err(named)?;
    let monitor = TerminalProgress::new("assembling");
    let made = run_aeroelastic(&model, &job, "model", &monitor).map_err(named)?;
    let output = made
        .instantiate(None, None)?
        .state_space_with_quality_json(None);
    Ok(serde_json::to_string_pretty(&output).unwrap_or_default())
}

/// `aerorom flutter`: a dataset file (it has `frequencies`) by p-k, a model file by the
/// state-space eigenvalues (defaults; `method` chooses); prints the flutter result document.
fn flutter(
    path: &PathBuf,
    options: Option<&str>,
    mach: &[f64],
    structure_op4: Option<&PathBuf>,
) -> Result<String, Problem> {
    use aerorom::contract::aeroelastic::{
        parse_flutter_options, run_flutter_dataset, run_flutter_model,
    };
    let Some(mut options) = read_options(options)? else {
        return Err(Problem::invalid_field(
            "--options",
            "is required: a JSON object with structure, reference_length, density and velocities",
        ));
    };
    if let Some(file) = structure_op4 {
        insert_op4_structure(&mut options, file)?;
    }
    if !mach.is_empty() {
        let Some(map) = options.as_object_mut() else {
            return Err(Problem::invalid_field("--options", "must be a JSON object"));
        };
        if map.get("mach").is_some_and(|v| !v.is_null()) {
            return Err(Problem::invalid_field(
                "--mach",
                "the Mach number is given in --options already: give it once",
            ));
        }
        map.insert("mach".into(), serde_json::json!(mach));
    }
    let bytes = std::fs::read(path).map_err(|e| {
        Problem::new(
            400,
            "cannot read the input",
            format!("{}: {e}", path.display()),
        )
    })?;
    let value = parse_json_lenient(&bytes)?;
    let named = |mut p: Problem| {
        for e in p
            .errors
            .iter_mut()
            .filter(|e| !mach.is_empty() && e.field.starts_with("options.mach"))
        {
            e.field = "--mach".into();
        }
        p
    };
    let monitor = TerminalProgress::new("flutter");
    let result = if value.get("frequencies").is_some() {
        let dataset = parse_dataset(&bytes, DatasetLimits::default())?;
        let job = parse_flutter_options(Some(&options), false).map_err(named)?;
        run_flutter_dataset(&dataset, &job, "input", &monitor).map_err(named)?
    } else {
        let model = StoredModel::import(&value)?;
        let job = parse_flutter_options(Some(&options), true).map_err(named)?;
        run_flutter_model(&model, &job, "input", &monitor).map_err(named)?
    };
    Ok(serde_json::to_string_pretty(&result).unwrap_or_default())
}

/// `--structure-op4`: the options' `structure` from MHH, KHH (and BHH) of an OUTPUT4 file.
fn insert_op4_structure(options: &mut serde_json::Value, file: &PathBuf) -> Result<(), Problem> {
    use aerorom::contract::op4_structure::{op4_structure, Op4StructureRequest};
    let Some(map) = options.as_object_mut() else {
        return Err(Problem::invalid_field("--options", "must be a JSON object"));
    };
    if map.contains_key("structure") {
        return Err(Problem::invalid_field(
            "--structure-op4",
            "the options give a structure already: give it once",
        ));
    }
    let bytes = std::fs::read(file).map_err(|e| {
        Problem::new(
            400,
            "cannot read the input",
            format!("{}: {e}", file.display()),
        )
    })?;
    let structure =
        op4_structure(&bytes, &Op4StructureRequest::from_query(|_| None)).map_err(|mut p| {
            for e in &mut p.errors {
                e.field = format!("--structure-op4 ({})", e.field);
            }
            p
        })?;
    map.insert(
        "structure".into(),
        serde_json::to_value(structure).unwrap_or_default(),
    );
    Ok(())
}

/// `aerorom simulate`: the time response of a model file; prints `{"time", "outputs"}`.
fn simulate(
    path: &PathBuf,
    inputs: &PathBuf,
    time_step: f64,
    mach: Option<f64>,
) -> Result<String, Problem> {
    use aerorom::contract::aeroelastic::{parse_simulate_request, run_simulate};
    let model = read_model(path)?;
    let bytes = std::fs::read(inputs).map_err(|e| {
        Problem::new(
            400,
            "cannot read the inputs",
            format!("{}: {e}", inputs.display()),
        )
    })?;
    let value = parse_json_lenient(&bytes)?;
    let mut body = match value {
        Value::Object(map) => Value::Object(map),
        rows => serde_json::json!({"inputs": rows}),
    };
    body["time_step"] = serde_json::json!(time_step);
    if let Some(m) = mach {
        body["mach"] = serde_json::json!(m);
    }
    let request = parse_simulate_request(&body)?;
    let response = run_simulate(&model, &request)?;
    Ok(serde_json::to_string(&response).unwrap_or_default())
}

/// `--mach` of `reduce` and `discretize` goes into the job's options as `mach`, given once.
fn with_mach(options: &mut Value, mach: Option<f64>) -> Result<(), Problem> {
    let Some(m) = mach else {
        return Ok(());
    };
    let Some(map) = options.as_object_mut() else {
        return Err(Problem::invalid_field("--options", "must be a JSON object"));
    };
    if map.get("mach").is_some_and(|v| !v.is_null()) {
        return Err(Problem::invalid_field(
            "--mach",
            "the Mach number is given in --options already: give it once",
        ));
    }
    map.insert("mach".into(), serde_json::json!(m));
    Ok(())
}

/// A Mach number given as `--mach` is named so in the errors.
fn mach_named(mut p: Problem, mach: Option<f64>) -> Problem {
    for e in p
        .errors
        .iter_mut()
        .filter(|e| mach.is_some() && e.field == "options.mach")
    {
        e.field = "--mach".into();
    }
    p
}

/// A model file in the format of `POST /v1/models`, validated as the service validates it.
fn read_model(path: &PathBuf) -> Result<StoredModel, Problem> {
    let bytes = std::fs::read(path).map_err(|e| {
        Problem::new(
            400,
            "cannot read the model",
            format!("{}: {e}", path.display()),
        )
    })?;
    let value = parse_json_lenient(&bytes).map_err(|mut p| {
        p.detail = format!("{}: {}", path.display(), p.detail);
        p
    })?;
    StoredModel::import(&value)
}

/// `realize --plot DIR`: every plot kind that applies to the model, with default options; a
/// parametric model's Mach-dependent kinds once per `--mach`. The file names go to standard
/// error, so that standard output stays the JSON.
fn write_plots(
    dir: &Path,
    model: &StoredModel,
    dataset: &aerorom::contract::dataset::Dataset,
    mach: &[f64],
) -> Result<(), Problem> {
    use aerorom::plots::{applicable, render, PlotOptions, Subject};
    let cannot = |e: std::io::Error| {
        Problem::new(
            500,
            "cannot write the plots",
            format!("{}: {e}", dir.display()),
        )
    };
    std::fs::create_dir_all(dir).map_err(cannot)?;
    let subject = Subject {
        model,
        data: Some(&dataset.data),
        no_data: String::new(),
    };
    let parametric = subject.is_parametric();
    for kind in applicable(&subject) {
        let runs: Vec<(String, PlotOptions)> = if parametric && kind.needs_one_mach() {
            mach.iter()
                .map(|&m| {
                    let options = PlotOptions {
                        mach: vec![m],
                        ..PlotOptions::default()
                    };
                    (format!("{}-mach-{m}.svg", kind.as_str()), options)
                })
                .collect()
        } else {
            vec![(format!("{}.svg", kind.as_str()), PlotOptions::default())]
        };
        for (name, options) in runs {
            let svg = render(kind, &subject, &options)?;
            let file = dir.join(&name);
            std::fs::write(&file, svg).map_err(cannot)?;
            eprintln!("wrote {}", file.display());
        }
    }
    Ok(())
}
