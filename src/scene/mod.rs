//! The scene as kiln's stages see it: glTF loaded ([`load`]) into world-space triangles with a
//! BVH, materials, lights and cameras.
//!
//! A glTF mesh primitive is stored once ([`Primitive`], in its own coordinates); every node that
//! draws it is an [`Instance`] with its transform. All instances' triangles are flattened into
//! one world-space list, [`Scene::triangles`], whose index is the *triangle id* used by the
//! BVH, the photon maps and the light-map texels. Triangle winding is normalised so that
//! `Triangle::normal()` is always the front face (glTF: counter-clockwise), also under mirrored
//! (negative-determinant) transforms.

mod direct;
mod load;
mod summary;
mod validate;

pub use direct::{DirectLight, DirectSampling};
pub use load::{load, load_bytes, srgb_to_linear, LoadStats};
pub use summary::{LightSummary, MaterialKinds, SceneSummary};

use crate::geometry::{Aabb, Bvh, Hit, Ray, SurfacePosition, Triangle};
use crate::light::{BoundingSphere, Light};
use crate::material::{Material, SurfaceMaterial, Texture};
use crate::math::Rgb;
use glam::{Mat3, Mat4, Vec2, Vec3};
use std::path::PathBuf;

/// One glTF mesh primitive (TRIANGLES), in the mesh's own coordinates.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// glTF mesh index and primitive index within it.
    pub mesh: usize,
    pub primitive: usize,
    /// "mesh name" or "mesh #i", with "/p" appended when the mesh has several primitives.
    pub name: String,
    pub material: u32,
    /// All source vertices (also unused ones), so vertex indices match the glTF accessors.
    pub positions: Vec<Vec3>,
    /// Source vertex normals; empty when the primitive had none (flat shading is used).
    pub normals: Vec<Vec3>,
    /// TEXCOORD_0; empty when absent.
    pub uv0: Vec<Vec2>,
    /// The kept triangles (degenerate and non-finite ones removed), in source winding.
    pub indices: Vec<[u32; 3]>,
}

/// A node drawing a primitive.
#[derive(Clone, Debug)]
pub struct Instance {
    /// glTF node index.
    pub node: usize,
    /// Index into [`Scene::primitives`].
    pub primitive: u32,
    /// Node-to-world transform.
    pub transform: Mat4,
    /// Inverse transpose of the transform's upper 3×3, for normals.
    pub normal_matrix: Mat3,
    /// The transform has a negative determinant, so the world winding is reversed.
    pub mirrored: bool,
    /// Id of this instance's first triangle in [`Scene::triangles`]; its triangles follow in
    /// the order of [`Primitive::indices`].
    pub first_triangle: u32,
}

impl Instance {
    /// Uniform world scale of the transform (cube root of |det|): metres per mesh unit.
    pub fn scale(&self) -> f32 {
        self.transform.determinant().abs().cbrt()
    }
}

/// A perspective camera from the glTF file (or one framing the scene).
#[derive(Clone, Debug)]
pub struct Camera {
    pub name: String,
    pub position: Vec3,
    /// Unit viewing direction (the node's −Z).
    pub forward: Vec3,
    /// Unit up vector (the node's +Y).
    pub up: Vec3,
    /// Vertical field of view in radians.
    pub yfov: f32,
    /// Width / height, when the file gives one.
    pub aspect: Option<f32>,
}

/// What a ray hit, shaded: position, normals, texture coordinate, material.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceHit {
    pub position: SurfacePosition,
    /// Unit geometric normal of the front face.
    pub geometric_normal: Vec3,
    /// Unit shading normal (interpolated vertex normal, on the geometric normal's side).
    pub shading_normal: Vec3,
    pub uv0: Vec2,
    pub triangle: u32,
    /// Barycentric weights of the world triangle's v1 and v2.
    pub b1: f32,
    pub b2: f32,
    pub material: u32,
    /// Distance along the ray.
    pub t: f32,
}

impl SurfaceHit {
    /// Whether `wo` (unit, away from the surface) leaves from the face the geometric normal
    /// points out of.
    pub fn on_normal_side(&self, wo: Vec3) -> bool {
        wo.dot(self.geometric_normal) > 0.0
    }

    /// The hit seen from the face `wo` leaves from: both normals turned to that side.
    pub fn facing(&self, wo: Vec3) -> SurfaceHit {
        if self.on_normal_side(wo) {
            return *self;
        }
        SurfaceHit {
            geometric_normal: -self.geometric_normal,
            shading_normal: -self.shading_normal,
            ..*self
        }
    }
}

/// A loaded scene.
pub struct Scene {
    /// File stem of the source, e.g. "cornell-box".
    pub name: String,
    pub source: PathBuf,
    pub primitives: Vec<Primitive>,
    pub instances: Vec<Instance>,
    /// World-space triangles, front face counter-clockwise; index = triangle id.
    pub triangles: Vec<Triangle>,
    /// Instance of each triangle.
    pub triangle_instance: Vec<u32>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub lights: Vec<Light>,
    /// Indices into `lights` of the area lights (the emissive triangles).
    pub area_lights: Vec<u32>,
    pub cameras: Vec<Camera>,
    pub bounds: Aabb,
    pub bvh: Bvh,
    /// Some material is an alpha-MASK cut-out, so visibility must test alpha.
    pub has_cutouts: bool,
    pub stats: LoadStats,
    /// Problems that did not stop loading, one line each.
    pub warnings: Vec<String>,
}

impl Scene {
    pub fn bounding_sphere(&self) -> BoundingSphere {
        BoundingSphere::around(&self.bounds)
    }

    /// Source vertex indices of triangle `id` in world winding order (matching
    /// `triangles[id]`), with its primitive.
    pub fn triangle_vertices(&self, id: u32) -> (&Primitive, [u32; 3]) {
        let inst = &self.instances[self.triangle_instance[id as usize] as usize];
        let prim = &self.primitives[inst.primitive as usize];
        let [a, b, c] = prim.indices[(id - inst.first_triangle) as usize];
        (prim, if inst.mirrored { [a, c, b] } else { [a, b, c] })
    }

    /// Material of triangle `id`.
    pub fn triangle_material(&self, id: u32) -> &Material {
        let inst = &self.instances[self.triangle_instance[id as usize] as usize];
        &self.materials[self.primitives[inst.primitive as usize].material as usize]
    }

    /// Shades a point on triangle `id` at barycentrics (b1, b2).
    pub fn surface_at(&self, id: u32, b1: f32, b2: f32, t: f32) -> SurfaceHit {
        let tri = &self.triangles[id as usize];
        let inst = &self.instances[self.triangle_instance[id as usize] as usize];
        let (prim, [i0, i1, i2]) = self.triangle_vertices(id);
        let b0 = 1.0 - b1 - b2;
        let ng = tri.normal();
        let ns = if prim.normals.is_empty() {
            ng
        } else {
            let n = prim.normals[i0 as usize] * b0
                + prim.normals[i1 as usize] * b1
                + prim.normals[i2 as usize] * b2;
            let n = (inst.normal_matrix * n).normalize_or_zero();
            if n == Vec3::ZERO {
                ng
            } else if n.dot(ng) < 0.0 {
                -n
            } else {
                n
            }
        };
        let uv0 = if prim.uv0.is_empty() {
            Vec2::ZERO
        } else {
            prim.uv0[i0 as usize] * b0 + prim.uv0[i1 as usize] * b1 + prim.uv0[i2 as usize] * b2
        };
        SurfaceHit {
            position: tri.surface_point(b1, b2),
            geometric_normal: ng,
            shading_normal: ns,
            uv0,
            triangle: id,
            b1,
            b2,
            material: prim.material,
            t,
        }
    }

    /// The material at a shaded point, textures applied.
    pub fn surface_material(&self, hit: &SurfaceHit) -> SurfaceMaterial {
        self.materials[hit.material as usize].at(&self.textures, hit.uv0)
    }

    /// The face of `hit` that `wo` (unit, away from the surface) leaves from, with both normals
    /// turned to it, where that is a front face of the hit's material
    /// ([`Material::is_front_face`]); `None` at the back of a single-sided material.
    pub fn front_side(&self, hit: &SurfaceHit, wo: Vec3) -> Option<SurfaceHit> {
        self.materials[hit.material as usize]
            .is_front_face(hit.on_normal_side(wo))
            .then(|| hit.facing(wo))
    }

    /// Emitted radiance (W/(m²·sr)) leaving `hit` towards direction `wo` (unit, away from the
    /// surface): front faces emit ([`Material::is_front_face`]).
    pub fn emitted_radiance(&self, hit: &SurfaceHit, wo: Vec3) -> Rgb {
        let m = &self.materials[hit.material as usize];
        if !m.is_emissive() || !m.is_front_face(hit.on_normal_side(wo)) {
            return Rgb::BLACK;
        }
        m.emission_at(&self.textures, hit.uv0)
    }

    /// A hit is ignored when it lands on a cut-out part of an alpha-MASK material.
    fn is_cut_out(&self, hit: &Hit) -> bool {
        if !self.has_cutouts {
            return false;
        }
        let m = self.triangle_material(hit.triangle);
        if !matches!(m.alpha_mode, crate::material::AlphaMode::Mask { .. }) {
            return false;
        }
        let s = self.surface_at(hit.triangle, hit.b1, hit.b2, hit.t);
        m.is_cut_out(&self.textures, s.uv0)
    }

    /// Closest surface along `ray` with 0 < t < t_max, passing through cut-outs.
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<SurfaceHit> {
        let mut ray = *ray;
        let mut travelled = 0.0;
        loop {
            let hit = self.bvh.closest_hit(&ray, t_max - travelled)?;
            if !self.is_cut_out(&hit) {
                let mut s = self.surface_at(hit.triangle, hit.b1, hit.b2, travelled + hit.t);
                s.t = travelled + hit.t;
                return Some(s);
            }
            let s = self.surface_at(hit.triangle, hit.b1, hit.b2, hit.t);
            let origin = s.position.spawn_origin(s.geometric_normal, ray.dir);
            travelled += (origin - ray.origin).dot(ray.dir);
            ray = Ray::new(origin, ray.dir);
        }
    }

    /// True when nothing opaque lies on `ray` within 0 < t < t_max.
    pub fn unoccluded(&self, ray: &Ray, t_max: f32) -> bool {
        if !self.has_cutouts {
            return !self.bvh.occluded(ray, t_max);
        }
        self.intersect(ray, t_max).is_none()
    }
}
