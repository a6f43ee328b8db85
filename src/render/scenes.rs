//! Scenes built in code, for tests and benches: analytic set-ups (an emitter seen head-on, a
//! point light over a plane, a furnace box) and a Cornell box, made of parallelograms.
//!
//! [`SceneBuilder`] fills the same [`Scene`] that glTF loading produces: one primitive and
//! instance per parallelogram, emissive triangles as area lights, the BVH and the bounds.

use crate::geometry::{Bvh, Triangle};
use crate::light::{AreaLight, Light};
use crate::material::{AlphaMode, Material};
use crate::math::Rgb;
use crate::scene::{Aabb, Camera, Instance, LoadStats, Primitive, Scene};
use glam::{Mat3, Mat4, Vec2, Vec3};
use std::path::PathBuf;

/// A flat four-cornered face: `origin`, `origin + u`, `origin + u + v`, `origin + v`. Its front
/// face is on the side of u × v.
#[derive(Clone, Copy, Debug)]
pub struct Parallelogram {
    pub origin: Vec3,
    pub u: Vec3,
    pub v: Vec3,
}

impl Parallelogram {
    pub fn new(origin: Vec3, u: Vec3, v: Vec3) -> Parallelogram {
        Parallelogram { origin, u, v }
    }

    /// The same face seen from the other side.
    pub fn flipped(self) -> Parallelogram {
        Parallelogram {
            origin: self.origin,
            u: self.v,
            v: self.u,
        }
    }
}

/// The six faces of a box with centre `center` and half-extents `half`, turned by `yaw`
/// radians about +Y, in the order −X, +X, −Y, +Y, −Z, +Z (before the turn). Front faces point
/// outwards, or inwards with `inward` (a room).
pub fn cuboid(center: Vec3, half: Vec3, yaw: f32, inward: bool) -> [Parallelogram; 6] {
    let turn = Mat3::from_rotation_y(yaw);
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    std::array::from_fn(|i| {
        let (a, outwards) = (i / 2, i % 2 == 1);
        // e_b × e_c = e_a for the cyclic successors b, c of a.
        let (eb, ec) = (axes[(a + 1) % 3], axes[(a + 2) % 3]);
        let (hb, hc) = (half[(a + 1) % 3], half[(a + 2) % 3]);
        let sign = if outwards { 1.0 } else { -1.0 };
        let origin = axes[a] * (sign * half[a]) - eb * hb - ec * hc;
        let face = Parallelogram::new(
            turn * origin + center,
            turn * eb * 2.0 * hb,
            turn * ec * 2.0 * hc,
        );
        if outwards != inward {
            face
        } else {
            face.flipped()
        }
    })
}

/// A Lambertian material of reflectance `albedo`.
pub fn diffuse(name: &str, albedo: Rgb) -> Material {
    Material {
        name: name.into(),
        base_color: [albedo.r, albedo.g, albedo.b, 1.0],
        metallic: 0.0,
        roughness: 1.0,
        ..Material::default()
    }
}

/// A perfect mirror of reflectance `reflectance`.
pub fn mirror(name: &str, reflectance: Rgb) -> Material {
    Material {
        roughness: 0.0,
        metallic: 1.0,
        ..diffuse(name, reflectance)
    }
}

/// Clear glass of index `ior`.
pub fn glass(name: &str, ior: f32) -> Material {
    Material {
        transmission: 1.0,
        ior,
        ..diffuse(name, Rgb::WHITE)
    }
}

/// An emitter of radiance `radiance` (W/(m²·sr)) from its front face, with diffuse albedo
/// `albedo`.
pub fn emitter(name: &str, radiance: Rgb, albedo: Rgb) -> Material {
    Material {
        emission: radiance,
        ..diffuse(name, albedo)
    }
}

/// Collects faces, materials, lights and cameras into a [`Scene`].
pub struct SceneBuilder {
    name: String,
    materials: Vec<Material>,
    faces: Vec<(Parallelogram, u32)>,
    lights: Vec<Light>,
    cameras: Vec<Camera>,
}

impl SceneBuilder {
    /// An empty scene called `name`.
    pub fn new(name: &str) -> SceneBuilder {
        SceneBuilder {
            name: name.into(),
            materials: Vec::new(),
            faces: Vec::new(),
            lights: Vec::new(),
            cameras: Vec::new(),
        }
    }

    /// Adds a material; returns its index.
    pub fn material(&mut self, m: Material) -> u32 {
        self.materials.push(m);
        self.materials.len() as u32 - 1
    }

    /// Adds a face (two triangles) of material `material`.
    ///
    /// # Panics
    /// In debug builds, when the face has no area or the material does not exist.
    pub fn face(&mut self, face: Parallelogram, material: u32) -> &mut SceneBuilder {
        debug_assert!(face.u.cross(face.v).length() > 0.0, "degenerate face");
        debug_assert!(
            (material as usize) < self.materials.len(),
            "no such material"
        );
        self.faces.push((face, material));
        self
    }

    /// Adds a punctual or directional light.
    pub fn light(&mut self, light: Light) -> &mut SceneBuilder {
        self.lights.push(light);
        self
    }

    /// Adds a camera.
    pub fn camera(&mut self, camera: Camera) -> &mut SceneBuilder {
        self.cameras.push(camera);
        self
    }

    /// The scene, with its BVH built and its emissive triangles as area lights.
    pub fn build(self) -> Scene {
        let (mut primitives, mut instances, mut triangles) = (vec![], vec![], vec![]);
        let mut triangle_instance = vec![];
        let mut lights = self.lights;
        let mut bounds = Aabb::EMPTY;
        for (i, (f, material)) in self.faces.iter().enumerate() {
            let positions = vec![
                f.origin,
                f.origin + f.u,
                f.origin + f.u + f.v,
                f.origin + f.v,
            ];
            positions.iter().for_each(|&p| bounds.grow(p));
            let indices = vec![[0, 1, 2], [0, 2, 3]];
            let m = &self.materials[*material as usize];
            for &[a, b, c] in &indices {
                let tri = Triangle {
                    v0: positions[a as usize],
                    v1: positions[b as usize],
                    v2: positions[c as usize],
                };
                if m.is_emissive() {
                    lights.push(Light::Area(AreaLight {
                        triangle_id: triangles.len() as u32,
                        triangle: tri,
                        normal: tri.normal(),
                        area: tri.area(),
                        uv0: [Vec2::ZERO; 3],
                        radiance: m.emission,
                        texture: None,
                        mean_texture: Rgb::WHITE,
                        two_sided: m.double_sided,
                    }));
                }
                triangles.push(tri);
                triangle_instance.push(i as u32);
            }
            instances.push(Instance {
                node: i,
                primitive: i as u32,
                transform: Mat4::IDENTITY,
                normal_matrix: Mat3::IDENTITY,
                mirrored: false,
                first_triangle: 2 * i as u32,
            });
            primitives.push(Primitive {
                mesh: i,
                primitive: 0,
                name: format!("face {i}"),
                material: *material,
                positions,
                normals: vec![],
                uv0: vec![],
                indices,
            });
        }
        let has_cutouts = self
            .materials
            .iter()
            .any(|m| matches!(m.alpha_mode, AlphaMode::Mask { .. }));
        Scene {
            source: PathBuf::from(format!("{}.builtin", self.name)),
            name: self.name,
            primitives,
            instances,
            bvh: Bvh::build(&triangles),
            triangles,
            triangle_instance,
            materials: self.materials,
            textures: vec![],
            area_lights: Scene::build_area_sampler(&lights, bounds.bounding_sphere()),
            lights,
            cameras: self.cameras,
            bounds,
            has_cutouts,
            stats: LoadStats::default(),
            warnings: vec![],
        }
    }
}

/// A Cornell box, 2 m on a side (x in ±1, y in 0..2, z in ±1, open towards +Z): white floor,
/// ceiling and back wall, red left and green right wall, a square light under the ceiling, a
/// short and a tall block, and a camera looking in through the open side. 32 triangles.
pub fn cornell_box() -> Scene {
    let mut b = SceneBuilder::new("cornell-box");
    let white = b.material(diffuse("white", Rgb::new(0.725, 0.71, 0.68)));
    let red = b.material(diffuse("red", Rgb::new(0.63, 0.065, 0.05)));
    let green = b.material(diffuse("green", Rgb::new(0.14, 0.45, 0.091)));
    let light = b.material(emitter(
        "light",
        Rgb::new(17.0, 12.0, 4.0),
        Rgb::splat(0.78),
    ));
    let [left, right, floor, ceiling, back, _open] =
        cuboid(Vec3::new(0.0, 1.0, 0.0), Vec3::ONE, 0.0, true);
    b.face(left, red).face(right, green);
    b.face(floor, white).face(ceiling, white).face(back, white);
    // The light faces down, just under the ceiling.
    b.face(
        Parallelogram::new(
            Vec3::new(-0.25, 1.98, -0.25),
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 0.5),
        ),
        light,
    );
    let blocks = [
        (Vec3::new(0.33, 0.3, 0.3), Vec3::new(0.3, 0.3, 0.3), -0.29),
        (Vec3::new(-0.33, 0.6, -0.3), Vec3::new(0.3, 0.6, 0.3), 0.3),
    ];
    for (center, half, yaw) in blocks {
        let [nx, px, _bottom, top, nz, pz] = cuboid(center, half, yaw, false);
        for face in [nx, px, top, nz, pz] {
            b.face(face, white);
        }
    }
    b.camera(Camera {
        name: "front".into(),
        position: Vec3::new(0.0, 1.0, 3.9),
        forward: -Vec3::Z,
        up: Vec3::Y,
        yfov: 2.0 * (1.0f32 / 2.9).atan(),
        aspect: Some(1.0),
    });
    b.build()
}
