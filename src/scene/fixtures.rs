//! Scenes built in code, for the tests and benches of every stage: flat faces, convex
//! polygons, discs and boxes with glTF materials, punctual lights and cameras, and a Cornell
//! box.
//!
//! A [`SceneBuilder`] collects the pieces, writes them as one self-contained glTF 2.0 document
//! (its buffer inlined as a data URI, [`SceneBuilder::to_gltf`]) and loads that through
//! [`crate::scene::load`] ([`SceneBuilder::load`]). A fixture is therefore exactly what loading
//! a user's file gives (BVH, area lights, bounds, the trailing default material, warnings),
//! and the loader is exercised on every test scene.
//!
//! How the pieces become glTF:
//! - **geometry**: each call that adds geometry writes one glTF mesh (one indexed primitive)
//!   drawn by one node, in the order of the calls. A polygon of n corners is the triangle fan
//!   (0, k, k + 1), so scene triangle ids count polygon by polygon, fan by fan, in the order
//!   added. Front faces are counter-clockwise (glTF's convention). Positions are in metres.
//! - **materials** ([`MaterialDesc`]): metallic-roughness; a mirror is metallic 1, roughness 0;
//!   glass is `KHR_materials_transmission` 1 with `KHR_materials_ior`; emitted radiance is
//!   `emissiveFactor` × `KHR_materials_emissive_strength`, the factor scaled to at most 1 and
//!   the strength the largest component where that exceeds 1 (so grey and ≤ 1 radiances load
//!   back bit for bit); `doubleSided` as given.
//! - **lights** ([`LightDesc`]): `KHR_lights_punctual`, intensity × colour with the colour
//!   scaled to a largest component of 1: point and spot intensity in W/sr, directional
//!   irradiance in W/m². Spot and directional lights shine down their node's −Z.
//! - **cameras** ([`Camera`]): perspective, the node's −Z forward and +Y up (`up` is
//!   orthogonalised against `forward`).

use crate::error::{Error, Result};
use crate::math::{Frame, Rgb};
use crate::scene::{Camera, Scene};
use glam::{Mat3, Quat, Vec3};
use serde_json::{json, Value};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

/// A material as a fixture writes it: glTF metallic-roughness and the extensions kiln reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialDesc {
    /// Linear base colour: diffuse albedo, mirror reflectance or glass tint.
    pub base_color: Rgb,
    pub metallic: f32,
    pub roughness: f32,
    /// `KHR_materials_transmission` factor in [0, 1].
    pub transmission: f32,
    /// Index of refraction (`KHR_materials_ior`).
    pub ior: f32,
    /// Emitted radiance in W/(m²·sr), from the front face (both faces when double-sided).
    pub emission: Rgb,
    /// Both faces are front faces.
    pub double_sided: bool,
}

impl MaterialDesc {
    /// A single-sided Lambertian surface of albedo `albedo`.
    pub fn diffuse(albedo: Rgb) -> MaterialDesc {
        MaterialDesc {
            base_color: albedo,
            metallic: 0.0,
            roughness: 1.0,
            transmission: 0.0,
            ior: 1.5,
            emission: Rgb::BLACK,
            double_sided: false,
        }
    }

    /// A perfect mirror (polished metal) of reflectance `reflectance`.
    pub fn mirror(reflectance: Rgb) -> MaterialDesc {
        MaterialDesc {
            metallic: 1.0,
            roughness: 0.0,
            ..MaterialDesc::diffuse(reflectance)
        }
    }

    /// Clear smooth glass of index of refraction `ior`.
    pub fn glass(ior: f32) -> MaterialDesc {
        MaterialDesc {
            roughness: 0.0,
            transmission: 1.0,
            ior,
            ..MaterialDesc::diffuse(Rgb::WHITE)
        }
    }

    /// The same material emitting radiance `radiance` (W/(m²·sr)).
    pub fn emitting(self, radiance: Rgb) -> MaterialDesc {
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

    /// The glTF material object, and the extensions it uses.
    fn to_gltf(self) -> (Value, Vec<&'static str>) {
        let c = self.base_color;
        let mut m = json!({
            "pbrMetallicRoughness": {
                "baseColorFactor": [c.r, c.g, c.b, 1.0],
                "metallicFactor": self.metallic,
                "roughnessFactor": self.roughness,
            },
            "doubleSided": self.double_sided,
        });
        let mut extensions = serde_json::Map::new();
        if !self.emission.is_black() {
            let (factor, strength) = unit_colour(self.emission);
            m["emissiveFactor"] = json!(factor.to_array());
            if strength != 1.0 {
                extensions.insert(
                    "KHR_materials_emissive_strength".into(),
                    json!({ "emissiveStrength": strength }),
                );
            }
        }
        if self.transmission > 0.0 {
            extensions.insert(
                "KHR_materials_transmission".into(),
                json!({ "transmissionFactor": self.transmission }),
            );
        }
        if self.transmission > 0.0 || self.ior != 1.5 {
            extensions.insert("KHR_materials_ior".into(), json!({ "ior": self.ior }));
        }
        let used = ALL_EXTENSIONS
            .iter()
            .copied()
            .filter(|e| extensions.contains_key(*e))
            .collect();
        if !extensions.is_empty() {
            m["extensions"] = Value::Object(extensions);
        }
        (m, used)
    }
}

/// The glTF extensions a fixture may write.
const ALL_EXTENSIONS: [&str; 4] = [
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
];

/// `c` as a colour of largest component at most 1 and a strength ≥ 1 with
/// colour × strength = `c`: the strength is the largest component where that exceeds 1.
fn unit_colour(c: Rgb) -> (Rgb, f32) {
    let strength = c.max_component().max(1.0);
    (c / strength, strength)
}

/// A `KHR_lights_punctual` light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightDesc {
    /// Radiant intensity `intensity` (W/sr) in every direction from `position` (m).
    Point { position: Vec3, intensity: Rgb },
    /// Radiant intensity `intensity` (W/sr) along the unit `direction` from `position`,
    /// full inside `inner_cone_angle` and zero outside `outer_cone_angle` (radians from the
    /// axis, 0 ≤ inner < outer ≤ π/2).
    Spot {
        position: Vec3,
        direction: Vec3,
        intensity: Rgb,
        inner_cone_angle: f32,
        outer_cone_angle: f32,
    },
    /// Irradiance `irradiance` (W/m², on a surface facing the light) travelling along the unit
    /// `direction`.
    Directional { direction: Vec3, irradiance: Rgb },
}

impl LightDesc {
    /// The glTF light object and the node that places it (without its extension link).
    fn to_gltf(self) -> (Value, Value) {
        // Lights shine down their node's −Z.
        let aim = |d: Vec3| Quat::from_rotation_arc(-Vec3::Z, d.normalize()).to_array();
        let light = |kind: &str, c: Rgb| {
            let (colour, intensity) = unit_colour(c);
            json!({ "type": kind, "color": colour.to_array(), "intensity": intensity })
        };
        match self {
            LightDesc::Point {
                position,
                intensity,
            } => (
                light("point", intensity),
                json!({ "translation": position.to_array() }),
            ),
            LightDesc::Spot {
                position,
                direction,
                intensity,
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let mut l = light("spot", intensity);
                l["spot"] = json!({
                    "innerConeAngle": inner_cone_angle,
                    "outerConeAngle": outer_cone_angle,
                });
                (
                    l,
                    json!({ "translation": position.to_array(), "rotation": aim(direction) }),
                )
            }
            LightDesc::Directional {
                direction,
                irradiance,
            } => (
                light("directional", irradiance),
                json!({ "rotation": aim(direction) }),
            ),
        }
    }
}

/// A flat four-cornered face: `origin`, `origin + u`, `origin + u + v`, `origin + v` (m). Its
/// front face is on the side of u × v.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parallelogram {
    pub origin: Vec3,
    pub u: Vec3,
    pub v: Vec3,
}

impl Parallelogram {
    pub fn new(origin: Vec3, u: Vec3, v: Vec3) -> Parallelogram {
        Parallelogram { origin, u, v }
    }

    /// The horizontal square of side `side` (m) centred at `center`, facing +Y.
    pub fn square_facing_up(center: Vec3, side: f32) -> Parallelogram {
        let h = side / 2.0;
        Parallelogram::new(
            center + Vec3::new(-h, 0.0, -h),
            Vec3::new(0.0, 0.0, side),
            Vec3::new(side, 0.0, 0.0),
        )
    }

    /// The same face seen from the other side (`u` and `v` swapped).
    pub fn flipped(self) -> Parallelogram {
        Parallelogram {
            origin: self.origin,
            u: self.v,
            v: self.u,
        }
    }

    /// The corners, counter-clockwise seen from the front face.
    pub fn corners(self) -> [Vec3; 4] {
        let o = self.origin;
        [o, o + self.u, o + self.u + self.v, o + self.v]
    }
}

/// Which way the faces of a closed shape look.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Facing {
    /// Front faces outside (a solid block).
    Outward,
    /// Front faces inside (a room).
    Inward,
}

/// A box: the axis-aligned `min`..`max` (m), turned by `yaw` radians about +Y through its
/// centre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    pub min: Vec3,
    pub max: Vec3,
    pub yaw: f32,
}

impl Cuboid {
    /// The axis-aligned box `min`..`max`.
    pub fn new(min: Vec3, max: Vec3) -> Cuboid {
        Cuboid { min, max, yaw: 0.0 }
    }

    /// The axis-aligned box with centre `center` and half-extents `half`.
    pub fn centered(center: Vec3, half: Vec3) -> Cuboid {
        Cuboid::new(center - half, center + half)
    }

    /// The same box turned by `yaw` radians about +Y through its centre.
    pub fn turned(self, yaw: f32) -> Cuboid {
        Cuboid { yaw, ..self }
    }

    /// The six faces as corner quads (counter-clockwise seen from their front), in the order
    /// −X, +X, −Y, +Y, −Z, +Z of the box before its turn. Neighbouring faces share their
    /// corners bit for bit, so the box is watertight.
    pub fn faces(&self, facing: Facing) -> [[Vec3; 4]; 6] {
        let centre = (self.min + self.max) / 2.0;
        let turn = Mat3::from_rotation_y(self.yaw);
        let place = |p: Vec3| {
            if self.yaw == 0.0 {
                p
            } else {
                centre + turn * (p - centre)
            }
        };
        std::array::from_fn(|i| {
            let (a, positive) = (i / 2, i % 2 == 1);
            // Axes b, c follow a cyclically, so e_b × e_c = +e_a.
            let (b, c) = ((a + 1) % 3, (a + 2) % 3);
            let corner = |hi_b: bool, hi_c: bool| {
                let mut p = if positive { self.max } else { self.min };
                p[b] = if hi_b { self.max[b] } else { self.min[b] };
                p[c] = if hi_c { self.max[c] } else { self.min[c] };
                place(p)
            };
            // Counter-clockwise about +e_a: the front of the +a face looks out.
            let mut q = [
                corner(false, false),
                corner(true, false),
                corner(true, true),
                corner(false, true),
            ];
            if positive == (facing == Facing::Inward) {
                q.reverse();
            }
            q
        })
    }
}

/// One glTF mesh: convex polygons of one material.
#[derive(Clone, Debug)]
struct Shape {
    material: usize,
    /// Corners counter-clockwise seen from the front face.
    polygons: Vec<Vec<Vec3>>,
}

/// Collects materials, geometry, punctual lights and cameras, then writes them as glTF and
/// loads that (module docs).
#[derive(Clone, Debug, Default)]
pub struct SceneBuilder {
    materials: Vec<MaterialDesc>,
    shapes: Vec<Shape>,
    lights: Vec<LightDesc>,
    cameras: Vec<Camera>,
}

impl SceneBuilder {
    /// An empty scene.
    pub fn new() -> SceneBuilder {
        SceneBuilder::default()
    }

    /// Adds a material; returns its index, which is also its index in the loaded
    /// [`Scene::materials`].
    pub fn material(&mut self, m: MaterialDesc) -> usize {
        self.materials.push(m);
        self.materials.len() - 1
    }

    /// Adds the convex polygons `polygons` (corners counter-clockwise seen from the front) of
    /// material `material` as one mesh.
    ///
    /// # Panics
    /// When a polygon has fewer than three corners or the material does not exist.
    pub fn polygons<P: AsRef<[Vec3]>>(
        &mut self,
        polygons: impl IntoIterator<Item = P>,
        material: usize,
    ) -> &mut SceneBuilder {
        assert!(material < self.materials.len(), "no material {material}");
        let polygons: Vec<Vec<Vec3>> = polygons.into_iter().map(|p| p.as_ref().to_vec()).collect();
        assert!(
            polygons.iter().all(|p| p.len() >= 3),
            "a polygon needs three corners"
        );
        self.shapes.push(Shape { material, polygons });
        self
    }

    /// Adds one convex polygon (corners counter-clockwise seen from the front).
    ///
    /// # Panics
    /// With fewer than three corners, or when the material does not exist.
    pub fn polygon(&mut self, corners: &[Vec3], material: usize) -> &mut SceneBuilder {
        self.polygons([corners], material)
    }

    /// Adds a parallelogram (two triangles: `origin, +u, +u+v` and `origin, +u+v, +v`).
    pub fn parallelogram(&mut self, face: Parallelogram, material: usize) -> &mut SceneBuilder {
        self.polygon(&face.corners(), material)
    }

    /// Adds a disc of radius `radius` (m) around `centre`, its front face towards `normal`,
    /// as a regular polygon of `segments` corners (`segments` − 2 triangles).
    pub fn disc(
        &mut self,
        centre: Vec3,
        normal: Vec3,
        radius: f32,
        segments: usize,
        material: usize,
    ) -> &mut SceneBuilder {
        let frame = Frame::from_normal(normal.normalize());
        let corners: Vec<Vec3> = (0..segments)
            .map(|k| {
                let a = std::f32::consts::TAU * k as f32 / segments as f32;
                centre + frame.to_world(Vec3::new(a.cos(), a.sin(), 0.0)) * radius
            })
            .collect();
        self.polygon(&corners, material)
    }

    /// Adds the six faces of `cuboid` (12 triangles, [`Cuboid::faces`] order) as one mesh.
    pub fn cuboid(&mut self, cuboid: &Cuboid, facing: Facing, material: usize) -> &mut Self {
        self.polygons(cuboid.faces(facing), material)
    }

    /// Adds a punctual light.
    pub fn light(&mut self, light: LightDesc) -> &mut SceneBuilder {
        self.lights.push(light);
        self
    }

    /// Adds a perspective camera.
    pub fn camera(&mut self, camera: Camera) -> &mut SceneBuilder {
        self.cameras.push(camera);
        self
    }

    /// The scene as a glTF 2.0 document with its buffer inlined as a data URI.
    pub fn to_gltf(&self) -> Value {
        let mut bytes: Vec<u8> = Vec::new();
        let (mut views, mut accessors, mut meshes, mut nodes) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut view = |bytes: &mut Vec<u8>, data: &[u8]| {
            views.push(json!({
                "buffer": 0, "byteOffset": bytes.len(), "byteLength": data.len(),
            }));
            bytes.extend_from_slice(data);
            views.len() - 1
        };
        for shape in &self.shapes {
            let (mut positions, mut indices) = (Vec::new(), Vec::new());
            let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
            let mut first = 0u32;
            for polygon in &shape.polygons {
                for &p in polygon {
                    lo = lo.min(p);
                    hi = hi.max(p);
                    positions.extend(p.to_array().iter().flat_map(|x| x.to_le_bytes()));
                }
                for k in 1..polygon.len() as u32 - 1 {
                    indices.extend([first, first + k, first + k + 1].map(u32::to_le_bytes));
                }
                first += polygon.len() as u32;
            }
            let position_view = view(&mut bytes, &positions);
            let index_view = view(&mut bytes, &indices.concat());
            accessors.push(json!({
                "bufferView": position_view, "componentType": 5126, "count": first,
                "type": "VEC3", "min": lo.to_array(), "max": hi.to_array(),
            }));
            accessors.push(json!({
                "bufferView": index_view, "componentType": 5125, "count": indices.len(),
                "type": "SCALAR",
            }));
            meshes.push(json!({ "primitives": [{
                "attributes": { "POSITION": accessors.len() - 2 },
                "indices": accessors.len() - 1,
                "material": shape.material,
            }]}));
            nodes.push(json!({ "mesh": meshes.len() - 1 }));
        }
        let mut lights = Vec::new();
        for l in &self.lights {
            let (light, mut node) = l.to_gltf();
            node["extensions"] = json!({ "KHR_lights_punctual": { "light": lights.len() } });
            lights.push(light);
            nodes.push(node);
        }
        let mut cameras = Vec::new();
        for c in &self.cameras {
            let forward = c.forward.normalize();
            let right = forward.cross(c.up).normalize();
            let up = right.cross(forward);
            let rotation = Quat::from_mat3(&Mat3::from_cols(right, up, -forward));
            let mut perspective = json!({ "yfov": c.yfov, "znear": 1e-3 });
            if let Some(aspect) = c.aspect {
                perspective["aspectRatio"] = json!(aspect);
            }
            nodes.push(json!({
                "camera": cameras.len(),
                "translation": c.position.to_array(),
                "rotation": rotation.to_array(),
            }));
            cameras.push(json!({
                "name": c.name, "type": "perspective", "perspective": perspective,
            }));
        }
        let (materials, used): (Vec<Value>, Vec<Vec<&str>>) =
            self.materials.iter().map(|m| m.to_gltf()).unzip();
        let used: Vec<&str> = ALL_EXTENSIONS
            .iter()
            .copied()
            .filter(|e| {
                (*e == "KHR_lights_punctual" && !lights.is_empty())
                    || used.iter().any(|u| u.contains(e))
            })
            .collect();
        let mut doc = json!({
            "asset": { "version": "2.0", "generator": "kiln scene fixtures" },
            "scene": 0,
            "scenes": [{ "nodes": (0..nodes.len()).collect::<Vec<_>>() }],
            "nodes": nodes,
            "meshes": meshes,
            "materials": materials,
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [{
                "byteLength": bytes.len(),
                "uri": format!("data:application/octet-stream;base64,{}", base64::encode(&bytes)),
            }],
        });
        if !used.is_empty() {
            doc["extensionsUsed"] = json!(used);
        }
        if !lights.is_empty() {
            doc["extensions"] = json!({ "KHR_lights_punctual": { "lights": lights } });
        }
        if !cameras.is_empty() {
            doc["cameras"] = json!(cameras);
        }
        doc
    }

    /// Writes the scene as the self-contained glTF file `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        std::fs::write(path, self.to_gltf().to_string()).map_err(|e| Error::io(path, e))
    }

    /// Writes the scene as `<name>.gltf` in a fresh temporary folder, loads it (its
    /// [`Scene::name`] is `name`) and removes the folder.
    pub fn load(&self, name: &str) -> Result<Scene> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "kiln-fixture-{}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let path = dir.join(format!("{name}.gltf"));
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        self.write(&path)?;
        let scene = crate::scene::load(&path);
        // Best effort: a leftover temporary folder is harmless.
        let _ = std::fs::remove_dir_all(&dir);
        scene
    }
}

/// A Cornell box of side `size` (m), after the measured one (0.55 m): the room [0, size]³, y
/// up, open towards +Z, with a white floor, ceiling and back wall (albedo 0.73), a red left
/// (x = 0) and a green right wall, a light of 0.236 × 0.191 `size` and radiance
/// `light_radiance` (W/(m²·sr)) facing down just under the ceiling, a short and a tall white
/// block (no bottom faces), and the camera "front" looking in through the open side, which
/// fills its square view. Materials 0–3: white, red, green, light. 32 triangles: walls, light,
/// short block, tall block.
pub fn cornell_box(size: f32, light_radiance: Rgb) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    let white = b.material(MaterialDesc::diffuse(Rgb::splat(0.73)));
    let red = b.material(MaterialDesc::diffuse(Rgb::new(0.63, 0.065, 0.05)));
    let green = b.material(MaterialDesc::diffuse(Rgb::new(0.14, 0.45, 0.091)));
    let light = b.material(MaterialDesc::diffuse(Rgb::splat(0.78)).emitting(light_radiance));
    // Lengths of the measured box, scaled.
    let k = size / 0.55;
    let [left, right, floor, ceiling, back, _open] =
        Cuboid::new(Vec3::ZERO, Vec3::splat(size)).faces(Facing::Inward);
    b.polygons([floor, ceiling, back], white);
    b.polygon(&left, red).polygon(&right, green);
    let (lx, lz) = (0.13 * k, 0.105 * k);
    let c = Vec3::new(size / 2.0, size - 1e-3 * k, size / 2.0);
    b.parallelogram(
        Parallelogram::new(
            c - Vec3::new(lx / 2.0, 0.0, lz / 2.0),
            Vec3::X * lx,
            Vec3::Z * lz,
        ),
        light,
    );
    for (lo, extent) in [
        (Vec3::new(0.09, 0.0, 0.25), Vec3::new(0.165, 0.165, 0.165)),
        (Vec3::new(0.30, 0.0, 0.08), Vec3::new(0.165, 0.33, 0.165)),
    ] {
        let [nx, px, _bottom, top, nz, pz] =
            Cuboid::new(lo * k, (lo + extent) * k).faces(Facing::Outward);
        b.polygons([nx, px, top, nz, pz], white);
    }
    // 1.45 sizes in front of the opening, which then spans the field of view.
    b.camera(Camera {
        name: "front".into(),
        position: Vec3::new(0.5, 0.5, 2.45) * size,
        forward: -Vec3::Z,
        up: Vec3::Y,
        yfov: 2.0 * (1.0f32 / 2.9).atan(),
        aspect: Some(1.0),
    });
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::light::Light;

    #[test]
    fn cuboid_faces_look_the_way_they_are_told() {
        let boxes = [
            Cuboid::new(Vec3::ZERO, Vec3::new(1.0, 2.0, 3.0)),
            Cuboid::centered(Vec3::new(1.0, 2.0, 3.0), Vec3::new(1.0, 0.5, 2.0)).turned(0.3),
        ];
        for c in boxes {
            let centre = (c.min + c.max) / 2.0;
            for facing in [Facing::Outward, Facing::Inward] {
                for q in c.faces(facing) {
                    let n = (q[1] - q[0]).cross(q[2] - q[0]);
                    // Planar, and its other triangle faces the same way.
                    assert!((q[3] - q[0]).dot(n).abs() < 1e-5);
                    assert!((q[2] - q[0]).cross(q[3] - q[0]).dot(n) > 0.0);
                    let out = (q[0] - centre).dot(n) > 0.0;
                    assert_eq!(out, facing == Facing::Outward);
                }
            }
        }
    }

    #[test]
    fn flipping_a_parallelogram_turns_its_normal() {
        let p = Parallelogram::square_facing_up(Vec3::new(1.0, 2.0, 3.0), 2.0);
        let normal = |p: Parallelogram| p.u.cross(p.v).normalize();
        assert_eq!(normal(p), Vec3::Y);
        assert_eq!(normal(p.flipped()), -Vec3::Y);
        assert_eq!(p.corners()[0], Vec3::new(0.0, 2.0, 2.0));
    }

    #[test]
    fn materials_lights_and_cameras_load_as_described() {
        let mut b = SceneBuilder::new();
        let descs = [
            MaterialDesc::diffuse(Rgb::new(0.5, 0.25, 0.125)),
            MaterialDesc::mirror(Rgb::splat(0.9)),
            MaterialDesc::glass(1.33),
            MaterialDesc::diffuse(Rgb::splat(0.7))
                .emitting(Rgb::new(1.5, 2.0, 0.25))
                .two_sided(),
            MaterialDesc::diffuse(Rgb::BLACK).emitting(Rgb::splat(0.5)),
        ];
        for (i, &m) in descs.iter().enumerate() {
            let id = b.material(m);
            let x = i as f32;
            b.parallelogram(Parallelogram::new(Vec3::X * x, Vec3::X, Vec3::Y), id);
        }
        let spot_dir = Vec3::new(0.0, -1.0, 0.5).normalize();
        b.light(LightDesc::Point {
            position: Vec3::new(1.0, 2.0, 3.0),
            intensity: Rgb::new(3.0, 2.0, 1.0),
        })
        .light(LightDesc::Spot {
            position: Vec3::Y,
            direction: spot_dir,
            intensity: Rgb::splat(4.0),
            inner_cone_angle: 0.2,
            outer_cone_angle: 0.5,
        })
        .light(LightDesc::Directional {
            direction: -Vec3::Y,
            irradiance: Rgb::splat(0.5),
        });
        let forward = Vec3::new(-0.3, -1.5, -2.0).normalize();
        b.camera(Camera {
            name: "test".into(),
            position: Vec3::new(0.3, 1.5, 2.0),
            forward,
            up: Vec3::Y,
            yfov: 0.7,
            aspect: None,
        });
        let scene = b.load("described").unwrap();
        assert_eq!(scene.name, "described");
        assert_eq!(scene.triangles.len(), 2 * descs.len());
        // The loader's default material follows the fixture's.
        assert_eq!(scene.materials.len(), descs.len() + 1);
        for (m, d) in scene.materials.iter().zip(&descs) {
            let c = d.base_color;
            assert_eq!(m.base_color, [c.r, c.g, c.b, 1.0]);
            assert_eq!(
                (m.metallic, m.roughness, m.transmission, m.ior),
                (d.metallic, d.roughness, d.transmission, d.ior)
            );
            assert_eq!(m.emission, d.emission);
            assert_eq!(m.double_sided, d.double_sided);
        }
        // Punctual lights first, in the order added, then the emissive triangles.
        let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-6;
        assert_eq!(scene.lights.len(), 3 + 4);
        let point = match scene.lights[0] {
            Light::Point {
                position,
                intensity,
            } => (position, intensity),
            ref l => panic!("{l:?}"),
        };
        assert_eq!(point, (Vec3::new(1.0, 2.0, 3.0), Rgb::new(3.0, 2.0, 1.0)));
        let Light::Spot {
            position,
            direction,
            intensity,
            cos_inner,
            cos_outer,
        } = scene.lights[1]
        else {
            panic!("{:?}", scene.lights[1]);
        };
        assert_eq!((position, intensity), (Vec3::Y, Rgb::splat(4.0)));
        assert!(close(direction, spot_dir), "{direction}");
        assert_eq!((cos_inner, cos_outer), (0.2f32.cos(), 0.5f32.cos()));
        let Light::Directional {
            direction,
            irradiance,
        } = scene.lights[2]
        else {
            panic!("{:?}", scene.lights[2]);
        };
        assert!(close(direction, -Vec3::Y), "{direction}");
        assert_eq!(irradiance, Rgb::splat(0.5));
        let sides: Vec<(u32, bool)> = scene.lights[3..]
            .iter()
            .map(|l| match l {
                Light::Area(a) => (a.triangle_id, a.two_sided),
                _ => panic!("{l:?}"),
            })
            .collect();
        assert_eq!(sides, [(6, true), (7, true), (8, false), (9, false)]);
        let cam = &scene.cameras[0];
        assert_eq!(
            (cam.name.as_str(), cam.yfov, cam.aspect),
            ("test", 0.7, None)
        );
        assert!(close(cam.position, Vec3::new(0.3, 1.5, 2.0)));
        assert!(close(cam.forward, forward), "{}", cam.forward);
        assert!(cam.up.dot(forward).abs() < 1e-6 && cam.up.y > 0.0);
    }

    #[test]
    fn polygons_are_fans_in_the_order_added() {
        let mut b = SceneBuilder::new();
        let m = b.material(MaterialDesc::diffuse(Rgb::splat(0.5)));
        b.parallelogram(Parallelogram::new(Vec3::ZERO, Vec3::X, Vec3::Y), m)
            .disc(Vec3::Z, -Vec3::Z, 0.5, 16, m);
        let scene = b.load("fans").unwrap();
        assert_eq!(scene.triangles.len(), 2 + 14);
        assert_eq!(scene.triangles[1].v2, Vec3::Y);
        for t in &scene.triangles[2..] {
            assert!(t.normal().dot(-Vec3::Z) > 0.999);
        }
    }

    #[test]
    fn the_cornell_box_has_its_walls_light_and_camera() {
        let scene = cornell_box(0.55, Rgb::splat(10.0)).load("cornell").unwrap();
        assert_eq!(scene.triangles.len(), 32);
        let area = scene
            .lights
            .iter()
            .filter(|l| matches!(l, Light::Area(a) if a.normal.dot(-Vec3::Y) > 0.999))
            .count();
        assert_eq!((area, scene.lights.len()), (2, 2));
        assert!((scene.bounds.max - Vec3::splat(0.55)).abs().max_element() < 1e-6);
        assert_eq!(scene.bounds.min, Vec3::ZERO);
        assert_eq!(scene.cameras.len(), 1);
    }
}
