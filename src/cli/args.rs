//! The command line's grammar (clap derive) and the checks of its values.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::time::Duration;

const ABOUT: &str =
    "caustica: a physically based renderer (stochastic progressive photon mapping) for pbrt-v3 scenes";

const LONG_ABOUT: &str = "\
caustica: a physically based renderer (stochastic progressive photon mapping) for pbrt-v3 scenes

With no SCENE, renders the built-in demo scene (a Cornell box with a mirror sphere and a glass \
sphere) to caustica.exr and caustica.png. Several SCENE files are read in order as one scene, as \
pbrt does. Values given here override the scene's.";

const AFTER_HELP: &str = "\
INTERRUPTING:
    The first Ctrl-C (SIGINT or SIGTERM) abandons the running iteration, writes the image of the
    iterations completed (if any) and exits with status 130; a second one exits at once,
    leaving the last written image intact.

EXIT STATUS:
    0 done, 1 scene or render error, 2 usage error, 130 interrupted";

/// The whole command line.
#[derive(Debug, Parser)]
#[command(
    name = "caustica",
    version,
    about = ABOUT,
    long_about = LONG_ABOUT,
    after_help = AFTER_HELP,
    args_override_self = true,
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    /// a subcommand instead of a render
    #[command(subcommand)]
    pub command: Option<Command>,
    /// the render's arguments
    #[command(flatten)]
    pub render: RenderArgs,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Compare two images: per-channel means, RMSE and relative MSE, and a false-colour
    /// difference image
    Diff(DiffArgs),
    /// Plot relMSE against time (log-log) from --stats files of renders run with --reference
    Plot(PlotArgs),
    /// Describe a scene without rendering it: shapes, lights, materials, textures, camera, film,
    /// integrator and the warnings
    Info(InfoArgs),
    /// Combine the checkpoints of a complete set of shards (--shard K/N --checkpoint PART)
    /// into the image one process would have rendered, bit for bit
    Merge(MergeArgs),
    /// Print a shell completion script (e.g. `caustica completions bash > caustica.bash`)
    Completions {
        /// the shell
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
}

// The value enums' variants carry no doc comments: clap would list those in the help, which
// already says what each value means.

/// `--integrator`: `sppm` (stochastic progressive photon mapping), `path`, or `volpath`
/// (the path tracer in participating media).
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum IntegratorChoice {
    Sppm,
    Path,
    Volpath,
}

/// `on` or `off`.
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// `--deposit`: `gather` (no atomics, identical images for any thread count) or `atomic`
/// (the reference design: a grid of visible points and atomic adds).
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum DepositChoice {
    #[default]
    Gather,
    Atomic,
}

/// `--radius-schedule`: `perpixel` (SPPM's) or `global` (Knaus and Zwicker's; needed by
/// shards).
#[allow(missing_docs)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ScheduleChoice {
    Perpixel,
    Global,
}

/// `--shard`: `K/N`, or `auto` (Slurm's array variables), or `auto/N` (the index from
/// Slurm or a Kubernetes indexed Job, N given).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardArg {
    /// shard K of N
    Fixed {
        /// K
        index: u32,
        /// N
        count: u32,
    },
    /// from the environment; the count given or from Slurm
    Auto(Option<u32>),
}

/// `--radius`: a world-space value or `auto`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RadiusArg {
    /// measure the pixel footprint at the first iteration
    Auto,
    /// this radius in world units
    World(f32),
}

/// A render's arguments (the top level of the command line).
#[derive(Clone, Debug, Default, Args)]
pub struct RenderArgs {
    /// pbrt-v3 scene files, read in order as one scene [default: the built-in demo scene]
    #[arg(value_name = "SCENE")]
    pub scenes: Vec<PathBuf>,

    /// Write the image to F instead of the scene's Film filename; the format follows the
    /// extension: .exr (32-bit float), .pfm, .png (sRGB, 8-bit) [default: the Film's
    /// "filename", or pbrt.exr]
    #[arg(long, value_name = "F", help_heading = "Output")]
    pub outfile: Option<PathBuf>,

    /// Worker threads, 1 to 1024 [default: one per core]
    #[arg(long, value_name = "N", value_parser = threads)]
    pub nthreads: Option<usize>,

    /// Scramble the camera, photon and path-tracer samples with this seed, so that runs
    /// with different seeds have independent noise (pbrt-v4's flag) [default: 0, the
    /// unscrambled sequences]
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,

    /// Divide the iteration count by 16 (at least 1), as pbrt's --quick
    #[arg(long)]
    pub quick: bool,

    /// No progress bar, summary or warnings
    #[arg(long, help_heading = "Output")]
    pub quiet: bool,

    /// Also print the parameters in use
    #[arg(short, long, help_heading = "Output")]
    pub verbose: bool,

    /// Render only this part of the image (fractions in [0,1], X0 < X1, Y0 < Y1) [default: the
    /// Film's cropwindow, or all of it]
    #[arg(long, num_args = 4, value_names = ["X0", "X1", "Y0", "Y1"],
          value_parser = unit_interval, allow_negative_numbers = true)]
    pub cropwindow: Option<Vec<f32>>,

    /// The integrator (volpath: the path tracer in participating media) [default: the
    /// scene's; integrators Caustica does not have (bdpt,
    /// mlt, ...) fall back to sppm]
    #[arg(
        long,
        value_enum,
        value_name = "sppm|path",
        hide_possible_values = true
    )]
    pub integrator: Option<IntegratorChoice>,

    /// SPPM iterations [default: the scene's numiterations, or 64]
    #[arg(long, value_name = "N", value_parser = positive::<u32>, help_heading = "SPPM")]
    pub iterations: Option<u32>,

    /// Photons per iteration, 1 to 4294967295 [default: the scene's photonsperiteration, or
    /// one per pixel]
    #[arg(long, value_name = "N", value_parser = photons, help_heading = "SPPM")]
    pub photons: Option<u64>,

    /// Initial gather radius in world units, or 'auto': measure, at the first iteration's
    /// visible points, how wide one pixel is on the surface and start with twice the median
    /// of that [default: the scene's radius, or 1, as in pbrt-v3]
    #[arg(long, value_name = "R|auto", value_parser = radius, allow_negative_numbers = true,
          help_heading = "SPPM")]
    pub radius: Option<RadiusArg>,

    /// Initial gather radius of volume visible points in participating media (world units)
    /// [default: the scene's volumeradius, or four times the radius]
    #[arg(long, value_name = "R", value_parser = positive_f32, help_heading = "SPPM")]
    pub volume_radius: Option<f32>,

    /// Also write the image every N iterations [default: the scene's imagewritefrequency, or
    /// only at the end]
    #[arg(long, value_name = "N", value_parser = positive::<u32>, help_heading = "Output")]
    pub write_every: Option<u32>,

    /// Stop when this much time has passed: the running iteration is abandoned and the image
    /// of the iterations completed is written (none completed: no image, exit 1) [default: no
    /// limit]
    #[arg(long, value_name = "SECONDS", value_parser = seconds, allow_negative_numbers = true)]
    pub time_limit: Option<Duration>,

    /// Write the scene, settings, per-pass times, photons traced, visible points, peak memory,
    /// final radius statistics, per-light photons and the --reference measurements as JSON
    #[arg(long, value_name = "FILE.json", help_heading = "Output")]
    pub stats: Option<PathBuf>,

    /// Samples per pixel for the path tracer [default: the Sampler's pixelsamples, or 16]
    #[arg(long, value_name = "N", value_parser = positive::<u32>, help_heading = "Path tracer")]
    pub spp: Option<u32>,

    /// Photons choose their light by where its photons were useful in earlier iterations (on),
    /// or by power alone [default: the scene's "bool adaptivelights", or on]
    #[arg(
        long,
        value_enum,
        value_name = "on|off",
        hide_possible_values = true,
        help_heading = "SPPM"
    )]
    pub adaptive_lights: Option<OnOff>,

    /// How photons reach visible points: gather (no atomics, identical images for any thread
    /// count) or atomic (a grid of visible points and atomic adds) [default: gather]
    #[arg(
        long,
        value_enum,
        value_name = "gather|atomic",
        hide_possible_values = true,
        help_heading = "SPPM"
    )]
    pub deposit: Option<DepositChoice>,

    /// Send the image after every iteration to the tev viewer listening at HOST:PORT (start
    /// it with `tev --hostname HOST:PORT`); a viewer that is not there only gives a warning
    #[arg(long, value_name = "HOST:PORT", value_parser = host_port,
          help_heading = "Preview and convergence")]
    pub display_server: Option<String>,

    /// Measure after every iteration the MSE and relative MSE of the image against this
    /// reference image (EXR, PFM or PNG of the rendered size); they go into --stats and the
    /// summary
    #[arg(long, value_name = "REF.exr", help_heading = "Preview and convergence")]
    pub reference: Option<PathBuf>,

    /// Save the whole SPPM state to this file (an OpenEXR image with the state in its
    /// channels and header) at the end, at the time limit, on Ctrl-C and every
    /// --checkpoint-every iterations; resume it with --resume
    #[arg(long, value_name = "FILE.exr", help_heading = "Checkpoints and shards")]
    pub checkpoint: Option<PathBuf>,

    /// Also save the checkpoint every N iterations [default: only at the end]
    #[arg(long, value_name = "N", value_parser = positive::<u32>, requires = "checkpoint",
          help_heading = "Checkpoints and shards")]
    pub checkpoint_every: Option<u32>,

    /// Continue the render saved in this checkpoint (its scene and flags are recorded in it;
    /// flags given here override them, e.g. --iterations, --time-limit)
    #[arg(long, value_name = "FILE.exr", help_heading = "Checkpoints and shards")]
    pub resume: Option<PathBuf>,

    /// Render only the iterations i with i mod N = K (needs --radius-schedule global); 'auto'
    /// takes K and N from Slurm's SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT, 'auto/N' K
    /// from Slurm or a Kubernetes indexed Job's JOB_COMPLETION_INDEX
    #[arg(long, value_name = "K/N|auto|auto/N", value_parser = shard_arg,
          help_heading = "Checkpoints and shards")]
    pub shard: Option<ShardArg>,

    /// How the gather radius shrinks: per pixel (SPPM's) or the same for every pixel at each
    /// iteration (Knaus and Zwicker's, whose iterations are independent: shards need it)
    /// [default: the scene's radiusschedule, or perpixel]
    #[arg(
        long,
        value_enum,
        value_name = "perpixel|global",
        hide_possible_values = true,
        help_heading = "SPPM"
    )]
    pub radius_schedule: Option<ScheduleChoice>,

    /// Draw relMSE against time (log-log axes, 800x600 pixels) of this render to a PNG
    /// file; needs --reference
    #[arg(long, value_name = "FILE.png", value_parser = png_path, requires = "reference",
          help_heading = "Preview and convergence")]
    pub convergence_plot: Option<PathBuf>,
}

impl RenderArgs {
    /// Checks across values that clap cannot express.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(c) = self.crop() {
            if c[0] >= c[1] || c[2] >= c[3] {
                return Err(format!(
                    "--cropwindow: expected X0 < X1 and Y0 < Y1, found {} {} {} {}",
                    c[0], c[1], c[2], c[3]
                ));
            }
        }
        Ok(())
    }

    /// The crop window, if given (the last one: clap keeps the values of every
    /// `--cropwindow`, four each).
    pub fn crop(&self) -> Option<[f32; 4]> {
        let c = self.cropwindow.as_ref()?;
        let last = c.get(c.len().checked_sub(4)?..)?;
        Some([last[0], last[1], last[2], last[3]])
    }
}

/// `caustica diff A B [--out DIFF.png] [--scale S] [--blocks N]`.
#[derive(Clone, Debug, Args)]
#[command(long_about = "\
Prints per-channel means, RMSE and relative MSE of two images (EXR, PFM or PNG) and can write a \
false-colour difference image (red: A brighter, blue: B brighter). B is the reference.")]
pub struct DiffArgs {
    /// the first image
    #[arg(value_name = "A")]
    pub a: PathBuf,
    /// the second image (the reference)
    #[arg(value_name = "B")]
    pub b: PathBuf,
    /// Write a false-colour difference image to this file
    #[arg(long, value_name = "DIFF.png")]
    pub out: Option<PathBuf>,
    /// The difference mapped to full intensity [default: the 99th percentile of the difference]
    #[arg(long, value_name = "S", value_parser = positive_number)]
    pub scale: Option<f32>,
    /// Also print the ratio of A's to B's mean luminance over an N x N grid of blocks (1 to 64)
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..=64))]
    pub blocks: Option<u16>,
}

/// `caustica plot STATS.json... --out FILE.png`.
#[derive(Clone, Debug, Args)]
pub struct PlotArgs {
    /// --stats files of renders run with --reference; one line each, labelled by the file name
    #[arg(value_name = "STATS.json", required = true)]
    pub stats: Vec<PathBuf>,
    /// The PNG file to draw (800x600 pixels, relMSE against seconds on log-log axes)
    #[arg(long, value_name = "FILE.png", value_parser = png_path, required = true)]
    pub out: PathBuf,
}

/// `caustica merge PART... --outfile F`.
#[derive(Clone, Debug, Args)]
pub struct MergeArgs {
    /// the shards' checkpoints, in any order
    #[arg(value_name = "PART", required = true)]
    pub parts: Vec<PathBuf>,
    /// The merged image (.exr, .pfm or .png)
    #[arg(long, value_name = "F", required = true)]
    pub outfile: PathBuf,
    /// Also write the merged state as one checkpoint
    #[arg(long, value_name = "FILE.exr")]
    pub checkpoint: Option<PathBuf>,
}

/// `caustica info SCENE...`.
#[derive(Clone, Debug, Args)]
pub struct InfoArgs {
    /// pbrt-v3 scene files, read in order as one scene [default: the built-in demo scene]
    #[arg(value_name = "SCENE")]
    pub scenes: Vec<PathBuf>,
}

/// A whole number above zero.
fn positive<T: std::str::FromStr + PartialOrd + Default>(s: &str) -> Result<T, String> {
    match s.parse::<T>() {
        Ok(v) if v > T::default() => Ok(v),
        _ => Err("expected a positive integer".into()),
    }
}

/// A finite number above zero.
fn positive_number(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if v > 0.0 && v.is_finite() => Ok(v),
        _ => Err("expected a positive number".into()),
    }
}

fn unit_interval(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        Ok(_) => Err("values must lie in [0,1]".into()),
        Err(_) => Err("expected a number in [0,1]".into()),
    }
}

fn positive_f32(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(r) if r > 0.0 && r.is_finite() => Ok(r),
        _ => Err("expected a positive number".into()),
    }
}

fn radius(s: &str) -> Result<RadiusArg, String> {
    if s == "auto" {
        return Ok(RadiusArg::Auto);
    }
    match s.parse::<f32>() {
        Ok(r) if r > 0.0 && r.is_finite() => Ok(RadiusArg::World(r)),
        _ => Err("expected a positive number or 'auto'".into()),
    }
}

/// The largest `--time-limit`: about 31 million years (anything longer is no limit).
const MAX_SECONDS: f64 = 1e15;

fn seconds(s: &str) -> Result<Duration, String> {
    match s.parse::<f64>() {
        Ok(t) if (0.0..MAX_SECONDS).contains(&t) => Ok(Duration::from_secs_f64(t)),
        _ => Err(format!(
            "expected a number of seconds from 0 to {MAX_SECONDS:e}"
        )),
    }
}

/// The most worker threads (beyond this the thread stacks alone exhaust memory).
pub const MAX_THREADS: usize = 1024;

fn threads(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
        _ => Err(format!("expected a whole number from 1 to {MAX_THREADS}")),
    }
}

fn photons(s: &str) -> Result<u64, String> {
    let max = crate::integrators::sppm::MAX_PHOTONS_PER_ITERATION;
    match s.parse::<u64>() {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => Err(format!(
            "expected a whole number from 1 to {max} (the photons one iteration can count)"
        )),
    }
}

fn shard_arg(s: &str) -> Result<ShardArg, String> {
    let bad = || "expected K/N with 0 <= K < N, 'auto' or 'auto/N'".to_string();
    if s == "auto" {
        return Ok(ShardArg::Auto(None));
    }
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let n: u32 = n.parse().map_err(|_| bad())?;
    if n == 0 {
        return Err(bad());
    }
    if k == "auto" {
        return Ok(ShardArg::Auto(Some(n)));
    }
    match k.parse::<u32>() {
        Ok(index) if index < n => Ok(ShardArg::Fixed { index, count: n }),
        _ => Err(bad()),
    }
}

impl ShardArg {
    /// The shard, with `auto` read from `env` (Slurm's array variables, or a Kubernetes
    /// indexed Job's JOB_COMPLETION_INDEX).
    pub fn resolve(
        self,
        env: impl Fn(&str) -> Option<String>,
    ) -> Result<crate::integrators::sppm::state::Shard, String> {
        use crate::integrators::sppm::state::Shard;
        let (index, count) = match self {
            ShardArg::Fixed { index, count } => (index, count),
            ShardArg::Auto(given) => {
                let num = |name: &str| env(name).and_then(|v| v.trim().parse::<u32>().ok());
                let index = match (num("SLURM_ARRAY_TASK_ID"), num("JOB_COMPLETION_INDEX")) {
                    (Some(id), _) => id - num("SLURM_ARRAY_TASK_MIN").unwrap_or(0).min(id),
                    (None, Some(i)) => i,
                    (None, None) => return Err(
                        "--shard auto: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set"
                            .into(),
                    ),
                };
                let count = given.or_else(|| num("SLURM_ARRAY_TASK_COUNT")).ok_or(
                    "--shard auto: SLURM_ARRAY_TASK_COUNT is not set; give the count as auto/N",
                )?;
                (index, count)
            }
        };
        if count == 0 || index >= count {
            return Err(format!("--shard: shard {index} of {count} does not exist"));
        }
        Ok(Shard { index, count })
    }
}

fn host_port(s: &str) -> Result<String, String> {
    match s.rsplit_once(':') {
        Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(s.into()),
        _ => Err("expected HOST:PORT, e.g. 127.0.0.1:14158".into()),
    }
}

fn png_path(s: &str) -> Result<PathBuf, String> {
    if s.to_ascii_lowercase().ends_with(".png") {
        Ok(PathBuf::from(s))
    } else {
        Err("expected a file name ending in .png".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent() {
        Cli::command().debug_assert();
    }

    #[test]
    fn the_last_of_a_repeated_flag_wins() {
        let argv = [
            "--iterations",
            "3",
            "--iterations",
            "4",
            "--cropwindow",
            "0",
            "1",
            "0",
            "1",
            "--cropwindow",
            "0",
            "0.5",
            "0",
            "0.5",
        ];
        let cli = crate::cli::parse_args(argv.map(std::ffi::OsString::from)).unwrap();
        assert_eq!(cli.render.iterations, Some(4));
        assert_eq!(cli.render.crop(), Some([0.0, 0.5, 0.0, 0.5]));
    }

    #[test]
    fn values_are_checked() {
        assert!(positive::<u32>("0").is_err());
        assert_eq!(positive::<u32>("3"), Ok(3));
        assert_eq!(radius("auto"), Ok(RadiusArg::Auto));
        assert!(radius("-1").is_err() && radius("inf").is_err());
        assert!(seconds("-1").is_err() && seconds("nan").is_err() && seconds("1e20").is_err());
        assert!(threads("0").is_err() && threads("100000").is_err());
        assert_eq!(threads("1024"), Ok(1024));
        assert!(photons("4294967296").is_err() && photons("0").is_err());
        assert_eq!(photons("4294967295"), Ok(4294967295));
        assert!(host_port("localhost:14158").is_ok() && host_port("14158").is_err());
        assert!(png_path("a.PNG").is_ok() && png_path("a.jpg").is_err());
        assert_eq!(shard_arg("2/5"), Ok(ShardArg::Fixed { index: 2, count: 5 }));
        assert!(shard_arg("5/5").is_err() && shard_arg("1/0").is_err() && shard_arg("x").is_err());
        assert_eq!(shard_arg("auto/4"), Ok(ShardArg::Auto(Some(4))));
    }

    #[test]
    fn auto_shards_come_from_slurm_or_kubernetes() {
        use crate::integrators::sppm::state::Shard;
        let env = |vars: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                vars.iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(
            ShardArg::Auto(None).resolve(slurm),
            Ok(Shard { index: 3, count: 4 })
        );
        let one_based = env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(
            ShardArg::Auto(None).resolve(one_based),
            Ok(Shard { index: 3, count: 4 })
        );
        let k8s = env(&[("JOB_COMPLETION_INDEX", "1")]);
        assert_eq!(
            ShardArg::Auto(Some(2)).resolve(k8s),
            Ok(Shard { index: 1, count: 2 })
        );
        assert!(ShardArg::Auto(None)
            .resolve(env(&[("JOB_COMPLETION_INDEX", "1")]))
            .is_err());
        assert!(ShardArg::Auto(Some(2)).resolve(env(&[])).is_err());
        assert!(ShardArg::Auto(Some(2))
            .resolve(env(&[("JOB_COMPLETION_INDEX", "2")]))
            .is_err());
    }
}
