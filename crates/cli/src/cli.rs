//! Command-line grammar of the commands that share flags (raw flags; validation happens
//! when they become a scenario). The subcommand enum is in `main.rs`; commands whose
//! flags are their own keep them beside their code under `cmd/`.

use std::path::PathBuf;

use clap::Args;

/// `plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The study file.
    pub study: PathBuf,
    /// Override the file's replicate count.
    #[arg(long)]
    pub replicates: Option<u64>,
    /// Threads assumed for the estimate (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// `run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The study file.
    pub study: PathBuf,
    /// Output folder (new, or the same folder with --resume).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Override the file's replicate count (a quick look).
    #[arg(long)]
    pub replicates: Option<u64>,
    /// Continue an interrupted run in DIR from its last complete chunk.
    #[arg(long)]
    pub resume: bool,
    /// Run only shard K of N (0-based; chunk k belongs to shard k mod N); join with `merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Exit 1 when a job diverged (left the model's range). Without it a diverged job
    /// is a result like any other, counted in the summary line, and the exit code is 0.
    #[arg(long)]
    pub fail_on_diverged: bool,
    /// Jobs of a cell in SIMD lanes (`on`, the default) or one by one (`off`; also
    /// `ROLLSWEEP_LANES=off`): the same bytes either way.
    #[arg(long, value_enum)]
    pub lanes: Option<Lanes>,
}

/// `--lanes`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Lanes {
    /// Jobs in SIMD lanes (every stepping loop has a lane kernel).
    On,
    /// One job at a time.
    Off,
}

/// `merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Output folder (new).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Shard folders, each from `run --shard K/N`.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Exit 1 when a job diverged (left the model's range). Without it a diverged job
    /// is a result like any other, counted in the summary line, and the exit code is 0.
    #[arg(long)]
    pub fail_on_diverged: bool,
}

/// Flags that describe one scenario (case + road); each maps to a key of the scenario
/// TOML, so `--set KEY=VALUE` reaches every other parameter.
#[derive(Debug, Args, Clone, Default)]
pub struct ScenarioArgs {
    /// A scenario TOML file (case keys at the top level, an optional [road] table); flags
    /// override it.
    #[arg(long, value_name = "FILE")]
    pub case: Option<PathBuf>,
    /// Tyre preset: A (default, grip-calibrated), A-table2, B.
    #[arg(long)]
    pub tyre: Option<String>,
    /// Forward speed [km/h] (default 54).
    #[arg(long, allow_hyphen_values = true)]
    pub speed_kmh: Option<f64>,
    /// Manoeuvre: fishhook (default), sis, j_turn, sine_with_dwell, step_steer, slalom, straight.
    #[arg(long)]
    pub manoeuvre: Option<String>,
    /// Handwheel amplitude [deg]; default: NHTSA rule from a simulated SIS test.
    #[arg(long, allow_hyphen_values = true)]
    pub amplitude_deg: Option<f64>,
    /// Handwheel / road-wheel ratio (default 16).
    #[arg(long, allow_hyphen_values = true)]
    pub steering_ratio: Option<f64>,
    /// Time of the first steer [s] (default 1).
    #[arg(long, allow_hyphen_values = true)]
    pub start_s: Option<f64>,
    /// First steer direction: left (default) or right.
    #[arg(long)]
    pub direction: Option<String>,
    /// Integration step [s]. Default: 0.01 (RK4) without a road or on a periodic road;
    /// on an ISO road the rough-road rule (Adams-Bashforth at a quarter of the step):
    /// 0.0125 up to 54 km/h on classes A-C, falling as speed^-1.5 above, half on
    /// class D, a quarter on E-H.
    #[arg(long, allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// Simulated time [s] (default 10).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Tyre contact: linear (default, the paper) or unilateral.
    #[arg(long)]
    pub contact: Option<String>,
    /// Roll equation: small_angle (default, the paper's (8)) or full ((7)).
    #[arg(long)]
    pub roll_equation: Option<String>,
    /// Slip angles: small_angle (default) or atan.
    #[arg(long)]
    pub slip_angle: Option<String>,
    /// Stop the run at the first two-wheel lift-off.
    #[arg(long)]
    pub stop_at_lift_off: bool,
    /// Road: none (default), periodic or iso. Resets the road's other keys to defaults.
    #[arg(long)]
    pub road: Option<String>,
    /// ISO 8608 class A..H (default C).
    #[arg(long)]
    pub class: Option<String>,
    /// Left/right coherence profile: coh1, coh2, coh3 (default), coh4.
    #[arg(long)]
    pub coherence: Option<String>,
    /// Coherence mode: paper (default) or psd_preserving.
    #[arg(long)]
    pub mode: Option<String>,
    /// Left/right phase difference sigma of the road [deg]: of a periodic road (implies
    /// --road periodic), or in freq-response of the road input (default 180; 0 excites
    /// no roll).
    #[arg(long, allow_hyphen_values = true)]
    pub phase_deg: Option<f64>,
    /// Periodic road: phase of the road at t = 0 [deg].
    #[arg(long, allow_hyphen_values = true)]
    pub road_phase_deg: Option<f64>,
    /// Periodic road: wavelength [m].
    #[arg(long, allow_hyphen_values = true)]
    pub wavelength_m: Option<f64>,
    /// Periodic road: amplitude G0 [m].
    #[arg(long, allow_hyphen_values = true)]
    pub amplitude_m: Option<f64>,
    /// Road seed (ISO roads), 0 .. 2^63-1.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_seed)]
    pub seed: Option<u64>,
    /// Any other scenario key, e.g. `vehicle.cg_height_m=0.55`, `road.rear_delay="pade"`
    /// (TOML value syntax; a bare word is taken as a string). Repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// `simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// The scenario.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Print one JSON object instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Write the time history to FILE.parquet or FILE.csv.
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Exit 1 when the run diverged (left the model's range); without it a diverged
    /// run is a result and the exit code is 0.
    #[arg(long)]
    pub fail_on_diverged: bool,
}

/// `modal`.
#[derive(Debug, Args)]
pub struct ModalArgs {
    /// Vehicle overrides, e.g. `vehicle.roll_inertia_kgm2=600`; or a scenario file.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Count the gravity term ms g d as a (negative) roll stiffness (the paper's (16)
    /// leaves it out).
    #[arg(long)]
    pub with_gravity: bool,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// `freq-response`.
#[derive(Debug, Args)]
pub struct FreqArgs {
    /// Vehicle overrides or a scenario file.
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Lowest frequency [Hz].
    #[arg(long, default_value_t = 0.2)]
    pub f_min: f64,
    /// Highest frequency [Hz].
    #[arg(long, default_value_t = 20.0)]
    pub f_max: f64,
    /// Number of log-spaced frequencies.
    #[arg(long, default_value_t = 400)]
    pub points: usize,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// `calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Write the regenerated tyres.toml and calibration.toml into this folder
    /// (normally crates/model/data).
    #[arg(long, value_name = "DIR")]
    pub write: Option<PathBuf>,
    /// The parameters to fit: grip (tyre grip scale), sis (fishhook SIS multiplier),
    /// rate (fishhook handwheel rate), ratio (steering ratio; the shipped fit keeps it
    /// at 16: for the fishhook, a ratio is equivalent to a rate, see calibrate.rs).
    #[arg(long, value_delimiter = ',', default_value = "grip,sis,rate")]
    pub free: Vec<String>,
    /// JSON output.
    #[arg(long)]
    pub json: bool,
}

/// `road`.
#[derive(Debug, Args)]
pub struct RoadArgs {
    /// The scenario (its road, speed, wheelbase, duration and seed are used).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Output file (.parquet or .csv) for the profile.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Sampling step of the written profile [s] (default: the scenario's dt).
    #[arg(long, allow_hyphen_values = true)]
    pub sample_dt: Option<f64>,
    /// Estimate PSD and coherence over many seeds and compare with ISO 8608 and |G31|.
    #[arg(long)]
    pub check: bool,
    /// Seeds for --check.
    #[arg(long, default_value_t = 200)]
    pub seeds: u64,
    /// JSON output: the check's report, or what --out wrote.
    #[arg(long)]
    pub json: bool,
}

/// A `--seed`: a whole number in 0 ..= 2^63-1 (the range every seed of a study has), so
/// that `-1` or `1.5` are refused with the range rather than a parse message.
fn parse_seed(text: &str) -> Result<u64, String> {
    text.parse::<u64>()
        .ok()
        .filter(|&s| s <= i64::MAX as u64)
        .ok_or_else(|| "must be a whole number in 0 ..= 2^63-1 (9223372036854775807)".into())
}
