//! Whole-pipeline cross-checks on the shipped Cornell box: photon-mapped and radiosity light
//! maps agree per wall and seen from the camera, the photon-map error falls with photons,
//! rendering with the baked maps agrees with the path tracer, and a comparison without
//! radiosity maps fails cleanly.

use crate::common::test_seed;
use kiln::pipeline::{
    run_bake, run_render, BakeOptions, CameraChoice, Method, Progress, Quality, RenderIndirect,
    RenderOptions,
};
use std::path::{Path, PathBuf};

fn cornell() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.gltf")
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kiln-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn photon_and_radiosity_agree_per_wall() {
    let out = temp_dir("cross-check");
    let opts = BakeOptions {
        out: Some(out.clone()),
        method: Method::Both,
        quality: Quality::Preview,
        // Coarser texels or patches than these bias the floor: radiosity's vertex
        // interpolation spreads the dark patches under the blocks into the lit floor around
        // them (at 60 texels/m and 8 cm patches the floor reads 5.5% apart).
        texels_per_unit: Some(150.0),
        patch_size: 0.05,
        hemicube: 64,
        seed: test_seed(1),
        ..BakeOptions::new(cornell())
    };
    run_bake(&opts, &mut Progress::new(true)).unwrap();
    let text = std::fs::read_to_string(out.join("compare/summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    // The bar: mean total irradiance per wall within 5%. Both estimates are far less
    // noisy than that over a whole wall (thousands of texels), so a miss is a real error.
    for wall in ["floor", "ceiling", "back_wall", "left_wall", "right_wall"] {
        let ratio = summary["total"]["by_mesh"][format!("mesh \"{wall}\"")]["mean_ratio"]
            .as_f64()
            .unwrap_or_else(|| panic!("{wall} missing from {summary}"));
        assert!(
            (ratio - 1.0).abs() < 0.05,
            "{wall}: photon / radiosity = {ratio}"
        );
    }
    // Seen from the camera the picture is as bright with either map, within the same 5%.
    for c in ["direct", "indirect", "total"] {
        let camera = &summary[c]["camera"];
        let ratio = camera["mean_ratio"].as_f64().unwrap();
        assert!(
            (ratio - 1.0).abs() < 0.05,
            "{c} seen from the camera: {camera}"
        );
        let png = camera["false_colour"].as_str().unwrap();
        assert!(Path::new(png).is_file(), "{png}");
    }
    // The photon-map error falls as photons are added, as far as the reference allows. The
    // study's RMS difference from radiosity is the photons' noise, whose square falls as 1/N,
    // over a floor F where the two methods' own errors meet (radiosity's 5 cm patches, the
    // k-NN estimate's blur): e(N)² = F² + A/N. Measured over seeds 1–6 of this bake (6 250 to
    // 200 000 photons), mean ± standard deviation:
    //
    //                e(1/32)          e(all)            e(all)/e(1/32)
    //   gather_rms   0.0966 ± 0.0071  0.0650 ± 0.0028   0.675 ± 0.040
    //   density_rms  0.397 ± 0.023    0.252 ± 0.015     0.635 ± 0.033
    //
    // The gather's error at 1/32 of the photons was 0.130 ± 0.011 (ratio 0.533) before the
    // precomputed irradiance near concave edges was corrected for the part of its disc beyond
    // the edge: most of that error was the edges' bias, which grows with the estimate's
    // radius, so few photons gained most. Variance alone, with no floor, would give a ratio of
    // 1/√32 = 0.18. Bounds at 4σ of the replicates: the ratio and the error at the full count,
    // which bounds the floor. Planted in the gather (seed 1), a 3 % bias downwards raises
    // e(all) to 0.080, over its bound; one upwards lowers e(1/32) to 0.080 and so raises the
    // ratio to 0.845, over its bound: both fail.
    let points = summary["photon_convergence"].as_array().unwrap();
    let error = |i: usize, key: &str| points[i][key].as_f64().unwrap();
    let last = points.len() - 1;
    assert_eq!(error(0, "photons") * 32.0, error(last, "photons"));
    for (key, max_ratio, max_error) in [("gather_rms", 0.835, 0.076), ("density_rms", 0.77, 0.311)]
    {
        let ratio = error(last, key) / error(0, key);
        println!(
            "{key}: {:.4} at 1/32 of the photons, {:.4} at all (bound {max_error}), ratio \
             {ratio:.3} (bound {max_ratio})",
            error(0, key),
            error(last, key)
        );
        assert!(
            ratio < max_ratio && error(last, key) < max_error,
            "{key} does not fall with photons as the replicates did: {points:?}"
        );
    }
    for plot in ["photon-convergence.svg", "radiosity-residual.svg"] {
        let svg = std::fs::read_to_string(out.join("compare").join(plot)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("<polyline"),
            "{plot}"
        );
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn lightmap_render_agrees_with_the_path_tracer() {
    let baked = temp_dir("render-check");
    let bake = BakeOptions {
        out: Some(baked.clone()),
        quality: Quality::Preview,
        texels_per_unit: Some(120.0),
        ..BakeOptions::new(cornell())
    };
    run_bake(&bake, &mut Progress::new(true)).unwrap();
    let render = |indirect, spp, seed| {
        let out = baked.join(format!("{indirect:?}-{seed}.exr"));
        run_render(
            &RenderOptions {
                scene: cornell(),
                lightmaps: Some(baked.clone()),
                camera: CameraChoice::Index(0),
                width: 48,
                height: 48,
                spp,
                out: Some(out.clone()),
                indirect,
                seed,
                photons: 0,
                exposure_stops: 0.0,
                max_memory: None,
            },
            &mut Progress::new(true),
        )
        .unwrap();
        kiln::output::read_exr(&out).unwrap()
    };
    // The light-mapped image at 256 spp is far less noisy than the path tracer at 512.
    let mapped = render(RenderIndirect::Lightmap, 256, 3);
    let path = render(RenderIndirect::Path, 512, 3);
    let path_again = render(RenderIndirect::Path, 512, 4);
    let mean = |img: &kiln::output::RgbaImage| {
        img.pixels
            .iter()
            .map(|p| (p[0] + p[1] + p[2]) as f64 / 3.0)
            .sum::<f64>()
            / img.pixels.len() as f64
    };
    // The path tracer's image mean over 48² pixels × 512 paths has a relative standard error
    // well under 0.5% here; the 2% bar of the issue is what remains for the bake's bias.
    let (m, p) = (mean(&mapped), mean(&path));
    assert!(
        (m / p - 1.0).abs() < 0.02,
        "light-mapped mean {m} vs path-traced {p}"
    );
    // Per pixel: the light-mapped image is no further from the path tracer's than a second
    // path-traced image with another seed is (RMS relative difference, over covered pixels).
    // E[rms(L, P)²] = σ_L² + σ_P² + bias², E[rms(P, P')²] = 2σ_P²: the check holds while the
    // light map's per-pixel bias and noise together stay under the path tracer's own noise
    // (measured: 0.085 against 0.092, with σ_L ≈ 0.017 and σ_P ≈ 0.065).
    let rms = |a: &kiln::output::RgbaImage, b: &kiln::output::RgbaImage| {
        let (mut sum, mut n) = (0.0f64, 0);
        for (p, q) in a.pixels.iter().zip(&b.pixels) {
            let (x, y) = ((p[0] + p[1] + p[2]) as f64, (q[0] + q[1] + q[2]) as f64);
            if x + y > 0.0 {
                sum += ((x - y) / (0.5 * (x + y))).powi(2);
                n += 1;
            }
        }
        (sum / n as f64).sqrt()
    };
    let (mapped_vs_path, path_vs_path) = (rms(&mapped, &path), rms(&path_again, &path));
    assert!(
        mapped_vs_path < path_vs_path,
        "per-pixel RMS relative difference: light map vs path {mapped_vs_path}, path vs path \
         {path_vs_path}"
    );
    std::fs::remove_dir_all(&baked).unwrap();
}

#[test]
fn compare_without_radiosity_maps_is_an_error_and_writes_nothing() {
    let out = temp_dir("compare-photon-only");
    let opts = BakeOptions {
        out: Some(out.clone()),
        quality: Quality::Preview,
        texels_per_unit: Some(40.0),
        ..BakeOptions::new(cornell())
    };
    run_bake(&opts, &mut Progress::new(true)).unwrap();
    let err = kiln::pipeline::run_compare(&out, &mut Progress::new(true))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("radiosity") && err.contains("--method both"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|name| name.contains("compare"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
    std::fs::remove_dir_all(&out).unwrap();
}
