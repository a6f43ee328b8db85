//! glTF 2.0 loading (.gltf with external or data-URI buffers, and .glb).
//!
//! Everything that can be wrong with an input file becomes an [`Error::Input`] naming the
//! file and the node, mesh or accessor; problems that leave the scene usable (skipped
//! primitives, degenerate triangles, no lights) become warnings in [`Scene::warnings`].

use super::{Aabb, Camera, Instance, Primitive, Scene};
use crate::error::{Error, Result};
use crate::geometry::{Bvh, Triangle};
use crate::light::{AreaLight, Light};
use crate::material::{AlphaMode, Material, Texture};
use crate::math::{sampling, Rgb};
use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::khr_lights_punctual::Kind;
use std::collections::HashMap;
use std::path::Path;

/// The glTF extensions kiln reads; a file requiring any other cannot be loaded faithfully.
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
];

/// Counts of what loading skipped.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct LoadStats {
    /// Zero-area triangles removed.
    pub degenerate_triangles: usize,
    /// Triangles with a NaN or infinite vertex removed.
    pub non_finite_triangles: usize,
    /// Primitives whose mode is not TRIANGLES.
    pub skipped_primitives: usize,
}

/// Loads the glTF scene at `path` and builds its BVH.
pub fn load(path: &Path) -> Result<Scene> {
    let bad = |m: String| Error::input(path, m);
    let bytes = std::fs::read(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let unvalidated = gltf::Gltf::from_slice_without_validation(&bytes)
        .map_err(|e| bad(format!("not a glTF file: {}", describe(&e))))?;
    for ext in unvalidated.extensions_required() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) {
            return Err(bad(format!(
                "requires glTF extension {ext}, which kiln does not support"
            )));
        }
    }
    let gltf = gltf::Gltf::from_slice(&bytes)
        .map_err(|e| bad(format!("invalid glTF: {}", describe(&e))))?;
    let base = path.parent();
    for buffer in gltf.document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            let local = !uri.starts_with("data:") && !uri.contains("://");
            let file = base.unwrap_or(Path::new(".")).join(uri);
            if local && !file.exists() {
                return Err(bad(format!(
                    "buffer {} refers to {}, which does not exist",
                    buffer.index(),
                    file.display()
                )));
            }
        }
    }
    let buffers = gltf::import_buffers(&gltf.document, base, gltf.blob.clone())
        .map_err(|e| bad(format!("cannot load buffers: {}", describe(&e))))?;
    let images = gltf::import_images(&gltf.document, base, &buffers)
        .map_err(|e| bad(format!("cannot load images: {}", describe(&e))))?;
    Loader {
        path,
        doc: &gltf.document,
        buffers: &buffers,
        images: &images,
        textures: Vec::new(),
        texture_ids: HashMap::new(),
        warnings: Vec::new(),
        stats: LoadStats::default(),
    }
    .run()
}

fn describe(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Validation(errors) => errors
            .iter()
            .map(|(p, e)| format!("{p}: {e}"))
            .collect::<Vec<_>>()
            .join("; "),
        gltf::Error::BufferLength {
            buffer,
            expected,
            actual,
        } => format!("buffer {buffer} is {actual} bytes, shorter than its byteLength {expected}"),
        other => other.to_string(),
    }
}

struct Loader<'a> {
    path: &'a Path,
    doc: &'a gltf::Document,
    buffers: &'a [gltf::buffer::Data],
    images: &'a [gltf::image::Data],
    textures: Vec<Texture>,
    /// (image index, sRGB?) → texture id.
    texture_ids: HashMap<(usize, bool), u32>,
    warnings: Vec<String>,
    stats: LoadStats,
}

/// What one node visit found, before flattening.
struct Drawn {
    node: usize,
    mesh: usize,
    transform: Mat4,
}

impl Loader<'_> {
    fn bad(&self, m: String) -> Error {
        Error::input(self.path, m)
    }

    fn run(mut self) -> Result<Scene> {
        let materials = self.materials();
        // Walk the node hierarchy of the default scene (or every root when there is none).
        let roots: Vec<gltf::Node> = match self.doc.default_scene().or(self.doc.scenes().next()) {
            Some(s) => s.nodes().collect(),
            None => {
                let mut is_child = vec![false; self.doc.nodes().len()];
                for n in self.doc.nodes() {
                    for c in n.children() {
                        is_child[c.index()] = true;
                    }
                }
                self.doc.nodes().filter(|n| !is_child[n.index()]).collect()
            }
        };
        let mut drawn = Vec::new();
        let mut lights = Vec::new();
        let mut cameras = Vec::new();
        let mut stack: Vec<(gltf::Node, Mat4)> = roots
            .into_iter()
            .rev()
            .map(|n| (n, Mat4::IDENTITY))
            .collect();
        let mut visits = 0usize;
        while let Some((node, parent)) = stack.pop() {
            visits += 1;
            if visits > 10 * self.doc.nodes().len() + 10 {
                return Err(self.bad("the node hierarchy has a cycle".into()));
            }
            let local = Mat4::from_cols_array_2d(&node.transform().matrix());
            let world = parent * local;
            if !world.is_finite() {
                return Err(self.bad(format!("{} has a non-finite transform", node_name(&node))));
            }
            if let Some(mesh) = node.mesh() {
                drawn.push(Drawn {
                    node: node.index(),
                    mesh: mesh.index(),
                    transform: world,
                });
            }
            if let Some(light) = node.light() {
                lights.push(punctual_light(&light, world));
            }
            if let Some(camera) = node.camera() {
                match camera.projection() {
                    gltf::camera::Projection::Perspective(p) => cameras.push(Camera {
                        name: camera
                            .name()
                            .or(node.name())
                            .map_or_else(|| format!("camera #{}", camera.index()), String::from),
                        position: world.transform_point3(Vec3::ZERO),
                        forward: world.transform_vector3(-Vec3::Z).normalize(),
                        up: world.transform_vector3(Vec3::Y).normalize(),
                        yfov: p.yfov(),
                        aspect: p.aspect_ratio(),
                    }),
                    gltf::camera::Projection::Orthographic(_) => self.warnings.push(format!(
                        "{}: orthographic camera skipped (kiln renders perspective cameras)",
                        node_name(&node)
                    )),
                }
            }
            for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push((child, world));
            }
        }

        // Primitives, each loaded once however many nodes draw it.
        let mut primitives: Vec<Primitive> = Vec::new();
        let mut primitive_ids: HashMap<usize, Vec<u32>> = HashMap::new();
        for d in &drawn {
            if primitive_ids.contains_key(&d.mesh) {
                continue;
            }
            let mesh = self.doc.meshes().nth(d.mesh).expect("validated mesh index");
            let mut ids = Vec::new();
            for prim in mesh.primitives() {
                if let Some(p) = self.primitive(&mesh, &prim)? {
                    ids.push(primitives.len() as u32);
                    primitives.push(p);
                }
            }
            primitive_ids.insert(d.mesh, ids);
        }

        // Instances and world triangles.
        let mut instances = Vec::new();
        let mut triangles = Vec::new();
        let mut triangle_instance = Vec::new();
        let mut bounds = Aabb::EMPTY;
        for d in &drawn {
            let mirrored = d.transform.determinant() < 0.0;
            let normal_matrix = Mat3::from_mat4(d.transform).inverse().transpose();
            for &pid in &primitive_ids[&d.mesh] {
                let prim = &primitives[pid as usize];
                let inst_id = instances.len() as u32;
                instances.push(Instance {
                    node: d.node,
                    primitive: pid,
                    transform: d.transform,
                    normal_matrix,
                    mirrored,
                    first_triangle: triangles.len() as u32,
                });
                let world: Vec<Vec3> = prim
                    .positions
                    .iter()
                    .map(|&p| d.transform.transform_point3(p))
                    .collect();
                for &[a, b, c] in &prim.indices {
                    let (v0, v1, v2) = (world[a as usize], world[b as usize], world[c as usize]);
                    for v in [v0, v1, v2] {
                        bounds.grow(v);
                    }
                    triangles.push(if mirrored {
                        Triangle { v0, v1: v2, v2: v1 }
                    } else {
                        Triangle { v0, v1, v2 }
                    });
                    triangle_instance.push(inst_id);
                }
            }
        }
        if triangles.len() > u32::MAX as usize / 2 {
            return Err(self.bad(format!(
                "{} triangles is more than kiln supports",
                triangles.len()
            )));
        }

        // Emissive triangles become area lights.
        for (id, tri) in triangles.iter().enumerate() {
            let inst = &instances[triangle_instance[id] as usize];
            let prim = &primitives[inst.primitive as usize];
            let m: &Material = &materials[prim.material as usize];
            if !m.is_emissive() || tri.area() <= 0.0 {
                continue;
            }
            let [a, b, c] = prim.indices[id - inst.first_triangle as usize];
            let [a, b, c] = if inst.mirrored { [a, c, b] } else { [a, b, c] };
            let uv0 = if prim.uv0.is_empty() {
                [Vec2::ZERO; 3]
            } else {
                [
                    prim.uv0[a as usize],
                    prim.uv0[b as usize],
                    prim.uv0[c as usize],
                ]
            };
            let mean_texture = match m.emissive_texture {
                Some(t) => mean_over_triangle(&self.textures[t as usize], uv0),
                None => Rgb::WHITE,
            };
            lights.push(Light::Area(AreaLight {
                triangle_id: id as u32,
                triangle: *tri,
                normal: tri.normal(),
                area: tri.area(),
                uv0,
                radiance: m.emission,
                texture: m.emissive_texture,
                mean_texture,
                two_sided: m.double_sided,
            }));
        }
        if lights.is_empty() {
            self.warnings
                .push("the scene has no light (no punctual light, no emissive material)".into());
        }
        if self.stats.degenerate_triangles > 0 {
            self.warnings.push(format!(
                "{} degenerate (zero-area) triangles skipped",
                self.stats.degenerate_triangles
            ));
        }
        let has_cutouts = materials
            .iter()
            .any(|m| matches!(m.alpha_mode, AlphaMode::Mask { .. }));
        let bvh = Bvh::build(&triangles);
        Ok(Scene {
            name: self
                .path
                .file_stem()
                .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned()),
            source: self.path.to_path_buf(),
            primitives,
            instances,
            triangles,
            triangle_instance,
            materials,
            textures: self.textures,
            area_lights: Scene::build_area_sampler(&lights, bounds.bounding_sphere()),
            lights,
            cameras,
            bounds,
            bvh,
            has_cutouts,
            stats: self.stats,
            warnings: self.warnings,
        })
    }

    fn texture(
        &mut self,
        info: Option<gltf::texture::Info>,
        srgb: bool,
        what: &str,
    ) -> Option<u32> {
        let info = info?;
        if info.tex_coord() != 0 {
            self.warnings.push(format!(
                "{what} texture uses TEXCOORD_{}; kiln samples material textures at TEXCOORD_0",
                info.tex_coord()
            ));
        }
        let image = info.texture().source().index();
        if let Some(&id) = self.texture_ids.get(&(image, srgb)) {
            return Some(id);
        }
        let id = self.textures.len() as u32;
        self.textures
            .push(decode_texture(&self.images[image], srgb));
        self.texture_ids.insert((image, srgb), id);
        Some(id)
    }

    fn materials(&mut self) -> Vec<Material> {
        let mut out: Vec<Material> = Vec::new();
        for m in self.doc.materials() {
            let name = m.name().map_or_else(
                || format!("material #{}", m.index().unwrap_or(0)),
                String::from,
            );
            let pbr = m.pbr_metallic_roughness();
            let base_color_texture = self.texture(pbr.base_color_texture(), true, &name);
            let metallic_roughness_texture =
                self.texture(pbr.metallic_roughness_texture(), false, &name);
            let emissive_texture = self.texture(m.emissive_texture(), true, &name);
            let (transmission, transmission_texture) = match m.transmission() {
                Some(t) => (
                    t.transmission_factor(),
                    self.texture(t.transmission_texture(), false, &name),
                ),
                None => (0.0, None),
            };
            let emission =
                Rgb::from_array(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
            out.push(Material {
                name,
                base_color: pbr.base_color_factor(),
                base_color_texture,
                emission,
                emissive_texture,
                metallic: pbr.metallic_factor(),
                roughness: pbr.roughness_factor(),
                metallic_roughness_texture,
                transmission,
                transmission_texture,
                ior: m.ior().unwrap_or(1.5),
                double_sided: m.double_sided(),
                alpha_mode: match m.alpha_mode() {
                    gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                    gltf::material::AlphaMode::Mask => AlphaMode::Mask {
                        cutoff: m.alpha_cutoff().unwrap_or(0.5),
                    },
                    gltf::material::AlphaMode::Blend => AlphaMode::Blend,
                },
            });
        }
        // glTF's default material, for primitives without one.
        out.push(Material::default());
        out
    }

    /// Reads one primitive; `None` (with a warning) when it is not made of triangles.
    fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        prim: &gltf::Primitive,
    ) -> Result<Option<Primitive>> {
        let mesh_name = mesh.name().map_or_else(
            || format!("mesh #{}", mesh.index()),
            |n| format!("mesh \"{n}\""),
        );
        let name = if mesh.primitives().len() > 1 {
            format!("{mesh_name} primitive {}", prim.index())
        } else {
            mesh_name.clone()
        };
        if prim.mode() != gltf::mesh::Mode::Triangles {
            self.stats.skipped_primitives += 1;
            self.warnings.push(format!(
                "{name}: primitive mode {:?} skipped (kiln reads TRIANGLES)",
                prim.mode()
            ));
            return Ok(None);
        }
        let get = |s: &gltf::Semantic| prim.get(s);
        let pos_acc = get(&gltf::Semantic::Positions)
            .ok_or_else(|| self.bad(format!("{name}: primitive has no POSITION")))?;
        for (semantic, acc) in prim.attributes() {
            self.check_accessor(&acc, &format!("{name} {semantic:?}"))?;
        }
        if let Some(acc) = prim.indices() {
            self.check_accessor(&acc, &format!("{name} indices"))?;
        }
        let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| self.bad(format!("{name}: cannot read POSITION")))?
            .map(Vec3::from)
            .collect();
        let n = positions.len();
        let normals: Vec<Vec3> = reader
            .read_normals()
            .map(|it| it.map(Vec3::from).collect())
            .unwrap_or_default();
        let uv0: Vec<Vec2> = reader
            .read_tex_coords(0)
            .map(|it| it.into_f32().map(Vec2::from).collect())
            .unwrap_or_default();
        for (what, len) in [("NORMAL", normals.len()), ("TEXCOORD_0", uv0.len())] {
            if len != 0 && len != n {
                return Err(self.bad(format!(
                    "{name}: {what} has {len} elements but POSITION has {n} (accessor {})",
                    pos_acc.index()
                )));
            }
        }
        let flat: Vec<u32> = match reader.read_indices() {
            Some(it) => it.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if !flat.len().is_multiple_of(3) {
            self.warnings.push(format!(
                "{name}: {} indices is not a multiple of 3; the last {} ignored",
                flat.len(),
                flat.len() % 3
            ));
        }
        let mut indices = Vec::with_capacity(flat.len() / 3);
        for (t, tri) in flat.chunks_exact(3).enumerate() {
            if let Some(&bad_index) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(self.bad(format!(
                    "{name}: triangle {t} uses vertex {bad_index}, but POSITION has only {n} vertices"
                )));
            }
            let [a, b, c] = [tri[0], tri[1], tri[2]];
            let (p0, p1, p2) = (
                positions[a as usize],
                positions[b as usize],
                positions[c as usize],
            );
            if !(p0.is_finite() && p1.is_finite() && p2.is_finite()) {
                self.stats.non_finite_triangles += 1;
                continue;
            }
            if (p1 - p0).cross(p2 - p0).length_squared() == 0.0 {
                self.stats.degenerate_triangles += 1;
                continue;
            }
            indices.push([a, b, c]);
        }
        if positions.iter().any(|p| !p.is_finite()) {
            self.warnings.push(format!(
                "{name}: NaN or infinite vertex positions; the triangles using them are skipped"
            ));
        }
        let normals = if normals.iter().all(|n| n.is_finite()) {
            normals
        } else {
            self.warnings.push(format!(
                "{name}: non-finite normals; flat normals used instead"
            ));
            Vec::new()
        };
        Ok(Some(Primitive {
            mesh: mesh.index(),
            primitive: prim.index(),
            name,
            material: prim
                .material()
                .index()
                .map_or(self.doc.materials().len() as u32, |i| i as u32),
            positions,
            normals,
            uv0,
            indices,
        }))
    }

    /// The accessor's bytes lie inside its buffer view, and the view inside its buffer.
    fn check_accessor(&self, acc: &gltf::Accessor, what: &str) -> Result<()> {
        let Some(view) = acc.view() else {
            return Ok(());
        };
        let buffer = view.buffer();
        let data_len = self.buffers[buffer.index()].0.len();
        if view.offset() + view.length() > data_len {
            return Err(self.bad(format!(
                "{what}: bufferView {} ends at byte {} but buffer {} has only {data_len} bytes",
                view.index(),
                view.offset() + view.length(),
                buffer.index()
            )));
        }
        let elem = acc.size();
        let stride = view.stride().unwrap_or(elem);
        let needed = if acc.count() == 0 {
            0
        } else {
            acc.offset() + stride * (acc.count() - 1) + elem
        };
        if needed > view.length() {
            return Err(self.bad(format!(
                "{what}: accessor {} needs {needed} bytes but bufferView {} has {}",
                acc.index(),
                view.index(),
                view.length()
            )));
        }
        Ok(())
    }
}

fn node_name(node: &gltf::Node) -> String {
    node.name().map_or_else(
        || format!("node #{}", node.index()),
        |n| format!("node \"{n}\""),
    )
}

fn punctual_light(light: &gltf::khr_lights_punctual::Light, world: Mat4) -> Light {
    let colour = Rgb::from_array(light.color()) * light.intensity();
    let position = world.transform_point3(Vec3::ZERO);
    // Punctual lights point down their node's local −Z.
    let direction = world.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
    match light.kind() {
        Kind::Point => Light::Point {
            position,
            intensity: colour,
        },
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => Light::Spot {
            position,
            direction,
            intensity: colour,
            cos_inner: inner_cone_angle.cos(),
            cos_outer: outer_cone_angle.cos(),
        },
        Kind::Directional => Light::Directional {
            direction,
            irradiance: colour,
        },
    }
}

/// sRGB transfer function decode (IEC 61966-2-1): an encoded value in [0, 1] to linear.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn decode_texture(image: &gltf::image::Data, srgb: bool) -> Texture {
    use gltf::image::Format;
    let (channels, bytes_per_channel) = match image.format {
        Format::R8 => (1, 1),
        Format::R8G8 => (2, 1),
        Format::R8G8B8 => (3, 1),
        Format::R8G8B8A8 => (4, 1),
        Format::R16 => (1, 2),
        Format::R16G16 => (2, 2),
        Format::R16G16B16 => (3, 2),
        Format::R16G16B16A16 => (4, 2),
        Format::R32G32B32FLOAT => (3, 4),
        Format::R32G32B32A32FLOAT => (4, 4),
    };
    let read = |i: usize| -> f32 {
        let o = i * bytes_per_channel;
        let p = &image.pixels;
        match bytes_per_channel {
            1 => p[o] as f32 / 255.0,
            2 => u16::from_le_bytes([p[o], p[o + 1]]) as f32 / 65535.0,
            _ => f32::from_le_bytes([p[o], p[o + 1], p[o + 2], p[o + 3]]),
        }
    };
    let count = (image.width * image.height) as usize;
    let texels = (0..count)
        .map(|t| {
            let mut c = [0.0, 0.0, 0.0, 1.0];
            for (k, ck) in c.iter_mut().enumerate().take(channels) {
                *ck = read(t * channels + k);
            }
            if channels < 3 {
                // Grey (and grey-alpha) images: replicate the grey channel.
                if channels == 2 {
                    c[3] = c[1];
                }
                c[1] = c[0];
                c[2] = c[0];
            }
            if srgb {
                for ck in c.iter_mut().take(3) {
                    *ck = srgb_to_linear(*ck);
                }
            }
            c
        })
        .collect();
    Texture {
        width: image.width,
        height: image.height,
        texels,
    }
}

/// Mean of a texture's RGB over a triangle given by its corner UVs (64 stratified samples).
fn mean_over_triangle(texture: &Texture, uv: [Vec2; 3]) -> Rgb {
    const N: u32 = 8;
    let mut sum = Rgb::BLACK;
    for i in 0..N * N {
        let u = sampling::stratified(i, N, Vec2::splat(0.5));
        let (b1, b2) = sampling::uniform_triangle(u);
        let c = texture.sample(uv[0] * (1.0 - b1 - b2) + uv[1] * b1 + uv[2] * b2);
        sum += Rgb::new(c[0], c[1], c[2]);
    }
    sum / (N * N) as f32
}
