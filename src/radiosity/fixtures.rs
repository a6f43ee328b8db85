//! Analytic scenes built in code, for the radiosity tests and benches: planar convex polygons
//! (and point lights) written as a tiny glTF file with a `.bin` buffer and loaded through
//! [`crate::scene::load`], so they take the same path as any user scene.

use crate::math::Rgb;
use crate::scene::Scene;
use glam::Vec3;
use serde_json::json;
use std::path::{Path, PathBuf};

/// A glTF metallic-roughness material as the fixtures need it.
#[derive(Clone, Copy, Debug)]
pub struct QuadMaterial {
    /// Linear base colour: the diffuse albedo (or mirror reflectance when `metallic` = 1).
    pub base_color: Rgb,
    /// Emitted radiance in W/(m²·sr).
    pub emission: Rgb,
    pub metallic: f32,
    pub roughness: f32,
    pub double_sided: bool,
}

impl QuadMaterial {
    /// A single-sided Lambertian surface of albedo `albedo`.
    pub fn diffuse(albedo: Rgb) -> QuadMaterial {
        QuadMaterial {
            base_color: albedo,
            emission: Rgb::BLACK,
            metallic: 0.0,
            roughness: 1.0,
            double_sided: false,
        }
    }

    /// A single-sided Lambertian emitter: albedo `albedo`, emitted radiance `radiance`.
    pub fn emitter(albedo: Rgb, radiance: Rgb) -> QuadMaterial {
        QuadMaterial {
            emission: radiance,
            ..QuadMaterial::diffuse(albedo)
        }
    }

    /// A polished metal: a perfect mirror, outside radiosity's model.
    pub fn mirror(reflectance: Rgb) -> QuadMaterial {
        QuadMaterial {
            metallic: 1.0,
            roughness: 0.0,
            ..QuadMaterial::diffuse(reflectance)
        }
    }
}

/// A planar convex polygon, corners counter-clockwise seen from its front face, drawn as the
/// triangle fan (0, k, k + 1): scene triangles are numbered polygon by polygon in that order.
#[derive(Clone, Debug)]
pub struct Polygon {
    pub corners: Vec<Vec3>,
    /// Index into [`QuadScene::materials`].
    pub material: usize,
}

/// A scene made of polygons and point lights.
#[derive(Clone, Debug, Default)]
pub struct QuadScene {
    pub materials: Vec<QuadMaterial>,
    pub polygons: Vec<Polygon>,
    /// Point lights: position (m) and radiant intensity (W/sr).
    pub point_lights: Vec<(Vec3, Rgb)>,
}

impl QuadScene {
    /// Adds a material, returning its index.
    pub fn material(&mut self, m: QuadMaterial) -> usize {
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// Adds the parallelogram `origin + s·u + t·v`, s, t in [0, 1] (front face on the side of
    /// u × v): two triangles.
    pub fn quad(&mut self, origin: Vec3, u: Vec3, v: Vec3, material: usize) {
        self.polygon(
            vec![origin, origin + u, origin + u + v, origin + v],
            material,
        );
    }

    /// Adds a convex polygon (corners counter-clockwise seen from the front).
    ///
    /// # Panics
    /// With fewer than three corners.
    pub fn polygon(&mut self, corners: Vec<Vec3>, material: usize) {
        assert!(corners.len() >= 3, "a polygon needs three corners");
        self.polygons.push(Polygon { corners, material });
    }

    /// Adds a disc of radius `radius` around `centre`, front face towards `normal`, as a
    /// regular polygon of `segments` corners.
    pub fn disc(
        &mut self,
        centre: Vec3,
        normal: Vec3,
        radius: f32,
        segments: usize,
        material: usize,
    ) {
        let frame = crate::math::Frame::from_normal(normal.normalize());
        let corners = (0..segments)
            .map(|k| {
                let a = std::f32::consts::TAU * k as f32 / segments as f32;
                centre + frame.to_world(Vec3::new(a.cos(), a.sin(), 0.0)) * radius
            })
            .collect();
        self.polygon(corners, material);
    }

    /// The glTF JSON document and its binary buffer (all positions, then all indices).
    fn document(&self, bin_name: &str) -> (serde_json::Value, Vec<u8>) {
        let materials: Vec<_> = self
            .materials
            .iter()
            .map(|m| {
                let e = m.emission;
                let strength = e.max_component().max(1.0);
                json!({
                    "pbrMetallicRoughness": {
                        "baseColorFactor": [m.base_color.r, m.base_color.g, m.base_color.b, 1.0],
                        "metallicFactor": m.metallic,
                        "roughnessFactor": m.roughness,
                    },
                    "emissiveFactor": [e.r / strength, e.g / strength, e.b / strength],
                    "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": strength } },
                    "doubleSided": m.double_sided,
                })
            })
            .collect();
        let mut positions: Vec<u8> = Vec::new();
        let mut indices: Vec<u8> = Vec::new();
        let mut accessors = Vec::new();
        let mut primitives = Vec::new();
        for (k, poly) in self.polygons.iter().enumerate() {
            let (mut lo, mut hi) = (poly.corners[0], poly.corners[0]);
            for &c in &poly.corners {
                lo = lo.min(c);
                hi = hi.max(c);
            }
            accessors.push(json!({
                "bufferView": 0, "byteOffset": positions.len(), "componentType": 5126,
                "count": poly.corners.len(), "type": "VEC3",
                "min": lo.to_array(), "max": hi.to_array(),
            }));
            for c in &poly.corners {
                for x in c.to_array() {
                    positions.extend_from_slice(&x.to_le_bytes());
                }
            }
            let fan: Vec<u32> = (1..poly.corners.len() as u32 - 1)
                .flat_map(|i| [0, i, i + 1])
                .collect();
            accessors.push(json!({
                "bufferView": 1, "byteOffset": indices.len(), "componentType": 5125,
                "count": fan.len(), "type": "SCALAR",
            }));
            for i in fan {
                indices.extend_from_slice(&i.to_le_bytes());
            }
            primitives.push(json!({
                "attributes": { "POSITION": 2 * k },
                "indices": 2 * k + 1,
                "material": poly.material,
            }));
        }
        let mut nodes = vec![json!({ "mesh": 0 })];
        let lights: Vec<_> = self
            .point_lights
            .iter()
            .map(|(_, i)| {
                let s = i.max_component().max(f32::MIN_POSITIVE);
                json!({ "type": "point", "color": [i.r / s, i.g / s, i.b / s], "intensity": s })
            })
            .collect();
        for (k, (p, _)) in self.point_lights.iter().enumerate() {
            nodes.push(json!({
                "translation": p.to_array(),
                "extensions": { "KHR_lights_punctual": { "light": k } },
            }));
        }
        let views = json!([
            { "buffer": 0, "byteOffset": 0, "byteLength": positions.len() },
            { "buffer": 0, "byteOffset": positions.len(), "byteLength": indices.len() },
        ]);
        let mut bin = positions;
        bin.extend_from_slice(&indices);
        let mut doc = json!({
            "asset": { "version": "2.0" },
            "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_lights_punctual"],
            "scene": 0,
            "scenes": [{ "nodes": (0..nodes.len()).collect::<Vec<_>>() }],
            "nodes": nodes,
            "meshes": [{ "primitives": primitives }],
            "materials": materials,
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{ "uri": bin_name, "byteLength": bin.len() }],
        });
        if !lights.is_empty() {
            doc["extensions"] = json!({ "KHR_lights_punctual": { "lights": lights } });
        }
        (doc, bin)
    }

    /// Writes `dir/name.gltf` and `dir/name.bin`; returns the .gltf path.
    ///
    /// # Panics
    /// When the files cannot be written.
    pub fn write(&self, dir: &Path, name: &str) -> PathBuf {
        let bin_name = format!("{name}.bin");
        let (doc, bin) = self.document(&bin_name);
        std::fs::create_dir_all(dir).expect("create fixture directory");
        std::fs::write(dir.join(&bin_name), &bin).expect("write fixture .bin");
        let path = dir.join(format!("{name}.gltf"));
        std::fs::write(&path, serde_json::to_string(&doc).expect("JSON")).expect("write .gltf");
        path
    }

    /// Writes the scene into a fresh directory under the system temp dir and loads it.
    ///
    /// # Panics
    /// When writing or loading fails (a fixture bug).
    pub fn load(&self, name: &str) -> Scene {
        let dir = std::env::temp_dir().join(format!("kiln-fixture-{}-{name}", std::process::id()));
        let path = self.write(&dir, name);
        let scene = crate::scene::load(&path).expect("fixture scene loads");
        std::fs::remove_dir_all(&dir).ok();
        scene
    }

    /// An axis-aligned box [0, size]³ seen from inside: six inward-facing walls of one material.
    pub fn closed_box(size: f32, material: QuadMaterial) -> QuadScene {
        let mut s = QuadScene::default();
        let m = s.material(material);
        for (o, u, v) in box_walls(Vec3::ZERO, Vec3::splat(size)) {
            s.quad(o, u, v, m);
        }
        s
    }

    /// A Cornell-box-like room (0.55 m, after the measured Cornell box): white floor, ceiling
    /// and back wall, red left and green right walls, no front wall, a 0.13 × 0.105 m ceiling
    /// light of radiance `light_radiance`, and a short and a tall white block.
    pub fn cornell_box(light_radiance: Rgb) -> QuadScene {
        let mut s = QuadScene::default();
        let white = s.material(QuadMaterial::diffuse(Rgb::new(0.73, 0.73, 0.73)));
        let red = s.material(QuadMaterial::diffuse(Rgb::new(0.63, 0.065, 0.05)));
        let green = s.material(QuadMaterial::diffuse(Rgb::new(0.14, 0.45, 0.09)));
        let light = s.material(QuadMaterial::emitter(Rgb::splat(0.78), light_radiance));
        let w = 0.55;
        let (x, y, z) = (Vec3::X * w, Vec3::Y * w, Vec3::Z * w);
        s.quad(Vec3::ZERO, z, x, white); // floor, facing +y
        s.quad(y, x, z, white); // ceiling, facing −y
        s.quad(Vec3::ZERO, x, y, white); // back wall at z = 0, facing +z
        s.quad(Vec3::ZERO, y, z, red); // left wall at x = 0, facing +x
        s.quad(x, z, y, green); // right wall at x = w, facing −x
        let c = Vec3::new(w / 2.0, w - 1e-3, w / 2.0);
        let (lx, lz) = (0.13, 0.105);
        s.quad(
            c - Vec3::new(lx / 2.0, 0.0, lz / 2.0),
            Vec3::X * lx,
            Vec3::Z * lz,
            light,
        );
        for (lo, size) in [
            (Vec3::new(0.09, 0.0, 0.25), Vec3::new(0.165, 0.165, 0.165)),
            (Vec3::new(0.30, 0.0, 0.08), Vec3::new(0.165, 0.33, 0.165)),
        ] {
            // Outward-facing block faces (the bottom one rests on the floor and is left out).
            for (o, u, v) in box_walls(lo, lo + size).into_iter().skip(1) {
                s.quad(o + u + v, -v, -u, white);
            }
        }
        s
    }
}

/// The six walls of the box [lo, hi], each as (origin, u, v) facing inwards, bottom first.
fn box_walls(lo: Vec3, hi: Vec3) -> [(Vec3, Vec3, Vec3); 6] {
    let d = hi - lo;
    let (x, y, z) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
    [
        (lo, z, x),     // bottom, facing +y
        (lo + y, x, z), // top, facing −y
        (lo, x, y),     // back (z = lo), facing +z
        (lo + z, y, x), // front (z = hi), facing −z
        (lo, y, z),     // left (x = lo), facing +x
        (lo + x, z, y), // right (x = hi), facing −x
    ]
}
