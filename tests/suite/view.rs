//! `kiln view` and the bake in a real browser.
//!
//! Over plain HTTP: the server's status codes, MIME types and bytes, `..` refused, and the
//! one-line errors (exit 2) for a folder that is not a bake, a busy port and a viewer without
//! `npm ci`. Where Debian's Chromium and `tools/engine-view/node_modules` (playwright-core,
//! three) are installed, as `.ci/run` installs them: the viewer switching every light map of a
//! 7-page bake, and three.js's float render of the Cornell box from its glTF camera against
//! `kiln render` of the same camera and maps, region by region. Without them those two tests
//! print a note and pass.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;

use kiln::render::PinholeCamera;

fn manifest_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn kiln() -> Command {
    Command::new(env!("CARGO_BIN_EXE_kiln"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kiln-view-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One preview bake of the shipped Cornell box for every test here: both methods (so the
/// comparison maps exist), 256² pages, which gives it 7 atlas pages, and light probes. It runs with `--json`,
/// whose stdout must be the report.json it wrote.
fn bake() -> &'static Path {
    static BAKE: OnceLock<PathBuf> = OnceLock::new();
    BAKE.get_or_init(|| {
        let out = scratch("bake").join("cornell-box");
        let output = kiln()
            .args(["--quiet", "bake", "--json"])
            .arg(manifest_dir().join("scenes/cornell-box.gltf"))
            .args([
                "--quality",
                "preview",
                "--method",
                "both",
                "--max-atlas",
                "256",
                "--probes",
            ])
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(output.status.success(), "kiln bake failed");
        let printed: serde_json::Value =
            serde_json::from_slice(&output.stdout).expect("kiln bake --json prints JSON");
        let written: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
        assert_eq!(printed, written, "--json prints report.json");
        out
    })
}

/// Whether three.js is installed for the viewer (`npm ci --prefix viewer`).
fn viewer_installed() -> bool {
    manifest_dir()
        .join("viewer/node_modules/three/build/three.module.js")
        .is_file()
}

/// A running `kiln view`, stopped on drop.
struct Viewer {
    child: Child,
    address: SocketAddr,
    url: String,
}

impl Viewer {
    /// `kiln view dir --port 0`, once it has printed its URL.
    fn start(dir: &Path) -> Viewer {
        let mut child = kiln()
            .arg("view")
            .arg(dir)
            .args(["--port", "0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let url = line
            .split_whitespace()
            .find(|w| w.starts_with("http://"))
            .unwrap_or_else(|| {
                let mut err = String::new();
                let _ = child.stderr.take().unwrap().read_to_string(&mut err);
                panic!("kiln view printed no URL: {line:?} {err}")
            })
            .to_string();
        let address = url
            .trim_start_matches("http://")
            .trim_end_matches('/')
            .parse()
            .unwrap();
        Viewer {
            child,
            address,
            url,
        }
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

struct Response {
    status: u16,
    headers: String,
    body: Vec<u8>,
}

impl Response {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers.lines().find_map(|line| {
            let (key, value) = line.split_once(':')?;
            key.eq_ignore_ascii_case(name).then(|| value.trim())
        })
    }
}

/// One raw HTTP/1.1 request (the path is sent as given, `..` included).
fn request(address: SocketAddr, method: &str, path: &str) -> Response {
    let mut stream = TcpStream::connect(address).unwrap();
    write!(
        stream,
        "{method} {path} HTTP/1.1\r\nHost: {address}\r\nConnection: close\r\n\r\n"
    )
    .unwrap();
    let mut bytes = Vec::new();
    stream.read_to_end(&mut bytes).unwrap();
    let split = bytes
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a response head");
    let head = String::from_utf8(bytes[..split].to_vec()).unwrap();
    let (status_line, headers) = head.split_once("\r\n").unwrap_or((&head, ""));
    Response {
        status: status_line
            .split_whitespace()
            .nth(1)
            .unwrap()
            .parse()
            .unwrap(),
        headers: headers.to_string(),
        body: bytes[split + 4..].to_vec(),
    }
}

/// Exit code 2 and one line on stderr that names `what`.
fn assert_one_line_error(output: &Output, what: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "stderr: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.starts_with("kiln: "), "{stderr}");
    assert!(stderr.contains(what), "names {what}: {stderr}");
}

#[test]
fn view_serves_the_viewer_the_plugin_and_the_bake() {
    let dir = bake();
    if !viewer_installed() {
        // The one thing to do is said on one line.
        let output = kiln().arg("view").arg(dir).output().unwrap();
        assert_one_line_error(&output, "npm ci --prefix");
        eprintln!(
            "note: viewer/node_modules missing (npm ci --prefix viewer); HTTP checks skipped"
        );
        return;
    }
    let viewer = Viewer::start(dir);
    let get = |path: &str| request(viewer.address, "GET", path);
    let served = |path: &str, content_type: &str| {
        let response = get(path);
        assert_eq!(response.status, 200, "{path}");
        assert_eq!(
            response.header("content-type"),
            Some(content_type),
            "{path}"
        );
        assert_eq!(
            response.header("content-length"),
            Some(response.body.len().to_string().as_str())
        );
        response.body
    };

    let page = served("/", "text/html; charset=utf-8");
    let page = String::from_utf8(page).unwrap();
    assert!(
        page.contains("viewer.js") && page.contains("importmap"),
        "{page}"
    );
    let plugin = served("/moz-lightmap.js", "text/javascript; charset=utf-8");
    assert_eq!(
        plugin,
        std::fs::read(manifest_dir().join("viewer/moz-lightmap.js")).unwrap()
    );
    served(
        "/node_modules/three/build/three.module.js",
        "text/javascript; charset=utf-8",
    );
    let glb = served("/bake/scene.glb", "model/gltf-binary");
    assert_eq!(glb, std::fs::read(dir.join("scene.glb")).unwrap());
    served("/bake/report.json?reload=1", "application/json");
    served("/bake/photon/total-6.exr", "image/x-exr");
    served("/bake/radiosity/total-6.png", "image/png");

    let head = request(viewer.address, "HEAD", "/bake/scene.glb");
    assert_eq!(head.status, 200);
    assert_eq!(
        head.header("content-length"),
        Some(glb.len().to_string().as_str())
    );
    assert!(head.body.is_empty());

    // Out of the two roots: refused, whichever way `..` is spelt.
    for path in [
        "/bake/../Cargo.toml",
        "/../Cargo.toml",
        "/bake/%2e%2e/report.json",
        "/%2E%2E%2fCargo.toml",
        "/bake/photon/..%5c..%5creport.json",
        "/bake/./report.json",
        "bake/report.json",
    ] {
        assert_eq!(get(path).status, 403, "{path}");
    }
    assert_eq!(get("/bake/no-such.png").status, 404);
    assert_eq!(get("/bake/photon").status, 404, "a folder");
    assert_eq!(request(viewer.address, "POST", "/").status, 405);

    // A busy port is a bad --port.
    let port = viewer.address.port().to_string();
    let output = kiln()
        .arg("view")
        .arg(dir)
        .args(["--port", &port])
        .output()
        .unwrap();
    assert_one_line_error(&output, "--port");
}

#[test]
fn view_refuses_what_is_not_a_bake() {
    let scratch = scratch("refused");
    let foreign = scratch.join("photos");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("report.json"), "{\"not\": \"kiln\"}").unwrap();
    let empty = scratch.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let file = scratch.join("a-file.txt");
    std::fs::write(&file, "text").unwrap();
    for dir in [
        scratch.join("missing"),
        foreign.clone(),
        empty.clone(),
        file,
    ] {
        let output = kiln().arg("view").arg(&dir).output().unwrap();
        assert_one_line_error(&output, &dir.display().to_string());
    }
    assert_eq!(
        std::fs::read_to_string(foreign.join("report.json")).unwrap(),
        "{\"not\": \"kiln\"}"
    );
    let output = kiln()
        .arg("view")
        .arg(&empty)
        .args(["--port", "70000"])
        .output()
        .unwrap();
    assert_one_line_error(&output, "--port");
}

/// `node`, `tools/engine-view/node_modules` and Debian's Chromium, or why not (a note).
fn browser_tools() -> Option<()> {
    let chromium = std::env::var_os("CHROMIUM").unwrap_or_else(|| "/usr/bin/chromium".into());
    let missing = if !Path::new(&chromium).is_file() {
        "chromium (apt-get install -y chromium)"
    } else if !manifest_dir()
        .join("tools/engine-view/node_modules/playwright-core")
        .is_dir()
    {
        "tools/engine-view/node_modules (npm ci --prefix tools/engine-view)"
    } else if Command::new("node").arg("--version").output().is_err() {
        "node"
    } else {
        return Some(());
    };
    eprintln!("note: {missing} missing; browser test skipped");
    None
}

/// Runs `tools/engine-view/<script> args…` and parses its one JSON line.
fn engine_view(script: &str, args: &[&std::ffi::OsStr]) -> serde_json::Value {
    let output = Command::new("node")
        .arg(manifest_dir().join("tools/engine-view").join(script))
        .args(args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{script} failed: {stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_str(stdout.lines().last().unwrap_or_default()).unwrap()
}

/// In Chromium, the viewer of a 7-page bake uses every page and every light-map switch works:
/// no failed request, no page error, and the view darkens as it should. The bake has probes:
/// the probe-lit sphere shows (hiding it changes its pixels).
#[test]
fn viewer_in_chromium_switches_every_light_map_on_every_page() {
    if browser_tools().is_none() || !viewer_installed() {
        eprintln!("note: browser tools or viewer/node_modules missing; viewer test skipped");
        return;
    }
    let viewer = Viewer::start(bake());
    let result = engine_view(
        "check-viewer.mjs",
        &[viewer.url.as_ref(), "--timeout".as_ref(), "60".as_ref()],
    );
    eprintln!("{result}");
    assert_eq!(result["failures"], serde_json::json!([]));
    let pages = result["pages"].as_u64().unwrap();
    assert!(pages >= 3, "a multi-page bake: {pages}");
    let shown: Vec<u64> = serde_json::from_value(result["pagesShown"].clone()).unwrap();
    assert_eq!(shown, (0..pages).collect::<Vec<_>>(), "every page in use");
    let probes = &result["probeView"];
    assert!(probes["probes"].as_u64().unwrap() > 100, "{probes}");
    // The sphere covers about 0.3 % of the 640 × 480 canvas at its default place.
    assert!(
        probes["changed"].as_f64().unwrap() > 1e-3,
        "the probe-lit sphere shows: {probes}"
    );
    let mean = |source: &str, component: &str| {
        result["views"]
            .as_array()
            .unwrap()
            .iter()
            .find(|v| v["source"] == source && v["component"] == component)
            .unwrap_or_else(|| panic!("no view {source} {component}"))["mean"]
            .as_f64()
            .unwrap()
    };
    let none = mean("none", "total");
    for method in ["photon", "radiosity"] {
        let total = mean(method, "total");
        assert!(
            (total / mean("glb", "total") - 1.0).abs() < 0.05,
            "{method} EXR vs scene.glb"
        );
        for component in ["direct", "indirect"] {
            let part = mean(method, component);
            assert!(none < part && part < total, "{method} {component}: {part}");
        }
    }
}

/// The name of the glTF mesh each pixel centre of `camera` sees, or `None`.
fn mesh_names(scene: &kiln::scene::Scene, camera: &PinholeCamera) -> Vec<Option<String>> {
    let document = gltf::Gltf::open(&scene.source).unwrap();
    let mesh_name = |mesh: usize| document.meshes().nth(mesh)?.name().map(str::to_string);
    let (width, height) = (camera.width(), camera.height());
    (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let ray = camera.ray(glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5));
            let hit = scene.intersect(&ray, f32::INFINITY)?;
            let instance =
                &scene.instances[scene.triangle_instance[hit.triangle as usize] as usize];
            mesh_name(scene.primitives[instance.primitive as usize].mesh)
        })
        .collect()
}

/// three.js (GLTFLoader, the MOZ_lightmap plugin, MeshLambertMaterial, one light-map lookup
/// per pixel, float target) against `kiln render` (direct light by shadow rays, indirect from
/// the EXR maps) from the glTF camera: the mean radiance of the back, left and right walls,
/// the floor and the ceiling agree within 2 % in every channel. Pixels next to another
/// surface are left out, so that edges (where one sample per pixel and 16 differ) do not count.
///
/// Both encodings of the .glb's light maps: the shared bake's dithered sRGB8, and a bake with
/// `--glb-encoding rgbm`, which the plugin decodes in the shader.
#[test]
fn three_js_matches_kiln_render_on_the_cornell_box() {
    if browser_tools().is_none() {
        return;
    }
    compare_with_kiln_render(bake(), "compare");
    let rgbm = scratch("bake-rgbm").join("cornell-box");
    let status = kiln()
        .args(["--quiet", "bake"])
        .arg(manifest_dir().join("scenes/cornell-box.gltf"))
        .args(["--quality", "preview", "--glb-encoding", "rgbm", "--out"])
        .arg(&rgbm)
        .status()
        .unwrap();
    assert!(status.success(), "kiln bake --glb-encoding rgbm failed");
    compare_with_kiln_render(&rgbm, "compare-rgbm");
}

/// Renders bake `dir` in three.js and with `kiln render` (into scratch folder `name`) and
/// checks the region means (see [`three_js_matches_kiln_render_on_the_cornell_box`]).
fn compare_with_kiln_render(dir: &Path, name: &str) {
    const SIZE: u32 = 128;
    let out = scratch(name);
    let raw = out.join("three.json");
    let three = engine_view(
        "render.mjs",
        &[
            dir.as_os_str(),
            "--out".as_ref(),
            out.join("three.png").as_os_str(),
            "--raw".as_ref(),
            raw.as_os_str(),
            "--material".as_ref(),
            "lambert".as_ref(),
            "--width".as_ref(),
            SIZE.to_string().as_ref(),
            "--height".as_ref(),
            SIZE.to_string().as_ref(),
        ],
    );
    let raw: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&raw).unwrap()).expect("render.mjs --raw JSON");
    let bytes = base64::decode(raw["data"].as_str().unwrap()).unwrap();
    let browser: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
        .collect();
    assert_eq!(browser.len(), (SIZE * SIZE * 3) as usize);

    let scene_path = manifest_dir().join("scenes/cornell-box.gltf");
    let render_path = out.join("kiln.exr");
    let status = kiln()
        .args(["--quiet", "render"])
        .arg(&scene_path)
        .arg("--lightmaps")
        .arg(dir)
        .args(["--width", &SIZE.to_string(), "--height", &SIZE.to_string()])
        .args(["--spp", "16", "--out"])
        .arg(&render_path)
        .status()
        .unwrap();
    assert!(status.success(), "kiln render failed");
    let kiln_image = kiln::output::read_exr(&render_path).unwrap();
    assert_eq!((kiln_image.width, kiln_image.height), (SIZE, SIZE));

    let scene = kiln::scene::load(&scene_path).unwrap();
    let names = mesh_names(&scene, &PinholeCamera::new(&scene.cameras[0], SIZE, SIZE));
    let size = SIZE as usize;
    // Pixels whose 3×3 neighbourhood sees one and the same mesh.
    let interior = |i: usize| {
        let (x, y) = (i % size, i / size);
        x > 0
            && y > 0
            && x + 1 < size
            && y + 1 < size
            && (y - 1..=y + 1).all(|v| (x - 1..=x + 1).all(|u| names[v * size + u] == names[i]))
    };
    eprintln!("three.js ({name}): {}", three["gl"]["renderer"]);
    let mut worst = 0.0f64;
    for region in ["back_wall", "left_wall", "right_wall", "floor", "ceiling"] {
        let pixels: Vec<usize> = (0..size * size)
            .filter(|&i| names[i].as_deref() == Some(region) && interior(i))
            .collect();
        assert!(pixels.len() > 100, "{region}: {} pixels", pixels.len());
        let mean = |value: &dyn Fn(usize, usize) -> f32, c: usize| {
            pixels.iter().map(|&i| value(i, c) as f64).sum::<f64>() / pixels.len() as f64
        };
        let ratios: Vec<f64> = (0..3)
            .map(|c| mean(&|i, c| browser[3 * i + c], c) / mean(&|i, c| kiln_image.pixels[i][c], c))
            .collect();
        eprintln!(
            "{region:>10}: {} pixels, three.js / kiln render = {:.4} {:.4} {:.4} (R G B)",
            pixels.len(),
            ratios[0],
            ratios[1],
            ratios[2]
        );
        for ratio in ratios {
            worst = worst.max((ratio - 1.0).abs());
        }
    }
    assert!(worst < 0.02, "worst region mean differs by {worst:.4}");
}

/// The bake's report.html opens from disk: every image it links exists beside it (the atlas
/// previews of both methods on all 7 pages, the comparison maps), and it draws the radiosity
/// residual and the photon convergence as inline SVG, with the stages and settings as tables.
#[test]
fn report_html_links_the_previews_and_plots_convergence() {
    let dir = bake();
    let html = std::fs::read_to_string(dir.join("report.html")).expect("report.html");
    let links: Vec<&str> = html
        .split("src=\"")
        .skip(1)
        .map(|rest| &rest[..rest.find('"').unwrap()])
        .collect();
    for link in &links {
        assert!(
            dir.join(link).is_file(),
            "report.html links {link}, which is missing"
        );
    }
    for page in 0..7 {
        let name = |method: &str| match page {
            0 => format!("{method}/total.png"),
            p => format!("{method}/total-{p}.png"),
        };
        for method in ["photon", "radiosity"] {
            assert!(
                links.contains(&name(method).as_str()),
                "{} not shown",
                name(method)
            );
        }
    }
    assert!(links.contains(&"compare/total.png"));
    assert!(links.contains(&"compare/camera-total.png"));
    assert_eq!(
        html.matches("<svg").count(),
        2,
        "residual and convergence plots"
    );
    assert!(html.matches("<polyline").count() >= 3);
    for heading in [
        "Stages",
        "Convergence",
        "Settings and the rest of report.json",
    ] {
        assert!(html.contains(&format!("<h2>{heading}</h2>")), "{heading}");
    }
    assert!(html.contains("gather_rays"), "the settings are shown");
}
