//! Integration tests of `kiln::output` through its public API: EXR round trip, tone map,
//! false-colour statistics, the atomic output folder, and the light-mapped glb (parsed back with
//! the `gltf` crate and, where installed, checked by the Khronos glTF Validator), down to a
//! multi-page bake whose .glb must give every primitive its own page.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use kiln::lightmap::AtlasSettings;
use kiln::output::{
    aces_filmic, encode_png_srgb8, false_colour, false_colour_relative_difference, read_exr,
    srgb_oetf, symmetric_relative_difference, tone_map_srgb8, write_exr, write_lightmapped_glb,
    write_png_preview, write_report, LightmapEncoding, LightmappedPrimitive, OutputDir,
    OutputError, RgbaImage,
};
use kiln::pipeline::{run_bake, unwrap, BakeOptions, Progress, Quality};
use kiln::scene::srgb_to_linear;
use serde_json::{json, Value};

/// A fresh, empty scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("output-tests")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Deterministic values in [0, 1) (a 64-bit LCG), for test images.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

// ---------------------------------------------------------------------------------------------
// EXR

#[test]
fn exr_round_trip_is_bit_exact_and_zip_compressed_by_line() {
    let dir = scratch("exr");
    let mut rng = Lcg(7);
    let (width, height) = (37, 21);
    let mut pixels: Vec<[f32; 4]> = (0..width * height)
        .map(|_| {
            [
                rng.next() * 1000.0,
                rng.next() * 1e-6,
                rng.next() - 0.5,
                (rng.next() > 0.3) as u8 as f32,
            ]
        })
        .collect();
    pixels[0] = [f32::MIN_POSITIVE, f32::MAX, -0.0, 1.0];
    pixels[1] = [1e-40, f32::INFINITY, 3.0e38, 0.0];
    let image = RgbaImage::from_pixels(width, height, pixels).unwrap();
    let path = dir.join("lightmap.exr");
    write_exr(&path, &image).unwrap();
    let back = read_exr(&path).unwrap();
    assert_eq!((back.width, back.height), (width, height));
    for (i, (a, b)) in image.pixels.iter().zip(&back.pixels).enumerate() {
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits), "texel {i}");
    }
    let meta = exr::meta::MetaData::read_from_file(&path, false).unwrap();
    assert_eq!(
        meta.headers[0].compression,
        exr::compression::Compression::ZIP1
    );
}

#[test]
fn exr_rejects_a_wrong_pixel_count() {
    let image = RgbaImage {
        width: 4,
        height: 4,
        pixels: vec![[0.0; 4]; 15],
    };
    let err = write_exr(&scratch("exr-size").join("x.exr"), &image).unwrap_err();
    assert!(
        matches!(
            err,
            OutputError::ImageSize {
                width: 4,
                height: 4,
                len: 15
            }
        ),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------
// PNG previews

#[test]
fn srgb_oetf_endpoints_and_knee() {
    assert_eq!(srgb_oetf(0.0), 0.0);
    assert!((srgb_oetf(1.0) - 1.0).abs() < 1e-6);
    assert!((srgb_oetf(0.003_130_8) - 0.040_45).abs() < 1e-4);
    assert!((srgb_oetf(0.18) - 0.4614).abs() < 1e-3, "middle grey");
    assert_eq!(srgb_oetf(-1.0), 0.0);
    assert_eq!(srgb_oetf(2.0), srgb_oetf(1.0));
    assert_eq!(srgb_oetf(f32::NAN), 0.0);
}

#[test]
fn tone_map_is_monotonic_with_black_and_white_endpoints() {
    assert_eq!(aces_filmic(0.0), 0.0);
    assert_eq!(aces_filmic(f32::INFINITY), 1.0);
    let mut previous = 0.0;
    for i in 1..=7240 {
        let y = aces_filmic(i as f32 * 1e-3);
        assert!(
            y > previous,
            "aces_filmic not increasing at {}",
            i as f32 * 1e-3
        );
        previous = y;
    }
    assert!(previous > 0.999);
    assert_eq!(aces_filmic(100.0), 1.0);

    assert_eq!(tone_map_srgb8([0.0; 3], 1.0), [0; 3]);
    assert_eq!(tone_map_srgb8([1e6; 3], 1.0), [255; 3]);
    let mut previous = [0_u8; 3];
    for i in 0..20_000 {
        let e = i as f32 * 5e-4;
        let v = tone_map_srgb8([e, 0.5 * e, 2.0 * e], 1.0);
        assert!(
            v.iter().zip(&previous).all(|(a, b)| a >= b),
            "8-bit tone map not monotonic at {e}"
        );
        previous = v;
    }
    // Exposure scales the input: E at exposure k is E·k at exposure 1.
    assert_eq!(
        tone_map_srgb8([3.0, 0.25, 40.0], 0.5),
        tone_map_srgb8([1.5, 0.125, 20.0], 1.0)
    );
}

#[test]
fn png_preview_tone_maps_covered_texels_and_checks_the_rest() {
    let dir = scratch("png");
    let mut image = RgbaImage::new(16, 16);
    *image.pixel_mut(1, 2) = [0.5, 1.0, 2.0, 1.0];
    *image.pixel_mut(9, 0) = [0.5, 1.0, 2.0, 1.0];
    let path = dir.join("preview.png");
    write_png_preview(&path, &image, 2.0).unwrap();
    let png = image::open(&path).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (16, 16));
    assert_eq!(png.get_pixel(1, 2).0, tone_map_srgb8([0.5, 1.0, 2.0], 2.0));
    assert_eq!(png.get_pixel(9, 0).0, tone_map_srgb8([0.5, 1.0, 2.0], 2.0));
    let checker = |x, y| png.get_pixel(x, y).0;
    assert_eq!(checker(0, 0), checker(15, 15), "same checker square colour");
    assert_ne!(
        checker(0, 0),
        checker(8, 0),
        "neighbouring checker squares differ"
    );
    assert_eq!(checker(0, 0)[0], checker(0, 0)[1], "grey");

    let plain = dir.join("plain.png");
    let mut display = RgbaImage::new(2, 1);
    display.pixels = vec![[1.0, 0.18, 0.0, 1.0], [0.5, 0.5, 0.5, 0.0]];
    encode_png_srgb8(&plain, &display).unwrap();
    let back = image::open(&plain).unwrap().to_rgba8();
    assert_eq!(back.get_pixel(0, 0).0, [255, 118, 0, 255]);
    assert_eq!(back.get_pixel(1, 0).0[3], 0);
}

// ---------------------------------------------------------------------------------------------
// False colour

#[test]
fn false_colour_scale_endpoints() {
    assert_eq!(false_colour(0.0), [1.0, 1.0, 1.0]);
    assert_eq!(false_colour(-0.5), [0.0, 0.0, 1.0]);
    assert_eq!(false_colour(0.5), [1.0, 0.0, 0.0]);
    assert_eq!(false_colour(-3.0), [0.0, 0.0, 1.0]);
    assert_eq!(false_colour(0.25), [1.0, 0.5, 0.5]);
    assert_eq!(symmetric_relative_difference(0.0, 0.0), 0.0);
    assert_eq!(symmetric_relative_difference(1.0, 0.0), 2.0);
}

#[test]
fn relative_difference_statistics_on_known_inputs() {
    // 10 texels: 4 where a = 1.1 b, 4 where a = 0.9 b, one uncovered in b, one black in both.
    let (width, height) = (10, 1);
    let mut a = RgbaImage::new(width, height);
    let mut b = RgbaImage::new(width, height);
    for x in 0..8 {
        let e = 1.0 + x as f32;
        let f = if x < 4 { 1.1 } else { 0.9 };
        *b.pixel_mut(x, 0) = [e, e, e, 1.0];
        *a.pixel_mut(x, 0) = [f * e, f * e, f * e, 1.0];
    }
    *a.pixel_mut(8, 0) = [5.0, 5.0, 5.0, 1.0];
    *b.pixel_mut(8, 0) = [1.0, 1.0, 1.0, 0.0];
    *a.pixel_mut(9, 0) = [0.0, 0.0, 0.0, 1.0];
    *b.pixel_mut(9, 0) = [0.0, 0.0, 0.0, 1.0];

    let diff = false_colour_relative_difference(&a, &b).unwrap();
    let up = 0.1 / 1.05;
    let down = -0.1 / 0.95;
    let stats = diff.stats;
    assert_eq!((stats.compared_texels, stats.masked_texels), (8, 2));
    assert!((stats.mean - (up + down) / 2.0).abs() < 1e-6, "{stats:?}");
    assert!(
        (stats.rms - ((up * up + down * down) / 2.0_f64).sqrt()).abs() < 1e-6,
        "{stats:?}"
    );
    assert!((stats.max_abs - down.abs()).abs() < 1e-6, "{stats:?}");
    assert_eq!(diff.image.pixel(8, 0)[3], 0.0, "uncovered in b: masked");
    assert_eq!(diff.image.pixel(9, 0)[3], 0.0, "black in both: masked");
    let red = diff.image.pixel(0, 0);
    assert!(
        red[0] == 1.0 && red[1] < 1.0 && red[3] == 1.0,
        "brighter a is red: {red:?}"
    );
    let blue = diff.image.pixel(7, 0);
    assert!(
        blue[2] == 1.0 && blue[0] < 1.0,
        "darker a is blue: {blue:?}"
    );

    let other = RgbaImage::new(3, 3);
    assert!(matches!(
        false_colour_relative_difference(&a, &other),
        Err(OutputError::SizeMismatch { .. })
    ));
}

// ---------------------------------------------------------------------------------------------
// Output folder and report

#[test]
fn output_dir_commit_replaces_the_old_folder() {
    let root = scratch("dir-commit");
    let final_path = root.join("baked").join("cornell-box");
    std::fs::create_dir_all(&final_path).unwrap();
    std::fs::write(final_path.join("old.txt"), "old").unwrap();

    let out = OutputDir::create(&final_path).unwrap();
    assert!(out.path().starts_with(root.join("baked")));
    assert_ne!(out.path(), final_path);
    write_report(
        &out.join("report.json"),
        &json!({ "texels": 4, "estimator": "photons" }),
    )
    .unwrap();
    assert!(
        !final_path.join("report.json").exists(),
        "nothing appears before the commit"
    );
    let temporary = out.path().to_owned();
    assert_eq!(out.commit().unwrap(), final_path);

    assert!(!temporary.exists());
    assert!(!final_path.join("old.txt").exists());
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(final_path.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(report["texels"], 4);
    let leftovers: Vec<_> = std::fs::read_dir(root.join("baked"))
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers, vec![std::ffi::OsString::from("cornell-box")]);
}

#[test]
fn output_dir_dropped_without_commit_leaves_the_old_folder() {
    let root = scratch("dir-drop");
    let final_path = root.join("scene");
    std::fs::create_dir_all(&final_path).unwrap();
    std::fs::write(final_path.join("old.txt"), "old").unwrap();
    let temporary = {
        let out = OutputDir::create(&final_path).unwrap();
        std::fs::write(out.join("half-written.exr"), "partial").unwrap();
        out.path().to_owned()
    };
    assert!(!temporary.exists());
    assert_eq!(
        std::fs::read_to_string(final_path.join("old.txt")).unwrap(),
        "old"
    );
    let entries = std::fs::read_dir(&root).unwrap().count();
    assert_eq!(entries, 1);
}

// ---------------------------------------------------------------------------------------------
// Light-mapped glb

/// Builds a buffer of concatenated, 4-aligned blocks and the buffer views over them.
#[derive(Default)]
struct BufferBuilder {
    bytes: Vec<u8>,
    views: Vec<Value>,
}
impl BufferBuilder {
    /// Appends a block as a view of buffer `buffer`; returns the view's index among `all`.
    fn view(&mut self, buffer: usize, data: &[u8], target: u32, base: usize) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        self.views.push(json!({ "buffer": buffer, "byteOffset": self.bytes.len(), "byteLength": data.len(), "target": target }));
        self.bytes.extend_from_slice(data);
        base + self.views.len() - 1
    }
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The test scene's source data, kept for checking the re-gathering.
struct Fixture {
    gltf_path: PathBuf,
    quad_positions: Vec<[f32; 3]>,
    quad_uv0: Vec<[f32; 2]>,
    quad_colours: Vec<[u8; 3]>,
    tetra_positions: Vec<[f32; 3]>,
    tetra_tangents: Vec<[f32; 4]>,
    triangle_positions: Vec<[f32; 3]>,
}

/// Writes `scene.gltf` into `dir`: buffer 0 a data URI (the quad, with u8 VEC3 colours whose
/// 3-byte elements need padding), buffer 1 an external file (the rest); one texture from an
/// external PNG on the quad's material.
///
/// Nodes: 0 quad (light-mapped), 1 and 2 the indexed tetrahedron mesh (both light-mapped),
/// 3 the quad again (plain), 4 a triangle without TEXCOORD_0 or material (light-mapped),
/// 5 a camera, 6 a point light, 7 a plain mesh nobody else draws.
fn write_fixture(dir: &Path) -> Fixture {
    let quad_positions = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let quad_normals = [[0.0, 0.0, 1.0f32]; 4];
    let quad_uv0 = vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let quad_colours = vec![[255u8, 0, 0], [0, 255, 0], [0, 0, 255], [128, 128, 128]];
    let quad_indices: [u16; 6] = [0, 1, 2, 0, 2, 3];

    let tetra_positions = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let tetra_normals: Vec<[f32; 3]> = tetra_positions
        .iter()
        .map(|p: &[f32; 3]| {
            let c = [p[0] - 0.25, p[1] - 0.25, p[2] - 0.25];
            let l = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
            [c[0] / l, c[1] / l, c[2] / l]
        })
        .collect();
    let tetra_uv0 = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0f32]];
    let tetra_tangents = vec![
        [1.0, 0.0, 0.0, 1.0],
        [0.0, 1.0, 0.0, 1.0],
        [0.0, 0.0, 1.0, -1.0],
        [1.0, 0.0, 0.0, -1.0],
    ];
    let tetra_indices: [u32; 12] = [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3];

    let triangle_positions = vec![[2.0, 0.0, 0.0], [3.0, 0.0, 0.0], [2.0, 1.0, 0.5]];
    let triangle_normals = [[0.0, -0.447_213_6, 0.894_427_2f32]; 3];

    let flat = |v: &[[f32; 3]]| f32_bytes(&v.concat());
    let mut b0 = BufferBuilder::default();
    let v_qpos = b0.view(0, &flat(&quad_positions), 34962, 0);
    let v_qnor = b0.view(0, &flat(&quad_normals), 34962, 0);
    let v_quv = b0.view(0, &f32_bytes(&quad_uv0.concat()), 34962, 0);
    // Colours: 3 bytes per element, strided to 4 as the spec requires.
    let padded_colours: Vec<u8> = quad_colours
        .iter()
        .flat_map(|c| [c[0], c[1], c[2], 0])
        .collect();
    let v_qcol = b0.view(0, &padded_colours, 34962, 0);
    b0.views[v_qcol]["byteStride"] = json!(4);
    let v_qidx = b0.view(
        0,
        &quad_indices
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect::<Vec<u8>>(),
        34963,
        0,
    );

    let base = b0.views.len();
    let mut b1 = BufferBuilder::default();
    let v_tpos = b1.view(1, &flat(&tetra_positions), 34962, base);
    let v_tnor = b1.view(1, &flat(&tetra_normals), 34962, base);
    let v_tuv = b1.view(1, &f32_bytes(&tetra_uv0.concat()), 34962, base);
    let v_ttan = b1.view(1, &f32_bytes(&tetra_tangents.concat()), 34962, base);
    let v_tidx = b1.view(
        1,
        &tetra_indices
            .iter()
            .flat_map(|i| i.to_le_bytes())
            .collect::<Vec<u8>>(),
        34963,
        base,
    );
    let v_rpos = b1.view(1, &flat(&triangle_positions), 34962, base);
    let v_rnor = b1.view(1, &flat(&triangle_normals), 34962, base);

    let bounds = |v: &[[f32; 3]]| {
        let min: Vec<f32> = (0..3)
            .map(|c| v.iter().map(|p| p[c]).fold(f32::INFINITY, f32::min))
            .collect();
        let max: Vec<f32> = (0..3)
            .map(|c| v.iter().map(|p| p[c]).fold(f32::NEG_INFINITY, f32::max))
            .collect();
        (min, max)
    };
    let (qmin, qmax) = bounds(&quad_positions);
    let (tmin, tmax) = bounds(&tetra_positions);
    let (rmin, rmax) = bounds(&triangle_positions);
    let accessors = json!([
        { "bufferView": v_qpos, "componentType": 5126, "count": 4, "type": "VEC3", "min": qmin, "max": qmax },
        { "bufferView": v_qnor, "componentType": 5126, "count": 4, "type": "VEC3" },
        { "bufferView": v_quv, "componentType": 5126, "count": 4, "type": "VEC2" },
        { "bufferView": v_qcol, "componentType": 5121, "normalized": true, "count": 4, "type": "VEC3" },
        { "bufferView": v_qidx, "componentType": 5123, "count": 6, "type": "SCALAR" },
        { "bufferView": v_tpos, "componentType": 5126, "count": 4, "type": "VEC3", "min": tmin, "max": tmax },
        { "bufferView": v_tnor, "componentType": 5126, "count": 4, "type": "VEC3" },
        { "bufferView": v_tuv, "componentType": 5126, "count": 4, "type": "VEC2" },
        { "bufferView": v_ttan, "componentType": 5126, "count": 4, "type": "VEC4" },
        { "bufferView": v_tidx, "componentType": 5125, "count": 12, "type": "SCALAR" },
        { "bufferView": v_rpos, "componentType": 5126, "count": 3, "type": "VEC3", "min": rmin, "max": rmax },
        { "bufferView": v_rnor, "componentType": 5126, "count": 3, "type": "VEC3" },
    ]);
    std::fs::write(dir.join("scene.bin"), &b1.bytes).unwrap();
    let albedo = image::RgbImage::from_fn(2, 2, |x, y| {
        image::Rgb([200, 100 + 50 * x as u8, 50 * y as u8])
    });
    albedo.save(dir.join("albedo texture.png")).unwrap();

    let mut views = b0.views.clone();
    views.extend(b1.views.iter().cloned());
    let gltf = json!({
        "asset": { "version": "2.0", "generator": "kiln test fixture" },
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": { "KHR_lights_punctual": { "lights": [{ "type": "point", "color": [1, 0.9, 0.8], "intensity": 100 }] } },
        "scene": 0,
        "scenes": [{ "nodes": [0, 1, 2, 3, 4, 5, 6, 7] }],
        "nodes": [
            { "name": "quad", "mesh": 0 },
            { "name": "tetra A", "mesh": 1, "translation": [3, 0, 0] },
            { "name": "tetra B", "mesh": 1, "translation": [-3, 0, 0], "extras": { "keep": "me" } },
            { "name": "quad plain", "mesh": 0, "translation": [0, 0, -2] },
            { "name": "triangle", "mesh": 2 },
            { "name": "camera", "camera": 0, "translation": [0, 0, 5] },
            { "name": "lamp", "translation": [0, 2, 0], "extensions": { "KHR_lights_punctual": { "light": 0 } } },
            { "name": "tetra plain", "mesh": 3 },
        ],
        "cameras": [{ "type": "perspective", "perspective": { "yfov": 0.8, "znear": 0.1, "aspectRatio": 1.5 } }],
        "meshes": [
            { "name": "quad", "primitives": [{
                "attributes": { "POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2, "COLOR_0": 3 },
                "indices": 4, "material": 0 }] },
            { "name": "tetra", "primitives": [{
                "attributes": { "POSITION": 5, "NORMAL": 6, "TEXCOORD_0": 7, "TANGENT": 8 },
                "indices": 9, "material": 1 }] },
            { "name": "triangle", "primitives": [{ "attributes": { "POSITION": 10, "NORMAL": 11 } }] },
            { "name": "tetra plain", "primitives": [{
                "attributes": { "POSITION": 5, "NORMAL": 6 }, "indices": 9 }] },
        ],
        "materials": [
            { "name": "textured", "pbrMetallicRoughness": { "baseColorTexture": { "index": 0 }, "metallicFactor": 0 } },
            { "name": "red", "pbrMetallicRoughness": { "baseColorFactor": [0.8, 0.1, 0.1, 1], "metallicFactor": 0 } },
        ],
        "textures": [{ "source": 0, "sampler": 0 }],
        "samplers": [{ "magFilter": 9729, "minFilter": 9987 }],
        "images": [{ "uri": "albedo%20texture.png" }],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [
            { "byteLength": b0.bytes.len(), "uri": format!("data:application/octet-stream;base64,{}", base64::encode(&b0.bytes)) },
            { "byteLength": b1.bytes.len(), "uri": "scene.bin" },
        ],
    });
    let gltf_path = dir.join("scene.gltf");
    std::fs::write(&gltf_path, serde_json::to_string_pretty(&gltf).unwrap()).unwrap();
    Fixture {
        gltf_path,
        quad_positions,
        quad_uv0,
        quad_colours,
        tetra_positions,
        tetra_tangents,
        triangle_positions,
    }
}

/// The light-mapping of the fixture: seams duplicate vertices, each node its own UV region.
fn fixture_primitives() -> Vec<LightmappedPrimitive> {
    let quad = LightmappedPrimitive {
        node: 0,
        mesh: 0,
        primitive: 0,
        xref: vec![0, 1, 2, 0, 2, 3],
        uv1: vec![
            [0.05, 0.45],
            [0.45, 0.45],
            [0.45, 0.05],
            [0.04, 0.46],
            [0.46, 0.04],
            [0.05, 0.05],
        ],
        indices: vec![0, 1, 2, 3, 4, 5],
        page: 0,
    };
    let tetra = |node: usize, u0: f32| {
        let tris = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let xref: Vec<u32> = tris.iter().flatten().copied().collect();
        let uv1 = (0..12)
            .map(|i| {
                [
                    u0 + 0.03 * (i % 3) as f32 + 0.1 * (i / 3) as f32,
                    0.6 + 0.02 * i as f32,
                ]
            })
            .collect();
        LightmappedPrimitive {
            node,
            mesh: 1,
            primitive: 0,
            xref,
            uv1,
            indices: (0..12).collect(),
            page: 0,
        }
    };
    let triangle = LightmappedPrimitive {
        node: 4,
        mesh: 2,
        primitive: 0,
        xref: vec![0, 1, 2],
        uv1: vec![[0.6, 0.1], [0.9, 0.1], [0.6, 0.4]],
        indices: vec![0, 1, 2],
        page: 0,
    };
    vec![quad, tetra(1, 0.05), tetra(2, 0.5), triangle]
}

fn fixture_lightmap() -> RgbaImage {
    let mut lightmap = RgbaImage::new(32, 16);
    for y in 0..16 {
        for x in 0..32 {
            let e = 10.0 * x as f32 + y as f32;
            *lightmap.pixel_mut(x, y) = [e, 0.5 * e, 0.25 * e, f32::from(x % 8 != 7)];
        }
    }
    lightmap
}

/// The JSON chunk of a .glb.
fn glb_json(path: &Path) -> Value {
    let bytes = std::fs::read(path).unwrap();
    let glb = gltf::Glb::from_slice(&bytes).unwrap();
    serde_json::from_slice(&glb.json).unwrap()
}

/// Runs the Khronos glTF Validator when node and its package are installed; returns its
/// output, or None (with a note) when it is not installed.
fn validate(path: &Path) -> Option<(bool, String)> {
    let tool = Path::new(env!("CARGO_MANIFEST_DIR")).join("tools/validate-gltf");
    if !tool.join("node_modules/gltf-validator").exists() {
        eprintln!("note: glTF Validator not installed (npm ci --prefix tools/validate-gltf); skipping validation");
        return None;
    }
    let output = match Command::new("node")
        .arg(tool.join("validate.mjs"))
        .arg(path)
        .output()
    {
        Ok(output) => output,
        Err(e) => {
            eprintln!("note: cannot run node ({e}); skipping validation");
            return None;
        }
    };
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    eprintln!("{text}");
    Some((output.status.success(), text))
}

#[test]
fn lightmapped_glb_regathers_attributes_and_validates() {
    let dir = scratch("glb");
    let fixture = write_fixture(&dir);
    if let Some((ok, text)) = validate(&fixture.gltf_path) {
        assert!(ok, "the fixture itself is invalid:\n{text}");
    }
    let primitives = fixture_primitives();
    let lightmap = fixture_lightmap();
    let out = dir.join("scene.glb");
    let written = write_lightmapped_glb(
        &fixture.gltf_path,
        &primitives,
        std::slice::from_ref(&lightmap),
        &[],
        LightmapEncoding::Srgb8,
        &out,
    )
    .unwrap();
    assert_eq!(
        written.byte_length as u64,
        std::fs::metadata(&out).unwrap().len()
    );

    // 99.9th percentile of the covered texels' brightest channel: the largest covered R is 10·30 + 15.
    assert_eq!(written.lightmap_intensity, 315.0);

    let (document, buffers, images) = gltf::import(&out).unwrap();
    let json = glb_json(&out);
    assert_eq!(json["asset"]["generator"], "kiln");
    assert_eq!(json["buffers"].as_array().unwrap().len(), 1);
    assert!(json["buffers"][0].get("uri").is_none());
    assert!(json["images"]
        .as_array()
        .unwrap()
        .iter()
        .all(|i| i.get("uri").is_none() && i.get("bufferView").is_some()));
    assert!(json["extensionsUsed"]
        .as_array()
        .unwrap()
        .contains(&json!("MOZ_lightmap")));
    assert!(json["extensionsUsed"]
        .as_array()
        .unwrap()
        .contains(&json!("KHR_lights_punctual")));
    assert_eq!(
        json["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"],
        100
    );
    assert_eq!(json["nodes"][2]["extras"]["keep"], "me");
    assert_eq!(document.cameras().count(), 1);
    assert_eq!(document.nodes().count(), 8);

    let nodes: Vec<_> = document.nodes().collect();
    let mesh_of = |n: usize| nodes[n].mesh().unwrap().index();
    assert_ne!(
        mesh_of(0),
        mesh_of(3),
        "the light-mapped quad has its own mesh"
    );
    assert_ne!(
        mesh_of(1),
        mesh_of(2),
        "each tetrahedron instance has its own mesh"
    );
    assert_eq!(
        document.meshes().count(),
        2 + 4,
        "quad and plain tetra kept, plus 4 per-node meshes"
    );

    let lightmapped_material = |n: usize| {
        let material = nodes[n]
            .mesh()
            .unwrap()
            .primitives()
            .next()
            .unwrap()
            .material()
            .index();
        material.map(|m| json["materials"][m].clone())
    };
    for entry in &primitives {
        let material =
            lightmapped_material(entry.node).expect("light-mapped primitives have a material");
        let moz = &material["extensions"]["MOZ_lightmap"];
        assert_eq!(moz["texCoord"], 1, "node {}", entry.node);
        assert_eq!(
            moz["intensity"].as_f64().unwrap() as f32,
            written.lightmap_intensity
        );
        let texture = &json["textures"][moz["index"].as_u64().unwrap() as usize];
        assert_eq!(texture["extras"]["kiln"]["transfer"], "sRGB");
    }
    let plain_quad_material = lightmapped_material(3).unwrap();
    assert!(
        plain_quad_material.get("extensions").is_none(),
        "the plain quad keeps the plain material"
    );
    assert_eq!(
        lightmapped_material(0).unwrap()["name"],
        "textured (light-mapped)"
    );
    assert_eq!(
        lightmapped_material(1).unwrap()["name"],
        "red",
        "no plain primitive uses red: changed in place"
    );
    assert_eq!(
        lightmapped_material(4).unwrap()["name"],
        "kiln light-mapped default material"
    );
    assert!(nodes[7]
        .mesh()
        .unwrap()
        .primitives()
        .next()
        .unwrap()
        .material()
        .index()
        .is_none());

    for entry in &primitives {
        let primitive = nodes[entry.node]
            .mesh()
            .unwrap()
            .primitives()
            .nth(entry.primitive)
            .unwrap();
        assert_eq!(primitive.mode(), gltf::mesh::Mode::Triangles);
        let reader = primitive.reader(|b| Some(&buffers[b.index()]));
        let uv1: Vec<[f32; 2]> = reader.read_tex_coords(1).unwrap().into_f32().collect();
        assert_eq!(uv1, entry.uv1, "node {}", entry.node);
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        assert_eq!(indices, entry.indices);
        assert!(matches!(
            reader.read_indices().unwrap(),
            gltf::mesh::util::ReadIndices::U16(_)
        ));
        let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        let source_positions = match entry.mesh {
            0 => &fixture.quad_positions,
            1 => &fixture.tetra_positions,
            _ => &fixture.triangle_positions,
        };
        let expected: Vec<[f32; 3]> = entry
            .xref
            .iter()
            .map(|&x| source_positions[x as usize])
            .collect();
        assert_eq!(positions, expected, "node {}", entry.node);
        let bounds = primitive.bounding_box();
        let min: [f32; 3] =
            std::array::from_fn(|c| expected.iter().map(|p| p[c]).fold(f32::INFINITY, f32::min));
        let max: [f32; 3] = std::array::from_fn(|c| {
            expected
                .iter()
                .map(|p| p[c])
                .fold(f32::NEG_INFINITY, f32::max)
        });
        assert_eq!(
            (bounds.min, bounds.max),
            (min, max),
            "POSITION min/max of node {}",
            entry.node
        );
        assert!(reader.read_normals().is_some());
        let uv0: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
        match entry.mesh {
            0 => {
                let expected: Vec<_> = entry
                    .xref
                    .iter()
                    .map(|&x| fixture.quad_uv0[x as usize])
                    .collect();
                assert_eq!(uv0, expected);
                let colours: Vec<[u8; 4]> = reader.read_colors(0).unwrap().into_rgba_u8().collect();
                let expected: Vec<[u8; 4]> = entry
                    .xref
                    .iter()
                    .map(|&x| {
                        let c = fixture.quad_colours[x as usize];
                        [c[0], c[1], c[2], 255]
                    })
                    .collect();
                assert_eq!(colours, expected);
            }
            1 => {
                let tangents: Vec<[f32; 4]> = reader.read_tangents().unwrap().collect();
                let expected: Vec<_> = entry
                    .xref
                    .iter()
                    .map(|&x| fixture.tetra_tangents[x as usize])
                    .collect();
                assert_eq!(tangents, expected);
            }
            _ => assert_eq!(uv0, entry.uv1, "TEXCOORD_0 added as a copy of TEXCOORD_1"),
        }
    }

    // The plain quad still draws the source geometry.
    let plain = nodes[3].mesh().unwrap().primitives().next().unwrap();
    let reader = plain.reader(|b| Some(&buffers[b.index()]));
    assert_eq!(
        reader.read_positions().unwrap().collect::<Vec<_>>(),
        fixture.quad_positions
    );
    assert!(reader.read_tex_coords(1).is_none());

    // The embedded light map: sRGB(E / k) in 8 bits.
    let lightmap_texture = json["materials"]
        .as_array()
        .unwrap()
        .iter()
        .find_map(|m| m["extensions"]["MOZ_lightmap"]["index"].as_u64())
        .unwrap() as usize;
    let image_index = json["textures"][lightmap_texture]["source"]
        .as_u64()
        .unwrap() as usize;
    let png = &images[image_index];
    assert_eq!((png.width, png.height), (32, 16));
    assert_eq!(png.format, gltf::image::Format::R8G8B8);
    let texel = |x: usize, y: usize| &png.pixels[(y * 32 + x) * 3..][..3];
    for (&code, e) in texel(3, 5).iter().zip([35.0, 17.5, 8.75]) {
        assert_dithered_code(code, e / written.lightmap_intensity);
    }
    assert_eq!(texel(31, 15)[0], 255, "above the percentile clips");
    // The source's external texture is embedded too.
    let albedo = &images[json["textures"][0]["source"].as_u64().unwrap() as usize];
    assert_eq!((albedo.width, albedo.height), (2, 2));

    if let Some((ok, text)) = validate(&out) {
        assert!(ok, "glTF Validator found errors:\n{text}");
        assert!(text.contains(" 0 errors"), "{text}");
    }
}

/// Two atlas pages: every page gets a texture of its own, one intensity covers both, and each
/// light-mapped primitive's material points at its own page's texture, materials being copied
/// per page (the two tetrahedron instances share a mesh and a material but lie on different
/// pages).
#[test]
fn lightmapped_glb_gives_each_page_its_own_texture() {
    let dir = scratch("glb-pages-writer");
    let fixture = write_fixture(&dir);
    let mut primitives = fixture_primitives();
    // quad, tetra A, tetra B, triangle
    for (entry, page) in primitives.iter_mut().zip([1, 0, 1, 1]) {
        entry.page = page;
    }
    let page_0 = fixture_lightmap();
    let mut page_1 = page_0.clone();
    for p in &mut page_1.pixels {
        p[..3].iter_mut().for_each(|c| *c *= 2.0);
    }
    let out = dir.join("pages.glb");
    let written = write_lightmapped_glb(
        &fixture.gltf_path,
        &primitives,
        &[page_0, page_1],
        &[],
        LightmapEncoding::Srgb8,
        &out,
    )
    .unwrap();
    // One scale for both pages: page 1's largest covered R, 2 · (10·30 + 15).
    assert_eq!(written.lightmap_intensity, 630.0);

    let (document, _, images) = gltf::import(&out).unwrap();
    let json = glb_json(&out);
    assert_eq!(json["images"].as_array().unwrap().len(), 1 + 2);
    assert_eq!(json["textures"].as_array().unwrap().len(), 1 + 2);
    let nodes: Vec<_> = document.nodes().collect();
    let material_of = |n: usize| {
        let m = nodes[n].mesh().unwrap().primitives().next().unwrap();
        json["materials"][m.material().index().unwrap()].clone()
    };
    let mut textures = BTreeMap::new();
    for entry in &primitives {
        let moz = &material_of(entry.node)["extensions"]["MOZ_lightmap"];
        assert_eq!(moz["texCoord"], 1, "node {}", entry.node);
        assert_eq!(moz["intensity"].as_f64().unwrap(), 630.0);
        let texture = moz["index"].as_u64().unwrap() as usize;
        assert_eq!(
            *textures.entry(entry.page).or_insert(texture),
            texture,
            "one texture per page"
        );
        assert_eq!(
            json["textures"][texture]["extras"]["kiln"]["page"],
            entry.page
        );
        // The texture decodes to its own page: texel (3, 5) holds E = 35 · (page + 1).
        let png = &images[json["textures"][texture]["source"].as_u64().unwrap() as usize];
        let e = 35.0 * (entry.page + 1) as f32;
        assert_dithered_code(png.pixels[(5 * 32 + 3) * 3], e / 630.0);
    }
    assert_eq!(textures.len(), 2);
    assert_eq!(
        json["textures"][textures[&1]]["name"],
        "kiln light map, page 1"
    );
    assert_eq!(material_of(1)["name"], "red", "page 0: changed in place");
    assert_eq!(material_of(2)["name"], "red (light-mapped, page 1)");
    assert_eq!(material_of(0)["name"], "textured (light-mapped, page 1)");
    assert_eq!(
        material_of(4)["name"],
        "kiln light-mapped default material, page 1"
    );
    assert!(
        material_of(3).get("extensions").is_none(),
        "the plain quad keeps the plain material"
    );
    assert_eq!(json["materials"].as_array().unwrap().len(), 2 + 3);
    if let Some((ok, text)) = validate(&out) {
        assert!(ok, "glTF Validator found errors:\n{text}");
        assert!(text.contains(" 0 errors"), "{text}");
    }
}

#[test]
fn lightmapped_glb_from_a_glb_source_round_trips() {
    let dir = scratch("glb-from-glb");
    let fixture = write_fixture(&dir);
    let primitives = fixture_primitives();
    let lightmap = fixture_lightmap();
    let first = dir.join("first.glb");
    write_lightmapped_glb(
        &fixture.gltf_path,
        &primitives,
        std::slice::from_ref(&lightmap),
        &[],
        LightmapEncoding::Srgb8,
        &first,
    )
    .unwrap();
    // Light-map the glb again: only the plain quad (node 3), from the GLB binary chunk.
    let again = vec![LightmappedPrimitive {
        node: 3,
        mesh: glb_json(&first)["nodes"][3]["mesh"].as_u64().unwrap() as usize,
        primitive: 0,
        xref: vec![0, 1, 2, 3],
        uv1: vec![[0.5, 0.5], [1.0, 0.5], [1.0, 1.0], [0.5, 1.0]],
        indices: vec![0, 1, 2, 0, 2, 3],
        page: 0,
    }];
    let second = dir.join("second.glb");
    write_lightmapped_glb(
        &first,
        &again,
        std::slice::from_ref(&lightmap),
        &[],
        LightmapEncoding::Srgb8,
        &second,
    )
    .unwrap();
    let (document, buffers, _) = gltf::import(&second).unwrap();
    let primitive = document
        .nodes()
        .nth(3)
        .unwrap()
        .mesh()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()]));
    assert_eq!(
        reader.read_positions().unwrap().collect::<Vec<_>>(),
        fixture.quad_positions
    );
    assert_eq!(
        reader
            .read_tex_coords(1)
            .unwrap()
            .into_f32()
            .collect::<Vec<_>>(),
        again[0].uv1
    );
    // Node 0's earlier light-mapping survives.
    let quad = document
        .nodes()
        .next()
        .unwrap()
        .mesh()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let reader = quad.reader(|b| Some(&buffers[b.index()]));
    assert_eq!(
        reader
            .read_tex_coords(1)
            .unwrap()
            .into_f32()
            .collect::<Vec<_>>(),
        primitives[0].uv1
    );
    if let Some((ok, text)) = validate(&second) {
        assert!(ok, "glTF Validator found errors:\n{text}");
    }
}

#[test]
fn lightmapped_glb_rejects_entries_that_do_not_fit() {
    let dir = scratch("glb-errors");
    let fixture = write_fixture(&dir);
    let lightmap = fixture_lightmap();
    let out = dir.join("bad.glb");
    /// Spoils one entry in one way.
    type Spoil = fn(&mut LightmappedPrimitive);
    let cases: [(&str, Spoil); 8] = [
        ("draws mesh", |p| p.mesh = 1),
        ("no such node", |p| p.node = 99),
        ("no such primitive", |p| p.primitive = 3),
        ("out of range for 4 source vertices", |p| p.xref[0] = 4),
        ("uv1 entries", |p| p.uv1.truncate(5)),
        ("out of range for 6 new vertices", |p| p.indices[2] = 6),
        ("triangle list", |p| p.indices.truncate(5)),
        ("light-map page 1 does not exist (1 given)", |p| p.page = 1),
    ];
    for (expected, break_it) in cases {
        let mut primitives = fixture_primitives();
        break_it(&mut primitives[0]);
        let err = write_lightmapped_glb(
            &fixture.gltf_path,
            &primitives,
            std::slice::from_ref(&lightmap),
            &[],
            LightmapEncoding::Srgb8,
            &out,
        )
        .unwrap_err();
        assert!(matches!(err, OutputError::InvalidPrimitive { .. }), "{err}");
        assert!(
            err.to_string().contains(expected),
            "{err} should say {expected:?}"
        );
        assert!(!out.exists());
    }
    let mut twice = fixture_primitives();
    twice.push(twice[0].clone());
    let err = write_lightmapped_glb(
        &fixture.gltf_path,
        &twice,
        std::slice::from_ref(&lightmap),
        &[],
        LightmapEncoding::Srgb8,
        &out,
    )
    .unwrap_err();
    assert!(err.to_string().contains("listed twice"), "{err}");

    std::fs::write(dir.join("broken.gltf"), "{ \"asset\": {} }").unwrap();
    let err = write_lightmapped_glb(
        &dir.join("broken.gltf"),
        &[],
        std::slice::from_ref(&lightmap),
        &[],
        LightmapEncoding::Srgb8,
        &out,
    )
    .unwrap_err();
    assert!(matches!(err, OutputError::Gltf { .. }), "{err}");
}

#[test]
fn lightmapped_glb_uses_u32_indices_past_65535_vertices() {
    let dir = scratch("glb-u32");
    let fixture = write_fixture(&dir);
    let vertices = 65_536_u32;
    let quad = LightmappedPrimitive {
        node: 0,
        mesh: 0,
        primitive: 0,
        xref: (0..vertices).map(|i| i % 4).collect(),
        uv1: (0..vertices)
            .map(|i| [(i % 256) as f32 / 256.0, (i / 256) as f32 / 256.0])
            .collect(),
        indices: (0..vertices - 1).flat_map(|i| [i, i + 1, i / 2]).collect(),
        page: 0,
    };
    let out = dir.join("big.glb");
    write_lightmapped_glb(
        &fixture.gltf_path,
        std::slice::from_ref(&quad),
        &[fixture_lightmap()],
        &[],
        LightmapEncoding::Srgb8,
        &out,
    )
    .unwrap();
    let (document, buffers, _) = gltf::import(&out).unwrap();
    let primitive = document
        .nodes()
        .next()
        .unwrap()
        .mesh()
        .unwrap()
        .primitives()
        .next()
        .unwrap();
    let reader = primitive.reader(|b| Some(&buffers[b.index()]));
    let indices = reader.read_indices().unwrap();
    assert!(matches!(indices, gltf::mesh::util::ReadIndices::U32(_)));
    assert_eq!(indices.into_u32().collect::<Vec<_>>(), quad.indices);
    assert_eq!(
        reader
            .read_tex_coords(1)
            .unwrap()
            .into_f32()
            .collect::<Vec<_>>(),
        quad.uv1
    );
}

// ---------------------------------------------------------------------------------------------
// Light-mapped glb of a multi-page bake

/// The sRGB decoding of an 8-bit light-map value, times the `MOZ_lightmap` intensity `k`:
/// irradiance in W/m².
fn decode_texel(byte: u8, k: f32) -> f32 {
    k * srgb_to_linear(f32::from(byte) / 255.0)
}

/// The 8-bit quantisation error of the .glb's sRGB8 encoding at irradiance `e` (W/m²) with
/// intensity `k`: how far the decoded value may lie from min(e, k), 1.5 code values either side
/// in sRGB (±1 of triangular dither, then rounding), plus f32 rounding.
fn quantisation_bound(e: f32, k: f32) -> f32 {
    let s = srgb_oetf(e / k);
    let half = 1.5 / 255.0;
    let above = srgb_to_linear((s + half).min(1.0)) - srgb_to_linear(s);
    let below = srgb_to_linear(s) - srgb_to_linear((s - half).max(0.0));
    k * (above.max(below) + 1e-5)
}

/// A bake whose atlas has several pages (the shipped Cornell box with its short block drawn
/// twice more, scaled down and floating, by nodes of their own: an instanced mesh; 300 texels/m
/// on 256² pages) gives a valid .glb in which every light-mapped primitive samples its own
/// page: decoding the texture its material names at its TEXCOORD_1 reads the bake's EXR texels
/// of that page, within the 8-bit quantisation, and not those of page 0.
#[test]
fn multi_page_bake_gives_each_primitive_its_own_page() {
    const TEXELS_PER_UNIT: f32 = 300.0;
    const MAX_ATLAS: u32 = 256;
    /// The short block's mesh in the shipped scene.
    const SHORT_BLOCK: usize = 6;
    let dir = scratch("glb-pages");
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    std::fs::copy(scenes.join("cornell-box.bin"), dir.join("cornell-box.bin")).unwrap();
    let mut gltf: Value =
        serde_json::from_slice(&std::fs::read(scenes.join("cornell-box.gltf")).unwrap()).unwrap();
    for translation in [[0.3, 0.35, 0.3], [0.1, 0.3, 0.05]] {
        let nodes = gltf["nodes"].as_array_mut().unwrap();
        nodes.push(
            json!({ "mesh": SHORT_BLOCK, "translation": translation, "scale": [0.4, 0.4, 0.4] }),
        );
        let node = nodes.len() - 1;
        gltf["scenes"][0]["nodes"]
            .as_array_mut()
            .unwrap()
            .push(json!(node));
    }
    let scene_path = dir.join("instanced-box.gltf");
    std::fs::write(&scene_path, gltf.to_string()).unwrap();
    let mut opts = BakeOptions::new(scene_path.clone());
    opts.out = Some(dir.join("out"));
    opts.quality = Quality::Preview;
    opts.photons = Some(20_000);
    opts.texels_per_unit = Some(TEXELS_PER_UNIT);
    opts.max_atlas = MAX_ATLAS;
    let baked = run_bake(&opts, &mut Progress::new(true)).unwrap();
    let pages = baked.report().unwrap().atlas.pages as usize;
    assert!(pages >= 3, "{pages} atlas pages");

    let glb = baked.out.join("scene.glb");
    if let Some((ok, text)) = validate(&glb) {
        assert!(ok, "glTF Validator found errors:\n{text}");
        assert!(text.contains(" 0 errors"), "{text}");
    }

    // The bake's own record of where each primitive lies: the re-derived atlas.
    let scene = kiln::scene::load(&scene_path).unwrap();
    let atlas = unwrap(
        &scene,
        &AtlasSettings {
            texels_per_unit: TEXELS_PER_UNIT,
            max_size: MAX_ATLAS,
            ..AtlasSettings::default()
        },
    )
    .unwrap();
    let entries = atlas.lightmapped_primitives(&scene);
    let exr: Vec<RgbaImage> = (0..pages)
        .map(|p| {
            let suffix = if p == 0 {
                String::new()
            } else {
                format!("-{p}")
            };
            read_exr(&baked.out.join(format!("photon/total{suffix}.exr"))).unwrap()
        })
        .collect();
    let instance_pages = |mesh: usize| -> BTreeSet<u32> {
        entries
            .iter()
            .filter(|e| e.mesh == mesh)
            .map(|e| e.page)
            .collect()
    };
    assert!(
        instance_pages(SHORT_BLOCK).len() > 1,
        "the short block's instances lie on different pages: {:?}",
        instance_pages(SHORT_BLOCK)
    );
    assert!(
        entries
            .iter()
            .map(|e| e.page)
            .collect::<BTreeSet<_>>()
            .len()
            >= 3,
        "light-mapped primitives on at least 3 pages"
    );

    let (document, buffers, images) = gltf::import(&glb).unwrap();
    let json = glb_json(&glb);
    let nodes: Vec<_> = document.nodes().collect();
    let mut textures_used = BTreeSet::new();
    let (mut samples, mut other_pages, mut unlike_page_0) = (0, 0, 0);
    for entry in &entries {
        let primitive = nodes[entry.node]
            .mesh()
            .unwrap()
            .primitives()
            .nth(entry.primitive)
            .unwrap();
        let material = &json["materials"][primitive.material().index().unwrap()];
        let moz = &material["extensions"]["MOZ_lightmap"];
        assert_eq!(moz["texCoord"], 1, "node {}", entry.node);
        let k = moz["intensity"].as_f64().unwrap() as f32;
        let texture = moz["index"].as_u64().unwrap() as usize;
        textures_used.insert(texture);
        let png = &images[json["textures"][texture]["source"].as_u64().unwrap() as usize];
        let own = &exr[entry.page as usize];
        assert_eq!((png.width, png.height), (own.width, own.height));
        assert_eq!(png.format, gltf::image::Format::R8G8B8);

        let reader = primitive.reader(|b| Some(&buffers[b.index()]));
        let uv1: Vec<[f32; 2]> = reader.read_tex_coords(1).unwrap().into_f32().collect();
        let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        // The texels under each triangle's centroid and under the points (4, 1, 1)/6 towards
        // its corners, the same texels in both images.
        let weights = [
            [2.0, 2.0, 2.0],
            [4.0, 1.0, 1.0],
            [1.0, 4.0, 1.0],
            [1.0, 1.0, 4.0],
        ];
        for (triangle, w) in indices
            .chunks_exact(3)
            .flat_map(|t| weights.iter().map(move |w| (t, w)))
        {
            let uv = |c: usize| {
                (0..3)
                    .map(|k| w[k] * uv1[triangle[k] as usize][c])
                    .sum::<f32>()
                    / 6.0
            };
            let x = ((uv(0) * own.width as f32) as u32).min(own.width - 1);
            let y = ((uv(1) * own.height as f32) as u32).min(own.height - 1);
            let texel = &png.pixels[((y * png.width + x) * 3) as usize..][..3];
            let decoded: [f32; 3] = std::array::from_fn(|c| decode_texel(texel[c], k));
            let near = |expected: [f32; 4]| {
                (0..3).all(|c| {
                    let e = expected[c].min(k);
                    (decoded[c] - e).abs() <= quantisation_bound(e, k)
                })
            };
            assert!(
                near(own.pixel(x, y)),
                "node {} on page {}, texel ({x}, {y}): the .glb gives {decoded:?}, the EXR {:?}",
                entry.node,
                entry.page,
                own.pixel(x, y)
            );
            samples += 1;
            if entry.page != 0 {
                other_pages += 1;
                unlike_page_0 += usize::from(!near(exr[0].pixel(x, y)));
            }
        }
    }
    assert_eq!(textures_used.len(), pages, "one light-map texture per page");
    // Page 0 would read other texels: the check above tells the pages apart.
    assert!(
        other_pages > 0 && unlike_page_0 * 10 >= other_pages * 9,
        "{unlike_page_0} of {other_pages} samples off page 0 differ from page 0"
    );
    println!(
        "{samples} points sampled on {pages} pages, {other_pages} off page 0, \
         {unlike_page_0} of them unlike page 0"
    );
}

/// Asserts that `code` is what the sRGB8 encoding may write for the linear value `e / k` =
/// `scaled`: within 1.5 codes of 255 · sRGB_OETF(scaled) (±1 of triangular dither, then
/// rounding).
fn assert_dithered_code(code: u8, scaled: f32) {
    let exact = 255.0 * srgb_oetf(scaled);
    assert!(
        (f32::from(code) - exact).abs() < 1.5,
        "code {code} for {exact:.3}"
    );
}

/// A 64 × 64 page for the encoding tests: row 0 at E = 1 W/m² (so sRGB8's 99.9th percentile
/// and RGBM's maximum are both k = 1), the other rows a dark grey ramp E(x) = 0.002 +
/// 0.002 · x / 63 W/m² (sRGB codes 6.6 to 13.2 under k = 1: a step every 10 texels), and one
/// black texel.
fn dark_ramp_page() -> RgbaImage {
    let mut page = RgbaImage::new(64, 64);
    for y in 0..64 {
        for x in 0..64 {
            let e = if y == 0 {
                1.0
            } else {
                0.002 + 0.002 * x as f32 / 63.0
            };
            *page.pixel_mut(x, y) = [e, e, e, 1.0];
        }
    }
    *page.pixel_mut(5, 5) = [0.0, 0.0, 0.0, 1.0];
    page
}

/// The light-map PNG of a .glb written with `encoding` from [`dark_ramp_page`], with its
/// `MOZ_lightmap` intensity and the texture's `extras.kiln`.
fn encoded_ramp(encoding: LightmapEncoding, name: &str) -> (gltf::image::Data, f32, Value) {
    let dir = scratch(name);
    let fixture = write_fixture(&dir);
    let out = dir.join("ramp.glb");
    let written = write_lightmapped_glb(
        &fixture.gltf_path,
        &fixture_primitives(),
        &[dark_ramp_page()],
        &[],
        encoding,
        &out,
    )
    .unwrap();
    let (_, _, images) = gltf::import(&out).unwrap();
    let json = glb_json(&out);
    let texture = json["materials"]
        .as_array()
        .unwrap()
        .iter()
        .find_map(|m| m["extensions"]["MOZ_lightmap"]["index"].as_u64())
        .unwrap() as usize;
    let image = json["textures"][texture]["source"].as_u64().unwrap() as usize;
    let extras = json["textures"][texture]["extras"]["kiln"].clone();
    (images[image].clone(), written.lightmap_intensity, extras)
}

/// The sRGB8 encoding dithers: along the dark ramp, each column's mean code over its 63 rows
/// lies within 0.3 codes of 255 · sRGB_OETF(E/k), where plain rounding errs by up to half a
/// code on every row alike (the bands). The dither is ±1 code triangular, so a column mean's
/// σ is √(1/6 + 1/12) / √63 = 0.063 codes and the bound is 4.8σ. Black stays black.
#[test]
fn srgb8_light_maps_are_dithered_without_bands() {
    let (png, k, extras) = encoded_ramp(LightmapEncoding::Srgb8, "glb-srgb8-ramp");
    assert_eq!(k, 1.0);
    assert_eq!(extras["transfer"], "sRGB");
    assert_eq!(png.format, gltf::image::Format::R8G8B8);
    let code = |x: usize, y: usize, c: usize| f32::from(png.pixels[(y * 64 + x) * 3 + c]);
    let (mut worst, mut worst_rounded) = (0.0f32, 0.0f32);
    for x in 0..64 {
        let exact = 255.0 * srgb_oetf(0.002 + 0.002 * x as f32 / 63.0);
        let rows: Vec<usize> = (1..64).filter(|&y| (x, y) != (5, 5)).collect();
        for c in 0..3 {
            let mean = rows.iter().map(|&y| code(x, y, c)).sum::<f32>() / rows.len() as f32;
            worst = worst.max((mean - exact).abs());
        }
        worst_rounded = worst_rounded.max(((exact + 0.5).floor() - exact).abs());
    }
    assert!(worst < 0.3, "a column's mean code is {worst} off");
    assert!(worst_rounded > 0.45, "the ramp must band without dither");
    assert_eq!(&png.pixels[(5 * 64 + 5) * 3..][..3], &[0, 0, 0]);
    assert_eq!(
        &png.pixels[..3],
        &[255, 255, 255],
        "k itself is not dithered"
    );
}

/// RGBM keeps the dark ramp to within 0.64 % (where sRGB8 steps by 8–15 %): A = ⌈255·E/k⌉ is 1
/// or 2 there, so RGB holds E/(A·k/255) ∈ [0.51, 1], sRGB codes 189–255, where one code is at
/// most 2.4/(255·0.74) = 1.27 % of the value and rounding errs by half of that (0.58 % is
/// the worst on this ramp). Row 0 decodes to k exactly and black stays black.
#[test]
fn rgbm_light_maps_keep_dark_texels_precise() {
    let (png, k, extras) = encoded_ramp(LightmapEncoding::Rgbm, "glb-rgbm-ramp");
    assert_eq!(k, 1.0);
    assert_eq!(extras["transfer"], "RGBM");
    assert_eq!(extras["irradianceScale"], 1.0);
    assert_eq!(png.format, gltf::image::Format::R8G8B8A8);
    let decode = |x: usize, y: usize| -> [f32; 3] {
        let p = &png.pixels[(y * 64 + x) * 4..][..4];
        let m = f32::from(p[3]) / 255.0 * k;
        std::array::from_fn(|c| srgb_to_linear(f32::from(p[c]) / 255.0) * m)
    };
    let mut worst = 0.0f32;
    for y in 1..64 {
        for x in 0..64 {
            if (x, y) == (5, 5) {
                assert_eq!(decode(x, y), [0.0; 3]);
                continue;
            }
            let e = 0.002 + 0.002 * x as f32 / 63.0;
            for d in decode(x, y) {
                worst = worst.max((d - e).abs() / e);
            }
        }
    }
    assert!(worst < 0.0064, "worst relative error {worst}");
    for d in decode(7, 0) {
        assert!((d - 1.0).abs() < 1e-6, "{d}");
    }
}

/// A `--directional` bake over several pages: its .glb passes the Khronos validator with no
/// errors, and every page's texture names that page's directional EXRs in
/// `extras.kiln.directional`, as report.json does, files that exist beside the .glb and
/// cover the same texels as the page's total light map.
#[test]
fn directional_bake_references_its_maps_from_a_valid_glb() {
    let dir = scratch("glb-directional");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.gltf");
    let mut opts = BakeOptions::new(scene);
    opts.out = Some(dir.join("out"));
    opts.quality = Quality::Preview;
    opts.photons = Some(20_000);
    opts.texels_per_unit = Some(100.0);
    opts.max_atlas = 128;
    opts.directional = true;
    let baked = run_bake(&opts, &mut Progress::new(true)).unwrap();
    let report = baked.report().unwrap();
    let pages = report.atlas.pages as usize;
    assert!(pages >= 2, "{pages} atlas pages");
    let listed = &report
        .photon
        .as_ref()
        .unwrap()
        .directional
        .as_ref()
        .unwrap()
        .pages;
    assert_eq!(listed.len(), pages);

    let glb = baked.out.join("scene.glb");
    if let Some((ok, text)) = validate(&glb) {
        assert!(ok, "glTF Validator found errors:\n{text}");
        assert!(text.contains(" 0 errors"), "{text}");
    }
    let json = glb_json(&glb);
    let mut seen = BTreeSet::new();
    for texture in json["textures"].as_array().unwrap() {
        let Some(kiln) = texture["extras"].get("kiln") else {
            continue;
        };
        let page = kiln["page"].as_u64().unwrap() as usize;
        let files = &listed[page];
        assert_eq!(
            kiln["directional"],
            json!({ "l0": files.l0, "l1": files.l1 })
        );
        let total = if page == 0 {
            "photon/total.exr".to_string()
        } else {
            format!("photon/total-{page}.exr")
        };
        let total = read_exr(&baked.out.join(total)).unwrap();
        for file in [&files.l0, &files.l1] {
            let img = read_exr(&baked.out.join(file)).unwrap();
            assert_eq!((img.width, img.height), (total.width, total.height));
            for (a, b) in img.pixels.iter().zip(&total.pixels) {
                assert_eq!(a[3], b[3], "{file}: the total map's coverage");
            }
        }
        seen.insert(page);
    }
    assert_eq!(seen.len(), pages, "a texture per page");
}
