//! The command line: every subcommand is listed here, including those that
//! later issues implement (they answer "not implemented yet" with exit 2 for now).

use std::num::NonZeroU32;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use groundtrack_registry::{ExperienceMode, HeadingFrom, QuadrantRule};
use groundtrack_sim::{Imperfection, VehicleModel};

use crate::files::output_file::Overwrite;
use crate::relative_search::RelativeSearch;

/// Teach-and-repeat path tracking with only a downward-facing camera.
#[derive(Debug, Parser)]
#[command(name = "groundtrack", version, about)]
pub struct Cli {
    /// More messages on standard error: -v info, -vv debug, -vvv trace (default: warnings;
    /// RUST_LOG is read when no -v is given).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// What to do (default: `sim`, the simulated demo).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
// Parsed once per process: the size of its largest variant costs nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a scenario: teach it with the virtual pilot, then repeat it.
    Sim(SimArgs),
    /// Run the relative search on a directory of frames and write the trajectory as CSV.
    Track(TrackArgs),
    /// Run the pipeline on a recorded MCAP log.
    Replay(ReplayArgs),
    /// Run on the vehicle (V4L2 camera, serial microcontroller).
    Run(RunArgs),
    /// A virtual microcontroller on a pseudo-terminal or a serial port, its buttons and RC
    /// from a script.
    McuSim(McuSimArgs),
    /// Calibrate the vehicle: `flat-field`, `scale` or `speed`.
    Calibrate(CalibrateArgs),
    /// Inspect a recorded path.
    Path(PathArgs),
    /// Run the paper's experiments and write a report with figures.
    Eval(EvalArgs),
    /// Will this floor work? Assess a photograph of it.
    Assess(AssessArgs),
}

/// `groundtrack sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// Scenario: straight, indoor, outdoor or carpet.
    #[arg(long, default_value = "indoor")]
    pub scenario: String,
    /// A floor texture image (may repeat): replaces the scenario's textures in order; one
    /// alone covers the whole floor.
    #[arg(long = "texture", value_name = "PNG")]
    pub textures: Vec<PathBuf>,
    /// Scale of the `--texture` images.
    #[arg(long, default_value_t = 0.390625, value_name = "F")]
    pub texture_mm_per_px: f64,
    /// Round trips to repeat (a half trip ends at the goal: 10.5 is 21 legs).
    #[arg(long, default_value_t = 2.0)]
    pub trips: f64,
    /// Repeat this many days after teaching: 1, the next day, leaves and dirt on the
    /// floor and duller light (the outdoor scenario's repeat without it); later, some of
    /// them moved, more come, spots scuffed, other light (docs/floors.md).
    #[arg(long, value_name = "N", value_parser = parse_day)]
    pub day: Option<NonZeroU32>,
    /// Wet patches along the path (darker, flatter, the LEDs glinting in them); the next
    /// day unless --day says otherwise.
    #[arg(long)]
    pub wet: bool,
    /// A thin cover of sand over 4 m of each 30.4 m; the next day unless --day says
    /// otherwise.
    #[arg(long)]
    pub sand: bool,
    /// Seed of the simulated world.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The simulated vehicle: a vehicle seed (its servos' trim, dead band and play, its
    /// ESC's dead zone and curve, its battery's sag, its camera's mount and latency, drawn
    /// from docs/vehicle.md's ranges), or "ideal" (actuators that do exactly what they are
    /// told).
    #[arg(long, default_value = "1", value_name = "SEED|ideal")]
    pub vehicle: VehicleModel,
    /// Switch one of the vehicle's imperfections off (repeat for more), to measure what it
    /// costs: trim, dead-band, backlash, servo-lag, steering-gain, esc, sag, camera-mount or
    /// frame-latency (docs/vehicle.md).
    #[arg(long, value_name = "IMPERFECTION")]
    pub without: Vec<Imperfection>,
    /// Write the report JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Keep the taught path in this file.
    #[arg(long, value_name = "FILE", conflicts_with = "path")]
    pub save_path: Option<PathBuf>,
    /// Skip teaching and repeat this saved path.
    #[arg(long, value_name = "FILE")]
    pub path: Option<PathBuf>,
    /// Log the run to an MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    pub log: Option<PathBuf>,
    /// Log every Nth frame's image (0: none).
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub log_images: u32,
    /// Replace output files that exist (each kept until its new one is complete).
    #[arg(long)]
    pub overwrite: bool,
    /// The debug window.
    #[command(flatten)]
    pub window: WindowArgs,
    /// With --ui: no virtual pilot; teach by driving with the keyboard (REC … STOP in the
    /// window), then PLAY where the vehicle stands.
    #[arg(long, requires = "ui", conflicts_with = "path")]
    pub by_hand: bool,
    /// Only drive the route with the virtual pilot (no localization, no repeat): nothing
    /// of a repeat's (a report, a path, a log) is made.
    #[arg(long, conflicts_with_all = ["report", "save_path", "path", "log"])]
    pub drive_only: bool,
    /// With --drive-only: write PNG frames and a CSV of the true poses into this directory.
    #[arg(long, value_name = "DIR", requires = "drive_only")]
    pub dump_frames: Option<PathBuf>,
    /// With --drive-only: write the pilot's RC and buttons as a `mcu-sim --script` that
    /// teaches the route and then presses PLAY.
    #[arg(long, value_name = "FILE", requires = "drive_only")]
    pub mcu_script: Option<PathBuf>,
    /// With --dump-frames: write every Nth frame.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub every: u32,
    /// The relative search: ours, or the paper's as published (to compare).
    #[arg(long, value_enum, default_value_t = RelativeSearch::Ours)]
    pub search: RelativeSearch,
    /// The steering law: along the taught curve, or the paper's (to compare).
    #[arg(long, value_enum, default_value_t = SteeringLaw::Curve)]
    pub law: SteeringLaw,
    /// Take each absolute search's result no sooner than this after its frame (a slower
    /// computer's search: the paper's took 200 ms).
    #[arg(long, default_value_t = 0, value_name = "MS",
          value_parser = clap::value_parser!(u32).range(0..=2000))]
    pub search_late_ms: u32,
    /// Which quadrants of an absolute search must agree: three-nearby (all four, or three
    /// near the estimate when the floor changed under the fourth), two-nearby (or else two
    /// close to it, when it changed under two: with --cap-dn 25), all-four (the paper's)
    /// or off (to show what the rule prevents).
    #[arg(long, default_value = "three-nearby", value_name = "RULE",
          value_parser = |s: &str| s.parse::<QuadrantRule>())]
    pub quadrant_rule: QuadrantRule,
    /// How the estimate takes an accepted search's turn: filtered (weighed against the
    /// relative search's heading, which drifts far less over 5 cm) or search (whole, as the
    /// paper's eq. 5).
    #[arg(long, default_value = "filtered", value_name = "WAY",
          value_parser = |s: &str| s.parse::<HeadingFrom>())]
    pub heading: HeadingFrom,
    /// Whether the path learns from the repeat: off (the taught images alone, as the
    /// paper) or learn (search with the ground as earlier repeats found it, and keep how it
    /// looks now; appended to --path's file, or --save-path's).
    #[arg(long, default_value = "off", value_name = "MODE",
          value_parser = |s: &str| s.parse::<ExperienceMode>())]
    pub experiences: ExperienceMode,
    /// Each pixel's difference counts at most this much in the absolute search, DN (255: in
    /// full; 25 for floors that change, decision 0036).
    #[arg(long, default_value_t = 255, value_name = "DN",
          value_parser = clap::value_parser!(u8).range(1..=255))]
    pub cap_dn: u8,
    /// The repeat's cruise speed, m/s (the paper's 0.26; the pilot teaches at that).
    #[arg(long, default_value_t = 0.26, value_name = "M/S", value_parser = cruise_mps)]
    pub cruise_mps: f64,
}

/// A cruise speed within `bounds::CRUISE_MPS`.
fn cruise_mps(text: &str) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|e| format!("{e}"))?;
    crate::bounds::CRUISE_MPS.check(v)
}

/// Days after teaching, 1 to [`MAX_DAY`].
fn parse_day(text: &str) -> Result<NonZeroU32, String> {
    match text.parse::<u32>() {
        Ok(day @ 1..=MAX_DAY) => Ok(NonZeroU32::MIN.saturating_add(day - 1)),
        _ => Err(format!("expected a day from 1 to {MAX_DAY}")),
    }
}

/// The latest day `sim --day` simulates.
pub const MAX_DAY: u32 = 365;

/// A steering law, as `sim --law` names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SteeringLaw {
    /// Along the taught path as a continuous curve (method.md §5b).
    Curve,
    /// The paper's, towards the next way point (method.md §5).
    Paper,
}

impl SteeringLaw {
    /// The law with its default parameters.
    pub fn law(self) -> groundtrack_control::Law {
        match self {
            SteeringLaw::Curve => groundtrack_control::ControlParams::default().law,
            SteeringLaw::Paper => groundtrack_control::Law::Paper,
        }
    }
}

/// `groundtrack track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// Directory of PNG frames, read in name order.
    #[arg(long)]
    pub frames: PathBuf,
    /// Ground size of a pixel.
    #[arg(long, default_value_t = 0.390625, value_name = "F")]
    pub mm_per_px: f64,
    /// Output CSV (standard output when absent).
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Replace output files that exist (each kept until its new one is complete).
    #[arg(long)]
    pub overwrite: bool,
    /// The camera's flat-field reference image (of a uniform target), to even out the
    /// lighting; `sim --dump-frames` writes one under `DIR/calibration/`.
    #[arg(long, value_name = "PNG")]
    pub flat_field: Option<PathBuf>,
    /// The relative search: ours, or the paper's as published (to compare).
    #[arg(long, value_enum, default_value_t = RelativeSearch::Ours)]
    pub search: RelativeSearch,
}

/// `groundtrack replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The log.
    pub file: PathBuf,
    /// Compare every output with the logged one; exit 1 at the first difference.
    #[arg(long)]
    pub check: bool,
    /// Replay a damaged log (cut short, a bad CRC) as far as it goes, for inspection;
    /// without it a damaged log is refused (exit 2). `--check` fails on one either way.
    #[arg(long)]
    pub partial: bool,
    /// Write the report JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Replace output files that exist (each kept until its new one is complete).
    #[arg(long)]
    pub overwrite: bool,
    /// The debug window.
    #[command(flatten)]
    pub window: WindowArgs,
}

/// `groundtrack run`.
#[derive(Debug, Args, Clone)]
pub struct RunArgs {
    /// The vehicle's configuration (`--print-config` prints one to start from).
    #[arg(
        long,
        value_name = "FILE.toml",
        required_unless_present = "print_config"
    )]
    pub config: Option<PathBuf>,
    /// Print a complete, commented config of the defaults and exit.
    #[arg(long, conflicts_with_all = ["config", "log", "ui", "jobs", "report", "overwrite"])]
    pub print_config: bool,
    /// End after this many teaching or repeating runs (default: until stopped).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Write the report JSON of the session here when it ends.
    #[arg(long, value_name = "FILE.json")]
    pub report: Option<PathBuf>,
    /// Replace output files that exist (each kept until its new one is complete); the
    /// paths taught follow `paths.overwrite` instead.
    #[arg(long)]
    pub overwrite: bool,
    /// Log the run to an MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    pub log: Option<PathBuf>,
    /// The debug window.
    #[command(flatten)]
    pub window: WindowArgs,
}

/// The debug window's options (`sim`, `replay`, `run`).
#[derive(Debug, Args, Default, Clone)]
pub struct WindowArgs {
    /// Show the debug window (a build with `--features ui`).
    #[arg(long)]
    pub ui: bool,
    /// Close the window by itself after this many seconds (it ends a simulation or replay).
    #[arg(long, value_name = "S", requires = "ui")]
    pub ui_seconds: Option<f64>,
    /// Save a PNG of the window just before it closes by itself.
    #[arg(long, value_name = "FILE.png", requires = "ui_seconds")]
    pub ui_screenshot: Option<PathBuf>,
    /// Whether the screenshot may replace a file: the command's `--overwrite`.
    #[arg(skip)]
    pub overwrite: Overwrite,
}

/// `groundtrack calibrate`.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// What to measure.
    #[command(subcommand)]
    pub command: CalibrateCommand,
}

/// `groundtrack calibrate` subcommands.
#[derive(Debug, Subcommand)]
pub enum CalibrateCommand {
    /// Average frames of a plain, evenly lit surface into the flat-field image.
    FlatField {
        /// The vehicle's `run` config (its camera).
        #[arg(long, value_name = "FILE.toml")]
        config: PathBuf,
        /// Frames to average (70: a second at 70 Hz).
        #[arg(long, default_value_t = 70)]
        frames: u32,
        /// Where to write it (default: the config's camera.flat_field, else
        /// flat-field.png beside the config).
        #[arg(long, value_name = "FILE.png")]
        out: Option<PathBuf>,
        /// Replace the output if it exists (kept until the new one is complete).
        #[arg(long)]
        overwrite: bool,
    },
    /// Mm per pixel from a straight drive of a measured length, REC to STOP.
    Scale {
        /// The vehicle's `run` config (its camera).
        #[arg(long, value_name = "FILE.toml")]
        config: PathBuf,
        /// The length driven from REC to STOP, measured, m.
        #[arg(long, value_name = "M")]
        length_m: f64,
    },
    /// The throttle map: the vehicle drives straight forward and back at a few
    /// throttles (keep 2 m clear both ways), the odometry measures each speed.
    Speed {
        /// The vehicle's `run` config (its camera, scale and microcontroller).
        #[arg(long, value_name = "FILE.toml")]
        config: PathBuf,
    },
}

/// `groundtrack eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A shorter run of every experiment.
    #[arg(long)]
    pub quick: bool,
    /// Directory for the report (report.md) and figures (PNG).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also rewrite the measured tables in this file (between its `<!-- eval:NAME -->` and
    /// `<!-- /eval -->` markers) with this run's, naming the command and the date; given
    /// again for another file (each rewrites the tables it marks; every table marked once).
    #[arg(long, value_name = "FILE", conflicts_with = "quick")]
    pub readme: Vec<PathBuf>,
    /// Replace output files that exist (each kept until its new one is complete).
    #[arg(long)]
    pub overwrite: bool,
}

/// `groundtrack assess`.
#[derive(Debug, Args)]
pub struct AssessArgs {
    /// A photograph of the floor (PNG, any size; colour is taken as luma).
    pub floor: PathBuf,
    /// Its scale: millimetres of floor per pixel of the photograph.
    #[arg(long, value_name = "F")]
    pub mm_per_px: f64,
    /// Where to write the floor as the camera would see it (default: FLOOR.camera.png in
    /// the current directory).
    #[arg(long, value_name = "FILE.png")]
    pub view: Option<PathBuf>,
    /// Also write the assessment's figures as JSON.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Replace output files that exist (each kept until its new one is complete).
    #[arg(long)]
    pub overwrite: bool,
}

/// `groundtrack path`.
#[derive(Debug, Args)]
pub struct PathArgs {
    /// What to do with the path.
    #[command(subcommand)]
    pub command: PathCommand,
}

/// `groundtrack path` subcommands.
#[derive(Debug, Subcommand)]
pub enum PathCommand {
    /// Count, length, bytes per image and any damage (exit 2 on a damaged file).
    Info {
        /// The path file.
        file: PathBuf,
    },
    /// The paths kept in a directory: name, length, images, date.
    List {
        /// The directory (default: the config's `paths.dir`, else `paths`).
        dir: Option<PathBuf>,
        /// Take the directory from this `run` config.
        #[arg(long, value_name = "FILE.toml", conflicts_with = "dir")]
        config: Option<PathBuf>,
    },
}

/// `groundtrack mcu-sim`.
#[derive(Debug, Args)]
pub struct McuSimArgs {
    /// Serve this serial port instead of a new pseudo-terminal.
    #[arg(long, value_name = "PATH")]
    pub port: Option<String>,
    /// The port's baud rate.
    #[arg(long, default_value_t = groundtrack_vehicle::serial::BAUD)]
    pub baud: u32,
    /// Timed button presses and RC channels (see assets/mcu-sim-teach-repeat.txt).
    #[arg(long, value_name = "FILE")]
    pub script: Option<PathBuf>,
    /// Print every command received and every change of mode, instead of a line a second.
    #[arg(long)]
    pub log: bool,
    /// Stop after this many seconds (default: run until interrupted).
    #[arg(long = "for", value_name = "SECONDS")]
    pub for_s: Option<f64>,
    /// Run the board's loop under SCHED_FIFO at this priority, as a board with a processor
    /// of its own is not slowed by the PC's load (`run` passes its real-time priority)
    #[arg(long, value_name = "PRIORITY", value_parser = clap::value_parser!(u8).range(1..=99))]
    pub fifo: Option<u8>,
}
