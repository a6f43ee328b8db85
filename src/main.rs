//! The `kiln` command line: parses arguments, runs the pipeline, prints errors on one line.

use clap::{Parser, Subcommand};
use kiln::lightmap::tiles::Shard;
use kiln::output::LightmapEncoding;
use kiln::pipeline::{
    self, BakeOptions, CameraChoice, Method, Outcome, PhotonIndirect, Progress, Quality,
    RenderIndirect, RenderOptions,
};
use kiln::radiosity::{FormFactorMethod, Solver};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// A command line's spelling of a library enum: a `clap::ValueEnum` with the same variants
/// (clap spells them in kebab-case: `RayCast` is `ray-cast`, as the reports do) and a `From`
/// into the library's, so that the library knows nothing of clap.
macro_rules! cli_enum {
    ($(#[$doc:meta])* $cli:ident => $lib:ident { $($(#[$vdoc:meta])* $variant:ident,)+ }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, clap::ValueEnum)]
        enum $cli {
            $($(#[$vdoc])* $variant,)+
        }

        impl From<$cli> for $lib {
            fn from(value: $cli) -> $lib {
                match value {
                    $($cli::$variant => $lib::$variant,)+
                }
            }
        }
    };
}

cli_enum! {
    /// `--method`.
    MethodArg => Method {
        /// Photon mapping with final gathering.
        Photon,
        /// Radiosity: patches, form factors, a solver.
        Radiosity,
        /// Both, into the same atlas, and `compare/`.
        Both,
    }
}

cli_enum! {
    /// `--quality`.
    QualityArg => Quality {
        /// Fast: fewer photons, gather rays, shadow rays and texel samples.
        Preview,
        /// The default effort.
        Default,
        /// More of everything, for final maps.
        Production,
    }
}

cli_enum! {
    /// `kiln bake --indirect`.
    PhotonIndirectArg => PhotonIndirect {
        /// Final gathering over the global photon map, through the irradiance cache.
        Gather,
        /// The global map's density estimate at the texel itself (fast preview).
        Photons,
    }
}

cli_enum! {
    /// `kiln render --indirect`.
    RenderIndirectArg => RenderIndirect {
        /// The baked light maps (bilinear at TEXCOORD_1).
        Lightmap,
        /// Photon-map final gathering at render time, no light map.
        Gather,
        /// Path tracing (the reference).
        Path,
        /// Direct and specular light only.
        None,
    }
}

cli_enum! {
    /// `--form-factors`.
    FormFactorsArg => FormFactorMethod {
        /// The lecture's hemicube at each shooter's centroid.
        Hemicube,
        /// Lambert's point-to-polygon formula at points of the shooter, with ray-traced
        /// visibility.
        RayCast,
    }
}

cli_enum! {
    /// `--solver`.
    SolverArg => Solver {
        /// Gathering with an explicit form-factor matrix, Jacobi sweeps.
        Jacobi,
        /// Gathering with an explicit form-factor matrix, Gauss-Seidel sweeps.
        GaussSeidel,
        /// Progressive refinement ("sorting and shooting"), matrix-free.
        Shooting,
    }
}

cli_enum! {
    /// `--glb-encoding`.
    GlbEncodingArg => LightmapEncoding {
        /// Dithered sRGB, 8 bits (any engine).
        Srgb8,
        /// RGBM, 8 bits per channel (a decoder multiplies by alpha).
        Rgbm,
    }
}

#[derive(Parser)]
#[command(
    name = "kiln",
    version,
    about = "Light-map baker and renderer for glTF scenes",
    after_help = "Examples:
  kiln bake                                   bake scenes/cornell-box.gltf into baked/cornell-box/
  kiln view                                   show that bake in a browser (http://127.0.0.1:8321/)
  kiln info scene.glb                         triangles, materials, lights, bounds
  kiln bake scene.glb --quality preview       a quick bake into baked/scene/
  kiln bake scene.glb --method both && kiln compare baked/scene
  kiln render scene.glb --spp 64              render from the scene's camera with its light maps
  kiln diff a.exr b.exr                       relative difference of two images

Settings can also come from kiln.toml beside the scene (see the README)."
)]
struct Cli {
    /// Worker threads, 1 to 4 × the cores (at least 64) [default: all cores].
    #[arg(long, global = true, allow_negative_numbers = true)]
    threads: Option<usize>,
    /// No progress bars or summaries, only errors.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a scene: triangles, meshes, materials, lights and their power, bounds.
    Info {
        /// glTF scene (.gltf or .glb).
        scene: PathBuf,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Bake light maps (EXR, PNG preview, a light-mapped .glb, report.json and report.html).
    #[command(
        args_override_self = true,
        after_help = "Examples:
  kiln bake                                    scenes/cornell-box.gltf into baked/cornell-box/
  kiln bake level.glb --quality preview        fast: fewer photons, rays and samples
  kiln bake level.glb --texels-per-unit 50     50 texels per metre (coarser, faster)
  kiln bake level.glb --method both            photon and radiosity maps, and compare/
  kiln bake level.glb --glb-encoding rgbm      HDR-safe light maps in the .glb
  kiln bake level.glb --out out/level --json   another folder; the report on stdout"
    )]
    Bake(BakeArgs),
    /// Render the scene from a camera with its baked light maps (or a reference).
    #[command(
        args_override_self = true,
        after_help = "Examples:
  kiln render                                  the Cornell box with its bake (baked first if missing)
  kiln render level.glb --camera Overview --width 1280 --height 720 --spp 64
  kiln render level.glb --indirect path --spp 1024 --out reference.exr   a path-traced reference
  kiln diff baked/level/render.exr reference.exr"
    )]
    Render(RenderArgs),
    /// Make the bake from the shards that `kiln bake --shard I/N` wrote (the same bits as one
    /// bake on one machine).
    #[command(after_help = "Examples:
  kiln bake level.glb --shard 0/2 --out shards/0    on one machine
  kiln bake level.glb --shard 1/2 --out shards/1    on another
  kiln merge shards/0 shards/1 --out baked/level    the outputs, from both")]
    Merge {
        /// The shards' folders, all N of them.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Output folder [default: baked/<scene name>/]; replaces only an empty folder or an
        /// earlier bake, unless --force.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Replace --out even when it is a file or a folder that kiln did not write.
        #[arg(long)]
        force: bool,
        /// Print the report to stdout when done.
        #[arg(long)]
        json: bool,
    },
    /// Compare the photon and radiosity light maps of a `--method both` bake, texel by texel.
    Compare {
        /// A baked folder, e.g. baked/cornell-box.
        dir: PathBuf,
    },
    /// Compare two EXR images: false-colour relative difference and mean/RMS statistics.
    Diff {
        a: PathBuf,
        b: PathBuf,
        /// Difference image [default: <a>-vs-<b>.png beside a].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Serve the web viewer (three.js) and a bake on 127.0.0.1 and print its URL; Ctrl-C stops.
    View {
        /// A baked folder [default: baked/cornell-box, where `kiln bake` writes by default].
        dir: Option<PathBuf>,
        /// TCP port on 127.0.0.1; 0 takes any free port.
        #[arg(long, default_value_t = 8321)]
        port: u16,
    },
}

#[derive(clap::Args)]
struct RenderArgs {
    /// glTF scene (.gltf or .glb).
    #[arg(default_value = DEFAULT_SCENE)]
    scene: PathBuf,
    /// Baked light maps [default: baked/<scene name>/; baked first if missing].
    #[arg(long)]
    lightmaps: Option<PathBuf>,
    /// Camera: its index among the glTF file's cameras or its name (a framing camera when the
    /// scene has none).
    #[arg(long, default_value = "0")]
    camera: CameraChoice,
    /// Image width in pixels, 1 to 16384 (width × height at most 8192²).
    #[arg(long, default_value_t = 512, allow_negative_numbers = true)]
    width: u32,
    /// Image height in pixels, 1 to 16384.
    #[arg(long, default_value_t = 512, allow_negative_numbers = true)]
    height: u32,
    /// Samples per pixel, 1 to 65536.
    #[arg(long, default_value_t = 16, allow_negative_numbers = true)]
    spp: u32,
    /// Output image; the linear .exr and the tone-mapped .png are both written
    /// [default: baked/<scene name>/render.png].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Where indirect diffuse light comes from.
    #[arg(long, value_enum, default_value_t = RenderIndirectArg::Lightmap)]
    indirect: RenderIndirectArg,
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    seed: u64,
    /// Photons for --indirect gather (1e6 notation accepted), at most what fits half the RAM.
    #[arg(long, default_value_t = 500_000, value_parser = parse_count, allow_negative_numbers = true)]
    photons: u64,
    /// PNG exposure in stops over the automatic one (log-average luminance to middle grey);
    /// the EXR is unaffected.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    exposure: f32,
    /// Most memory the render may take (8G, 512M, 1.5GiB, bytes); refused before it starts
    /// when its estimate is larger [default: half the machine's memory].
    #[arg(long, value_name = "SIZE", value_parser = parse_size, allow_hyphen_values = true)]
    max_memory: Option<u64>,
}

/// Default scene of `kiln bake`.
const DEFAULT_SCENE: &str = "scenes/cornell-box.gltf";

#[derive(clap::Args)]
struct BakeArgs {
    /// glTF scene (.gltf or .glb).
    #[arg(default_value = DEFAULT_SCENE)]
    scene: PathBuf,
    /// Output folder [default: baked/<scene name>/]. It replaces only an empty folder or an
    /// earlier bake (a folder with kiln's report.json), unless --force.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace --out even when it is a file or a folder that kiln did not write.
    #[arg(long)]
    force: bool,
    /// Global-illumination method.
    #[arg(long, value_enum, default_value_t = MethodArg::Photon)]
    method: MethodArg,
    /// Photons to emit (1e6 notation accepted) [default: from --quality].
    #[arg(long, value_parser = parse_count, allow_negative_numbers = true)]
    photons: Option<u64>,
    /// Light-map texel density in texels per metre [default: 300, lowered for scenes whose
    /// surface would exceed the quality's texel budget: 1 M preview, 4 M default, 16 M production].
    #[arg(long, allow_negative_numbers = true)]
    texels_per_unit: Option<f32>,
    /// Largest atlas page in texels, 64 to 16384; more pages are used beyond it.
    #[arg(long, default_value_t = 4096, allow_negative_numbers = true)]
    max_atlas: u32,
    /// Random seed: the same seed gives bit-identical output whatever --threads is.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    seed: u64,
    /// Effort preset (photons, gather rays, shadow samples, texel samples).
    #[arg(long, value_enum, default_value_t = QualityArg::Default)]
    quality: QualityArg,
    /// Radiosity patch size in metres (> 0; at most 2^20 patches in the scene).
    #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
    patch_size: f32,
    /// Radiosity hemicube resolution (cells per side of the top face), even, 2 to 2048.
    #[arg(long, default_value_t = 128, allow_negative_numbers = true)]
    hemicube: usize,
    /// Radiosity form factors: the lecture's hemicube, or ray-cast point-to-polygon.
    #[arg(long, value_enum, default_value_t = FormFactorsArg::Hemicube)]
    form_factors: FormFactorsArg,
    /// Radiosity solver: progressive shooting (matrix-free), or Jacobi / Gauss-Seidel
    /// gathering with an explicit form-factor matrix (4n² bytes for n patches).
    #[arg(long, value_enum, default_value_t = SolverArg::Shooting)]
    solver: SolverArg,
    /// Radiosity stopping residual: unshot power over the initial (shooting), or the relative
    /// change per sweep (Jacobi, Gauss-Seidel); in (0, 1).
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    tolerance: f32,
    /// Add progressive shooting's ambient term (the light not yet shot, spread evenly) to the
    /// radiosity indirect map: a preview of a solve stopped early by a loose --tolerance.
    #[arg(long)]
    ambient: bool,
    /// Indirect light: final gathering, or the photon density estimate (fast preview).
    #[arg(long, value_enum, default_value_t = PhotonIndirectArg::Gather)]
    indirect: PhotonIndirectArg,
    /// Also bake directional light maps (photon method): per texel L0 and one L1 vector
    /// (MonoSH), as directional-l0.exr and directional-l1.exr, for normal-mapped surfaces.
    #[arg(long)]
    directional: bool,
    /// Also bake L2 spherical-harmonic light probes for dynamic objects into probes.json.
    #[arg(long)]
    probes: bool,
    /// Most light-probe candidates, 1 to 1048576 (the grid stops refining before it passes
    /// this).
    #[arg(long, default_value_t = pipeline::DEFAULT_MAX_PROBES, allow_negative_numbers = true)]
    max_probes: u32,
    /// How scene.glb stores the light maps: dithered sRGB (any engine), or RGBM (8 bits of
    /// precision over a 255× wider range; needs a decoder that multiplies by alpha, such as
    /// viewer/moz-lightmap.js).
    #[arg(long, value_enum, default_value_t = GlbEncodingArg::Srgb8)]
    glb_encoding: GlbEncodingArg,
    /// Print the report (what report.json holds) to stdout when the bake is done.
    #[arg(long)]
    json: bool,
    /// Bake only share I of N (0 ≤ I < N) of the light-map tiles, into --out as a shard
    /// folder; `kiln merge` makes the bake from all N shards.
    #[arg(long, value_parser = parse_shard, allow_hyphen_values = true)]
    shard: Option<Shard>,
    /// Continue an interrupted bake of the same scene and settings from the tiles it finished
    /// (kept in .<out name>.checkpoint beside --out); the result is the same bits.
    #[arg(long)]
    resume: bool,
    /// Most memory the bake may take (8G, 512M, 1.5GiB, bytes); refused before the large
    /// allocations when its estimate is larger [default: half the machine's memory].
    #[arg(long, value_name = "SIZE", value_parser = parse_size, allow_hyphen_values = true)]
    max_memory: Option<u64>,
}

/// `--max-memory`: [`pipeline::memory::parse_size`].
fn parse_size(text: &str) -> Result<u64, String> {
    pipeline::memory::parse_size(text)
}

/// `--shard I/N`.
fn parse_shard(text: &str) -> Result<Shard, String> {
    let bad = || format!("must be I/N with whole numbers 0 ≤ I < N ≤ {MAX_SHARDS} (got {text})");
    let (i, n) = text.split_once('/').ok_or_else(bad)?;
    let (index, count) = (i.trim().parse::<u32>(), n.trim().parse::<u32>());
    match (index, count) {
        (Ok(index), Ok(count)) if index < count && count <= MAX_SHARDS => {
            Ok(Shard { index, count })
        }
        _ => Err(bad()),
    }
}

/// Most shards of one bake.
const MAX_SHARDS: u32 = 65_536;

/// A count such as `--photons`: an integer, or a whole number in scientific notation (`1e6`).
fn parse_count(text: &str) -> Result<u64, String> {
    if let Ok(n) = text.parse::<u64>() {
        return Ok(n);
    }
    match text.parse::<f64>() {
        Ok(x) if x >= 0.0 && x.fract() == 0.0 && x <= u64::MAX as f64 => Ok(x as u64),
        _ => Err("not a whole number ≥ 0".to_string()),
    }
}

/// clap's message and its hints (possible values, tips) on one line, without the usage that
/// follows them.
fn one_line(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let message: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect();
    message.join("; ")
}

/// The settings file `kiln bake` and `kiln render` read beside the scene.
const SETTINGS_FILE: &str = "kiln.toml";

/// `argv` with the settings of the `kiln.toml` beside the scene of a `bake` or `render`
/// command inserted as flags right after the subcommand, so that flags on the command line,
/// which come later, override them (`args_override_self`). Its `[bake]` and `[render]` tables
/// hold flags by their long names without the dashes (`quality = "preview"`,
/// `texels-per-unit = 50`, `ambient = true`). `argv` as it is when the command is another, the
/// arguments do not parse (clap then reports them) or there is no such file; an error naming
/// the file when it cannot be read or holds what the command does not take.
fn with_settings_file(mut argv: Vec<OsString>) -> Result<Vec<OsString>, String> {
    let Ok(cli) = Cli::try_parse_from(&argv) else {
        return Ok(argv);
    };
    let (name, scene) = match &cli.command {
        Command::Bake(args) => ("bake", &args.scene),
        Command::Render(args) => ("render", &args.scene),
        _ => return Ok(argv),
    };
    let path = scene.parent().unwrap_or(Path::new("")).join(SETTINGS_FILE);
    if !path.is_file() {
        return Ok(argv);
    }
    let fail = |what: String| format!("{}: {what}", path.display());
    let text = std::fs::read_to_string(&path).map_err(|e| fail(format!("cannot read: {e}")))?;
    let document: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| fail(format!("invalid TOML: {}", e.message())))?;
    for (key, _) in document.iter() {
        if key != "bake" && key != "render" {
            return Err(fail(format!(
                "unknown section or key '{key}' (it holds [bake] and [render] tables)"
            )));
        }
    }
    let mut flags: Vec<OsString> = Vec::new();
    if let Some(item) = document.get(name) {
        let table = item
            .as_table_like()
            .ok_or_else(|| fail(format!("'{name}' must be a table ([{name}])")))?;
        for (key, value) in table.iter() {
            let value = value
                .as_value()
                .ok_or_else(|| fail(format!("[{name}] {key}: not a value")))?;
            let text = match value {
                toml_edit::Value::String(s) => s.value().clone(),
                toml_edit::Value::Integer(i) => i.value().to_string(),
                toml_edit::Value::Float(f) => f.value().to_string(),
                toml_edit::Value::Boolean(b) if *b.value() => {
                    flags.push(format!("--{key}").into());
                    continue;
                }
                toml_edit::Value::Boolean(_) => continue,
                _ => {
                    return Err(fail(format!(
                        "[{name}] {key}: not a string, number or bool"
                    )))
                }
            };
            if key == "scene" {
                return Err(fail(format!(
                    "[{name}] scene: give the scene on the command line"
                )));
            }
            flags.push(format!("--{key}").into());
            flags.push(text.into());
        }
    }
    if flags.is_empty() {
        return Ok(argv);
    }
    // The settings alone must parse, so that an error names the file rather than a flag the
    // user never typed.
    let alone = [OsString::from("kiln"), OsString::from(name)]
        .into_iter()
        .chain(flags.iter().cloned());
    if let Err(e) = Cli::try_parse_from(alone) {
        let message = one_line(&e);
        let message = message.strip_prefix("error: ").unwrap_or(&message);
        return Err(fail(format!("[{name}]: {message}")));
    }
    if !cli.quiet {
        let shown: Vec<String> = flags
            .iter()
            .map(|f| f.to_string_lossy().into_owned())
            .collect();
        eprintln!("settings from {}: {}", path.display(), shown.join(" "));
    }
    let at = subcommand_index(&argv).map_or(argv.len(), |i| i + 1);
    argv.splice(at..at, flags);
    Ok(argv)
}

impl BakeArgs {
    /// The library's options for these flags.
    fn options(&self) -> BakeOptions {
        BakeOptions {
            out: self.out.clone(),
            method: self.method.into(),
            quality: self.quality.into(),
            photons: self.photons,
            texels_per_unit: self.texels_per_unit,
            max_atlas: self.max_atlas,
            seed: self.seed,
            indirect: self.indirect.into(),
            patch_size: self.patch_size,
            hemicube: self.hemicube,
            form_factors: self.form_factors.into(),
            solver: self.solver.into(),
            tolerance: self.tolerance,
            ambient: self.ambient,
            force: self.force,
            glb_encoding: self.glb_encoding.into(),
            directional: self.directional,
            probes: self.probes,
            max_probes: self.max_probes,
            shard: self.shard,
            resume: self.resume,
            max_memory: self.max_memory,
            ..BakeOptions::new(self.scene.clone())
        }
    }
}

impl From<RenderArgs> for RenderOptions {
    fn from(args: RenderArgs) -> RenderOptions {
        RenderOptions {
            scene: args.scene,
            lightmaps: args.lightmaps,
            camera: args.camera,
            width: args.width,
            height: args.height,
            spp: args.spp,
            out: args.out,
            indirect: args.indirect.into(),
            seed: args.seed,
            photons: args.photons,
            exposure_stops: args.exposure,
            max_memory: args.max_memory,
        }
    }
}

/// Index of the subcommand in `argv`: the first argument that is neither a global flag
/// (`--quiet`, `-q`, `--threads N`, `--threads=N`) nor its value.
fn subcommand_index(argv: &[OsString]) -> Option<usize> {
    let mut i = 1;
    while let Some(arg) = argv.get(i) {
        let arg = arg.to_string_lossy();
        match arg.as_ref() {
            "--quiet" | "-q" => i += 1,
            "--threads" => i += 2,
            a if a.starts_with("--threads=") => i += 1,
            _ => return Some(i),
        }
    }
    None
}

fn main() -> ExitCode {
    // Ctrl-C or SIGTERM mid-bake: remove the unfinished output folder (the previous output
    // was never touched) and exit as an interrupted process does (128 + SIGINT).
    // Best effort: without a handler the default action still ends the process.
    let _ = ctrlc::set_handler(|| {
        kiln::output::remove_unfinished();
        std::process::exit(130);
    });
    let argv = match with_settings_file(std::env::args_os().collect()) {
        Ok(argv) => argv,
        Err(message) => {
            eprintln!("kiln: {message}");
            return ExitCode::from(2);
        }
    };
    let cli = match Cli::try_parse_from(argv) {
        Ok(cli) => cli,
        Err(e)
            if !e.use_stderr()
                || e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
        {
            e.exit()
        }
        Err(e) => {
            eprintln!("kiln: {} (kiln --help lists the flags)", one_line(&e));
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // kiln's own errors say their cause in their message (once, without the paths of
            // temporary files); other errors show their chain.
            let code = match e.downcast_ref::<kiln::error::Error>() {
                Some(k) => {
                    eprintln!("kiln: error: {k}");
                    k.exit_code()
                }
                None => {
                    eprintln!("kiln: error: {e:#}");
                    1
                }
            };
            ExitCode::from(code as u8)
        }
    }
}

/// The last line of a bake, merge or shard, which says `done` (and with `json` the report or
/// manifest on stdout).
fn print_baked(baked: &pipeline::Baked, done: &str, json: bool, quiet: bool) -> anyhow::Result<()> {
    let (text, summary) = match &baked.outcome {
        Outcome::Bake(report) => (
            serde_json::to_string_pretty(report)?,
            format!(
                "{done} in {:.2} s, peak memory {:.0} MiB (estimate {:.0} MiB)",
                report.seconds, report.peak_memory_mib, report.memory_estimate_mib
            ),
        ),
        Outcome::Shard(manifest) => (
            serde_json::to_string_pretty(manifest)?,
            format!(
                "{done}: shard {}/{} ({} tiles) in {:.2} s",
                manifest.shard.index, manifest.shard.count, manifest.tiles, manifest.seconds
            ),
        ),
    };
    if json {
        println!("{text}");
    }
    if !quiet {
        eprintln!("{summary} -> {}", baked.out.display());
    }
    Ok(())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    pipeline::validate_threads(cli.threads)?;
    if let Some(n) = cli.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()?;
    }
    match cli.command {
        Command::Info { scene, json } => {
            let scene = kiln::scene::load(&scene)?;
            let summary = scene.summary();
            if json {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else if !cli.quiet {
                print!("{summary}");
            }
        }
        Command::Bake(args) => {
            let opts = args.options();
            opts.validate()?;
            let mut progress = Progress::new(cli.quiet);
            let baked = pipeline::run_bake(&opts, &mut progress)?;
            let done = format!("baked {}", opts.scene.display());
            print_baked(&baked, &done, args.json, cli.quiet)?;
        }
        Command::Merge {
            shards,
            out,
            force,
            json,
        } => {
            let mut progress = Progress::new(cli.quiet);
            let baked = pipeline::run_merge(&shards, out, force, &mut progress)?;
            let done = format!("merged {} shards", shards.len());
            print_baked(&baked, &done, json, cli.quiet)?;
        }
        Command::Render(args) => {
            let opts = RenderOptions::from(args);
            opts.validate()?;
            let mut progress = Progress::new(cli.quiet);
            for path in pipeline::run_render(&opts, &mut progress)? {
                if !cli.quiet {
                    eprintln!("wrote {}", path.display());
                }
            }
        }
        Command::Compare { dir } => {
            let mut progress = Progress::new(cli.quiet);
            pipeline::run_compare(&dir, &mut progress)?;
        }
        Command::Diff { a, b, out } => {
            let out = out.unwrap_or_else(|| {
                let stem = |p: &PathBuf| {
                    p.file_stem()
                        .unwrap_or_default()
                        .to_string_lossy()
                        .into_owned()
                };
                a.with_file_name(format!("{}-vs-{}.png", stem(&a), stem(&b)))
            });
            let stats = pipeline::compare_images(&a, &b, &out)?;
            println!(
                "mean relative difference {:+.4}  rms {:.4}  max {:.4}  over {} pixels -> {}",
                stats.mean,
                stats.rms,
                stats.max_abs,
                stats.compared_texels,
                out.display()
            );
        }
        Command::View { dir, port } => {
            let dir = dir.unwrap_or_else(|| pipeline::default_out_dir(Path::new(DEFAULT_SCENE)));
            let site = kiln::view::Site::new(Path::new(kiln::view::VIEWER_DIR), &dir)?;
            let server = kiln::view::Server::bind(site, port)?;
            println!("kiln view: {} shows {}", server.url(), dir.display());
            server.run()
        }
    }
    Ok(())
}
