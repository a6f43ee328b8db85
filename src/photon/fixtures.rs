//! Small analytic scenes built in code, for the photon tests and benches: quads, boxes,
//! materials and punctual lights written as a self-contained glTF (data-URI buffer) and loaded
//! through [`crate::scene::load`], so they exercise the same path as a user's file.

use crate::error::{Error, Result};
use crate::scene::Scene;
use glam::{Quat, Vec3};
use serde_json::{json, Value};
use std::sync::atomic::{AtomicU64, Ordering};

/// A material as the fixtures describe it (glTF metallic-roughness plus extensions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialDesc {
    /// Linear base colour: albedo, mirror reflectance or glass tint.
    pub base_color: [f32; 3],
    pub metallic: f32,
    pub roughness: f32,
    /// KHR_materials_transmission factor.
    pub transmission: f32,
    pub ior: f32,
    /// Emitted radiance in W/(m²·sr) (grey).
    pub emission: f32,
    pub double_sided: bool,
}

impl MaterialDesc {
    /// Lambertian with albedo `rgb`.
    pub fn diffuse(rgb: [f32; 3]) -> MaterialDesc {
        MaterialDesc {
            base_color: rgb,
            metallic: 0.0,
            roughness: 1.0,
            transmission: 0.0,
            ior: 1.5,
            emission: 0.0,
            double_sided: false,
        }
    }

    /// A perfect mirror of reflectance `rgb`.
    pub fn mirror(rgb: [f32; 3]) -> MaterialDesc {
        MaterialDesc {
            metallic: 1.0,
            roughness: 0.0,
            ..MaterialDesc::diffuse(rgb)
        }
    }

    /// Clear smooth glass of index `ior`.
    pub fn glass(ior: f32) -> MaterialDesc {
        MaterialDesc {
            transmission: 1.0,
            ior,
            roughness: 0.0,
            ..MaterialDesc::diffuse([1.0; 3])
        }
    }

    /// The same material emitting radiance `radiance` (W/(m²·sr)) from its front face.
    pub fn emitting(self, radiance: f32) -> MaterialDesc {
        MaterialDesc {
            emission: radiance,
            ..self
        }
    }

    /// The same material, double-sided.
    pub fn two_sided(self) -> MaterialDesc {
        MaterialDesc {
            double_sided: true,
            ..self
        }
    }

    fn to_json(self) -> Value {
        let [r, g, b] = self.base_color;
        let mut m = json!({
            "pbrMetallicRoughness": {
                "baseColorFactor": [r, g, b, 1.0],
                "metallicFactor": self.metallic,
                "roughnessFactor": self.roughness,
            },
            "doubleSided": self.double_sided,
            "extensions": {
                "KHR_materials_transmission": { "transmissionFactor": self.transmission },
                "KHR_materials_ior": { "ior": self.ior },
            },
        });
        if self.emission > 0.0 {
            m["emissiveFactor"] = json!([1.0, 1.0, 1.0]);
            m["extensions"]["KHR_materials_emissive_strength"] =
                json!({ "emissiveStrength": self.emission });
        }
        m
    }
}

/// A punctual light.
#[derive(Clone, Copy, Debug)]
pub enum LightDesc {
    /// Radiant intensity `intensity` (W/sr) at `position`.
    Point { position: Vec3, intensity: f32 },
    /// Irradiance `irradiance` (W/m²) travelling along the unit `direction`.
    Directional { direction: Vec3, irradiance: f32 },
}

/// Collects geometry, materials and lights, then writes and loads them as glTF.
#[derive(Clone, Debug, Default)]
pub struct SceneBuilder {
    materials: Vec<MaterialDesc>,
    /// Triangles (front face counter-clockwise) per material.
    triangles: Vec<Vec<[Vec3; 3]>>,
    lights: Vec<LightDesc>,
}

impl SceneBuilder {
    pub fn new() -> SceneBuilder {
        SceneBuilder::default()
    }

    /// Adds a material; returns its index for [`SceneBuilder::quad`] and friends.
    pub fn material(&mut self, m: MaterialDesc) -> usize {
        self.materials.push(m);
        self.triangles.push(Vec::new());
        self.materials.len() - 1
    }

    /// A planar quad with corners counter-clockwise seen from its front face.
    pub fn quad(&mut self, material: usize, c: [Vec3; 4]) -> &mut Self {
        self.triangles[material].extend([[c[0], c[1], c[2]], [c[0], c[2], c[3]]]);
        self
    }

    /// The horizontal square of side `size` centred at `center`, facing +y (or −y when
    /// `down`).
    pub fn square_y(&mut self, material: usize, center: Vec3, size: f32, down: bool) -> &mut Self {
        let h = size / 2.0;
        let mut c = [
            center + Vec3::new(-h, 0.0, -h),
            center + Vec3::new(-h, 0.0, h),
            center + Vec3::new(h, 0.0, h),
            center + Vec3::new(h, 0.0, -h),
        ];
        if down {
            c.reverse();
        }
        self.quad(material, c)
    }

    /// The six faces of the box `min`..`max`, facing out (or in, for a room).
    pub fn cuboid(&mut self, material: usize, min: Vec3, max: Vec3, inward: bool) -> &mut Self {
        for face in box_faces(min, max, inward) {
            self.quad(material, face);
        }
        self
    }

    pub fn light(&mut self, light: LightDesc) -> &mut Self {
        self.lights.push(light);
        self
    }

    /// The scene as a glTF 2.0 document with its buffer inlined as a data URI.
    pub fn to_gltf(&self) -> Value {
        let mut bytes: Vec<u8> = Vec::new();
        let (mut views, mut accessors, mut meshes, mut nodes) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (m, tris) in self.triangles.iter().enumerate() {
            if tris.is_empty() {
                continue;
            }
            let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
            let offset = bytes.len();
            for v in tris.iter().flatten() {
                lo = lo.min(*v);
                hi = hi.max(*v);
                for x in v.to_array() {
                    bytes.extend_from_slice(&x.to_le_bytes());
                }
            }
            views.push(
                json!({ "buffer": 0, "byteOffset": offset, "byteLength": bytes.len() - offset }),
            );
            accessors.push(json!({
                "bufferView": views.len() - 1,
                "componentType": 5126,
                "count": tris.len() * 3,
                "type": "VEC3",
                "min": lo.to_array(),
                "max": hi.to_array(),
            }));
            meshes.push(json!({ "primitives": [{
                "attributes": { "POSITION": accessors.len() - 1 },
                "material": m,
            }]}));
            nodes.push(json!({ "mesh": meshes.len() - 1 }));
        }
        let mut lights = Vec::new();
        for l in &self.lights {
            let (light, node) = match *l {
                LightDesc::Point {
                    position,
                    intensity,
                } => (
                    json!({ "type": "point", "color": [1.0, 1.0, 1.0], "intensity": intensity }),
                    json!({ "translation": position.to_array() }),
                ),
                LightDesc::Directional {
                    direction,
                    irradiance,
                } => {
                    // Directional lights shine down their node's −z.
                    let q = Quat::from_rotation_arc(-Vec3::Z, direction.normalize());
                    (
                        json!({ "type": "directional", "color": [1.0, 1.0, 1.0], "intensity": irradiance }),
                        json!({ "rotation": q.to_array() }),
                    )
                }
            };
            let mut node = node;
            node["extensions"] = json!({ "KHR_lights_punctual": { "light": lights.len() } });
            lights.push(light);
            nodes.push(node);
        }
        json!({
            "asset": { "version": "2.0", "generator": "kiln photon fixtures" },
            "extensionsUsed": [
                "KHR_lights_punctual",
                "KHR_materials_emissive_strength",
                "KHR_materials_transmission",
                "KHR_materials_ior",
            ],
            "extensions": { "KHR_lights_punctual": { "lights": lights } },
            "scene": 0,
            "scenes": [{ "nodes": (0..nodes.len()).collect::<Vec<_>>() }],
            "nodes": nodes,
            "meshes": meshes,
            "materials": self.materials.iter().map(|m| m.to_json()).collect::<Vec<_>>(),
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{
                "byteLength": bytes.len(),
                "uri": format!("data:application/octet-stream;base64,{}", base64(&bytes)),
            }],
        })
    }

    /// Writes the scene as `<name>.gltf` in a fresh temporary folder, loads it and removes
    /// the folder.
    pub fn load(&self, name: &str) -> Result<Scene> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "kiln-fixture-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let path = dir.join(format!("{name}.gltf"));
        std::fs::create_dir_all(&dir).map_err(|e| Error::output(&dir, e))?;
        std::fs::write(&path, self.to_gltf().to_string()).map_err(|e| Error::output(&path, e))?;
        let scene = crate::scene::load(&path);
        // Best effort: a leftover temporary folder is harmless.
        let _ = std::fs::remove_dir_all(&dir);
        scene
    }
}

/// The faces of the box `min`..`max` as quads, counter-clockwise seen from outside (inside
/// when `inward`).
fn box_faces(min: Vec3, max: Vec3, inward: bool) -> Vec<[Vec3; 4]> {
    let mut faces = Vec::with_capacity(6);
    for a in 0..3 {
        let (u, v) = ((a + 1) % 3, (a + 2) % 3);
        for positive in [false, true] {
            let corner = |i: usize, j: usize| {
                let mut p = min;
                p[a] = if positive { max[a] } else { min[a] };
                p[u] = if i == 0 { min[u] } else { max[u] };
                p[v] = if j == 0 { min[v] } else { max[v] };
                p
            };
            // Counter-clockwise about e_u × e_v = +e_a.
            let mut q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)];
            if positive == inward {
                q.reverse();
            }
            faces.push(q);
        }
    }
    faces
}

/// A Cornell-like box, 1 m on a side (0..1 on every axis, y up, open at z = 1): white floor,
/// ceiling and back wall (albedo 0.75), red left wall, green right wall, a 0.25 m square
/// light of radiance 10 W/(m²·sr) just under the ceiling, a short and a tall white block.
/// 36 triangles.
pub fn cornell_box() -> SceneBuilder {
    let mut b = SceneBuilder::new();
    let white = b.material(MaterialDesc::diffuse([0.75; 3]));
    let red = b.material(MaterialDesc::diffuse([0.63, 0.065, 0.05]));
    let green = b.material(MaterialDesc::diffuse([0.14, 0.45, 0.091]));
    let light = b.material(MaterialDesc::diffuse([0.78; 3]).emitting(10.0));
    let faces = box_faces(Vec3::ZERO, Vec3::ONE, true);
    // box_faces order: −x, +x, −y, +y, −z, +z.
    b.quad(red, faces[0]).quad(green, faces[1]);
    for f in [faces[2], faces[3], faces[4]] {
        b.quad(white, f);
    }
    b.square_y(light, Vec3::new(0.5, 0.999, 0.5), 0.25, true);
    b.cuboid(
        white,
        Vec3::new(0.15, 0.0, 0.5),
        Vec3::new(0.45, 0.3, 0.8),
        false,
    );
    b.cuboid(
        white,
        Vec3::new(0.55, 0.0, 0.2),
        Vec3::new(0.85, 0.6, 0.5),
        false,
    );
    b
}

/// Standard base64 (RFC 4648, with padding).
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), expected);
        }
    }

    #[test]
    fn box_faces_point_out() {
        let (min, max) = (Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0));
        let centre = (min + max) / 2.0;
        for inward in [false, true] {
            for q in box_faces(min, max, inward) {
                let n = (q[1] - q[0]).cross(q[2] - q[0]);
                let out = (q[0] - centre).dot(n) > 0.0;
                assert_eq!(out, !inward);
            }
        }
    }
}
