//! The `kiln` command line: parses arguments, runs the pipeline, prints errors on one line.

use clap::{Parser, Subcommand};
use kiln::pipeline::{
    self, BakeOptions, CameraChoice, Method, PhotonIndirect, Progress, Quality, RenderIndirect,
    RenderOptions,
};
use kiln::radiosity::{FormFactorMethod, Solver};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "kiln",
    version,
    about = "Light-map baker and renderer for glTF scenes"
)]
struct Cli {
    /// Worker threads (default: all cores).
    #[arg(long, global = true)]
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
    /// Bake light maps (EXR, PNG preview, a light-mapped .glb and report.json).
    Bake(BakeArgs),
    /// Render the scene from a camera with its baked light maps (or a reference).
    Render(RenderArgs),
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
    #[arg(long, default_value_t = 512)]
    width: u32,
    #[arg(long, default_value_t = 512)]
    height: u32,
    /// Samples per pixel.
    #[arg(long, default_value_t = 16)]
    spp: u32,
    /// Output image; the linear .exr and the tone-mapped .png are both written
    /// [default: baked/<scene name>/render.png].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Where indirect diffuse light comes from.
    #[arg(long, value_enum, default_value_t = RenderIndirect::Lightmap)]
    indirect: RenderIndirect,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Photons for --indirect gather.
    #[arg(long, default_value_t = 500_000)]
    photons: u64,
    /// PNG exposure in stops over the automatic one (log-average luminance to middle grey);
    /// the EXR is unaffected.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    exposure: f32,
}

/// Default scene of `kiln bake`.
const DEFAULT_SCENE: &str = "scenes/cornell-box.gltf";

#[derive(clap::Args)]
struct BakeArgs {
    /// glTF scene (.gltf or .glb).
    #[arg(default_value = DEFAULT_SCENE)]
    scene: PathBuf,
    /// Output folder [default: baked/<scene name>/].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Global-illumination method.
    #[arg(long, value_enum, default_value_t = Method::Photon)]
    method: Method,
    /// Photons to emit [default: from --quality].
    #[arg(long)]
    photons: Option<u64>,
    /// Light-map texel density in texels per metre [default: 300, lowered for scenes whose
    /// surface would exceed the quality's texel budget: 1 M preview, 4 M default, 16 M production].
    #[arg(long)]
    texels_per_unit: Option<f32>,
    /// Largest atlas page in texels; more pages are used beyond it.
    #[arg(long, default_value_t = 4096)]
    max_atlas: u32,
    /// Random seed: the same seed gives bit-identical output whatever --threads is.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Effort preset (photons, gather rays, shadow samples, texel samples).
    #[arg(long, value_enum, default_value_t = Quality::Default)]
    quality: Quality,
    /// Radiosity patch size in metres.
    #[arg(long, default_value_t = 0.05)]
    patch_size: f32,
    /// Radiosity hemicube resolution (cells per side of the top face).
    #[arg(long, default_value_t = 128)]
    hemicube: usize,
    /// Radiosity form factors: the lecture's hemicube, or ray-cast point-to-polygon.
    #[arg(long, value_enum, default_value_t = FormFactorMethod::Hemicube)]
    form_factors: FormFactorMethod,
    /// Radiosity solver: progressive shooting (matrix-free), or Jacobi / Gauss-Seidel
    /// gathering with an explicit form-factor matrix (4n² bytes for n patches).
    #[arg(long, value_enum, default_value_t = Solver::Shooting)]
    solver: Solver,
    /// Radiosity stopping residual: unshot power over the initial (shooting), or the relative
    /// change per sweep (Jacobi, Gauss-Seidel).
    #[arg(long, default_value_t = 1e-3)]
    tolerance: f32,
    /// Add progressive shooting's ambient term (the light not yet shot, spread evenly) to the
    /// radiosity indirect map: a preview of a solve stopped early by a loose --tolerance.
    #[arg(long)]
    ambient: bool,
    /// Indirect light: final gathering, or the photon density estimate (fast preview).
    #[arg(long, value_enum, default_value_t = PhotonIndirect::Gather)]
    indirect: PhotonIndirect,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("kiln: error: {e:#}");
            let code = e
                .downcast_ref::<kiln::error::Error>()
                .map_or(1, |k| k.exit_code());
            ExitCode::from(code as u8)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    if let Some(n) = cli.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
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
            let opts = BakeOptions {
                out: args.out,
                method: args.method,
                quality: args.quality,
                photons: args.photons,
                texels_per_unit: args.texels_per_unit,
                max_atlas: args.max_atlas,
                seed: args.seed,
                indirect: args.indirect,
                patch_size: args.patch_size,
                hemicube: args.hemicube,
                form_factors: args.form_factors,
                solver: args.solver,
                tolerance: args.tolerance,
                ambient: args.ambient,
                ..BakeOptions::new(args.scene)
            };
            let mut progress = Progress::new(cli.quiet);
            let baked = pipeline::run_bake(&opts, &mut progress)?;
            if !cli.quiet {
                eprintln!(
                    "baked {} in {:.2} s -> {}",
                    opts.scene.display(),
                    baked.report["seconds"].as_f64().unwrap_or(0.0),
                    baked.out.display()
                );
            }
        }
        Command::Render(args) => {
            let opts = RenderOptions {
                scene: args.scene,
                lightmaps: args.lightmaps,
                camera: args.camera,
                width: args.width,
                height: args.height,
                spp: args.spp,
                out: args.out,
                indirect: args.indirect,
                seed: args.seed,
                photons: args.photons,
                exposure_stops: args.exposure,
            };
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
    }
    Ok(())
}
