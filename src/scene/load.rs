//! glTF 2.0 loading (.gltf with external or data-URI buffers, and .glb).
//!
//! Everything that can be wrong with an input file becomes an [`Error::Input`] naming the
//! file and the node, mesh or accessor; problems that leave the scene usable (skipped
//! primitives, degenerate triangles, no lights, numbers clamped into range) become warnings in
//! [`Scene::warnings`]. [`validate`] checks the document, its files and its buffers before the
//! `gltf` crate reads them, and guards each read; its module doc says which numbers are
//! refused and which are clamped.

use super::{validate, Camera, Instance, Primitive, Scene};
use crate::error::{Error, Result};
use crate::geometry::Aabb;
use crate::geometry::{Bvh, Triangle};
use crate::light::{AreaLight, Light};
use crate::material::{AlphaMode, Material, Texture};
use crate::math::{sampling, Rgb};
use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::khr_lights_punctual::Kind;
use std::collections::HashMap;
use std::ops::RangeInclusive;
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
    let bytes = std::fs::read(path).map_err(|e| Error::input(path, format!("cannot read: {e}")))?;
    load_bytes(path, &bytes)
}

/// Loads the glTF scene whose file (.gltf or .glb) holds `bytes`, and builds its BVH: [`load`]
/// without the read, for callers that hold the bytes (the fuzz targets). `path` names the file
/// in errors and is the folder its relative URIs resolve against; it need not exist.
pub fn load_bytes(path: &Path, bytes: &[u8]) -> Result<Scene> {
    let bad = |m: String| Error::input(path, m);
    validate::glb_header(path, bytes)?;
    let unvalidated = gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| bad(format!("not a glTF file: {}", describe(&e))))?;
    for ext in unvalidated.extensions_required() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) {
            return Err(bad(format!(
                "requires glTF extension {ext}, which kiln does not support"
            )));
        }
    }
    let json_bytes = match gltf::Glb::from_slice(bytes) {
        Ok(glb) => glb.json,
        Err(_) => std::borrow::Cow::Borrowed(bytes),
    };
    let json: serde_json::Value =
        serde_json::from_slice(&json_bytes).map_err(|e| bad(format!("not a glTF file: {e}")))?;
    validate::id_sizes(path, &json)?;
    validate::attribute_references(path, unvalidated.document.as_json())?;
    let gltf::Gltf { document, mut blob } = validate::guarded(path, "validation", || {
        gltf::Gltf::from_slice(bytes).map_err(|e| bad(format!("invalid glTF: {}", describe(&e))))
    })?;
    let doc = &document;
    validate::document(path, doc, bytes.starts_with(b"glTF"))?;
    validate::files(path, doc)?;
    let base = Some(path.parent().unwrap_or(Path::new("")));
    let mut buffers = Vec::with_capacity(doc.buffers().len());
    for buffer in doc.buffers() {
        let what = format!("buffers[{}]", buffer.index());
        buffers.push(validate::guarded(path, &what, || {
            gltf::buffer::Data::from_source_and_blob(buffer.source(), base, &mut blob)
                .map_err(|e| bad(format!("{what}: cannot load: {}", describe(&e))))
        })?);
    }
    validate::contents(path, doc, &buffers)?;
    let mut images = Vec::with_capacity(doc.images().len());
    for image in doc.images() {
        let what = format!("images[{}]", image.index());
        images.push(validate::guarded(path, &what, || {
            gltf::image::Data::from_source(image.source(), base, &buffers)
                .map_err(|e| bad(format!("{what}: cannot decode: {}", describe(&e))))
        })?);
    }
    Loader {
        path,
        doc,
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

/// What the node hierarchy holds.
struct Nodes {
    drawn: Vec<Drawn>,
    lights: Vec<Light>,
    cameras: Vec<Camera>,
}

/// The primitives of the drawn meshes.
struct DrawnPrimitives {
    primitives: Vec<Primitive>,
    /// Per glTF mesh index, the ids of its primitives in `primitives`.
    of_mesh: HashMap<usize, Vec<u32>>,
}

/// The drawn primitives' instances and their triangles in world space (m).
struct WorldTriangles {
    instances: Vec<Instance>,
    triangles: Vec<Triangle>,
    /// Per triangle, its instance.
    triangle_instance: Vec<u32>,
    bounds: Aabb,
}

impl Loader<'_> {
    fn bad(&self, m: String) -> Error {
        Error::input(self.path, m)
    }

    /// A number the file gives, checked by [`validate::factor`].
    fn factor(
        &mut self,
        what: &dyn Fn() -> String,
        value: f32,
        range: RangeInclusive<f32>,
    ) -> Result<f32> {
        validate::factor(self.path, &mut self.warnings, what, value, range)
    }

    /// An RGB(A) colour the file gives, each component checked into [0, 1].
    fn colour<const N: usize>(&mut self, what: &str, c: [f32; N]) -> Result<[f32; N]> {
        let mut out = c;
        for (k, ck) in out.iter_mut().enumerate() {
            *ck = self.factor(&|| format!("{what}[{k}]"), *ck, 0.0..=1.0)?;
        }
        Ok(out)
    }

    /// A KHR_lights_punctual light at the node with transform `world`: its colour checked into
    /// [0, 1], its intensity into [0, MAX_RADIOMETRIC], its cone angles into
    /// 0 ≤ inner ≤ outer ≤ π/2.
    fn punctual_light(
        &mut self,
        light: &gltf::khr_lights_punctual::Light,
        world: Mat4,
    ) -> Result<Light> {
        let at = format!("KHR_lights_punctual.lights[{}]", light.index());
        let colour = self.colour(&format!("{at}.color"), light.color())?;
        let intensity = self.factor(
            &|| format!("{at}.intensity"),
            light.intensity(),
            0.0..=validate::MAX_RADIOMETRIC,
        )?;
        let colour = Rgb::from_array(colour) * intensity;
        let position = world.transform_point3(Vec3::ZERO);
        // Punctual lights point down their node's local −Z.
        let direction = world.transform_vector3(-Vec3::Z).normalize_or(-Vec3::Z);
        Ok(match light.kind() {
            Kind::Point => Light::Point {
                position,
                intensity: colour,
            },
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                let right_angle = std::f32::consts::FRAC_PI_2;
                let outer = self.factor(
                    &|| format!("{at}.spot.outerConeAngle"),
                    outer_cone_angle,
                    0.0..=right_angle,
                )?;
                let inner = self.factor(
                    &|| format!("{at}.spot.innerConeAngle"),
                    inner_cone_angle,
                    0.0..=outer,
                )?;
                Light::Spot {
                    position,
                    direction,
                    intensity: colour,
                    cos_inner: inner.cos(),
                    cos_outer: outer.cos(),
                }
            }
            Kind::Directional => Light::Directional {
                direction,
                irradiance: colour,
            },
        })
    }

    /// The scene, in named steps: the node hierarchy, the primitives it draws, their
    /// instances in world space, and the emissive triangles as area lights.
    fn run(mut self) -> Result<Scene> {
        let materials = self.materials()?;
        let Nodes {
            drawn,
            mut lights,
            cameras,
        } = self.nodes()?;
        let DrawnPrimitives {
            primitives,
            of_mesh,
        } = self.drawn_primitives(&drawn)?;
        let world = self.world_triangles(&drawn, &primitives, &of_mesh)?;
        lights.extend(self.area_lights(&world, &primitives, &materials));
        let WorldTriangles {
            instances,
            triangles,
            triangle_instance,
            bounds,
        } = world;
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
            area_lights: (0..lights.len() as u32)
                .filter(|&i| !lights[i as usize].is_delta())
                .collect(),
            lights,
            cameras,
            bounds,
            bvh,
            has_cutouts,
            stats: self.stats,
            warnings: self
                .warnings
                .into_iter()
                .map(crate::error::one_line)
                .collect(),
        })
    }

    /// Walks the node hierarchy of the default scene (or every root when there is none): the
    /// meshes drawn with their world transforms, the punctual lights and the cameras.
    fn nodes(&mut self) -> Result<Nodes> {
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
        // Validation leaves a forest (one parent per node, no cycle): each node is visited once.
        while let Some((node, parent)) = stack.pop() {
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
                lights.push(self.punctual_light(&light, world)?);
            }
            if let Some(camera) = node.camera() {
                if let Some(camera) = self.camera(&camera, &node, world)? {
                    cameras.push(camera);
                }
            }
            for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push((child, world));
            }
        }
        Ok(Nodes {
            drawn,
            lights,
            cameras,
        })
    }

    /// The perspective camera `camera` of `node` at `world`; `None`, with a warning, for an
    /// orthographic one.
    fn camera(
        &mut self,
        camera: &gltf::Camera,
        node: &gltf::Node,
        world: Mat4,
    ) -> Result<Option<Camera>> {
        match camera.projection() {
            gltf::camera::Projection::Perspective(p) => {
                let at = format!("cameras[{}].perspective", camera.index());
                let yfov = self.factor(&|| format!("{at}.yfov"), p.yfov(), 1e-4..=3.1)?;
                let aspect = match p.aspect_ratio() {
                    Some(a) => Some(self.factor(&|| format!("{at}.aspectRatio"), a, 1e-4..=1e4)?),
                    None => None,
                };
                Ok(Some(Camera {
                    name: camera
                        .name()
                        .or(node.name())
                        .map_or_else(|| format!("camera #{}", camera.index()), String::from),
                    position: world.transform_point3(Vec3::ZERO),
                    forward: world.transform_vector3(-Vec3::Z).normalize(),
                    up: world.transform_vector3(Vec3::Y).normalize(),
                    yfov,
                    aspect,
                }))
            }
            gltf::camera::Projection::Orthographic(_) => {
                self.warnings.push(format!(
                    "{}: orthographic camera skipped (kiln renders perspective cameras)",
                    node_name(node)
                ));
                Ok(None)
            }
        }
    }

    /// The primitives of the drawn meshes, each loaded once however many nodes draw it, and
    /// per mesh index the ids of its primitives.
    fn drawn_primitives(&mut self, drawn: &[Drawn]) -> Result<DrawnPrimitives> {
        let mut primitives: Vec<Primitive> = Vec::new();
        let mut primitive_ids: HashMap<usize, Vec<u32>> = HashMap::new();
        for d in drawn {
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
        Ok(DrawnPrimitives {
            primitives,
            of_mesh: primitive_ids,
        })
    }

    /// Every drawn primitive as an instance, and its triangles in world space (winding kept
    /// for mirroring transforms).
    fn world_triangles(
        &self,
        drawn: &[Drawn],
        primitives: &[Primitive],
        primitive_ids: &HashMap<usize, Vec<u32>>,
    ) -> Result<WorldTriangles> {
        let mut instances = Vec::new();
        let mut triangles = Vec::new();
        let mut triangle_instance = Vec::new();
        let mut bounds = Aabb::EMPTY;
        for d in drawn {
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
        Ok(WorldTriangles {
            instances,
            triangles,
            triangle_instance,
            bounds,
        })
    }

    /// The emissive triangles of `world` as area lights.
    fn area_lights(
        &self,
        world: &WorldTriangles,
        primitives: &[Primitive],
        materials: &[Material],
    ) -> Vec<Light> {
        let mut lights = Vec::new();
        for (id, tri) in world.triangles.iter().enumerate() {
            let inst = &world.instances[world.triangle_instance[id] as usize];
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
        lights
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

    fn materials(&mut self) -> Result<Vec<Material>> {
        let mut out: Vec<Material> = Vec::new();
        for m in self.doc.materials() {
            let i = m.index().unwrap_or(0);
            let name = m
                .name()
                .map_or_else(|| format!("material #{i}"), String::from);
            let at = format!("materials[{i}]");
            let pbr = m.pbr_metallic_roughness();
            let base_color_texture = self.texture(pbr.base_color_texture(), true, &name);
            let metallic_roughness_texture =
                self.texture(pbr.metallic_roughness_texture(), false, &name);
            let emissive_texture = self.texture(m.emissive_texture(), true, &name);
            let (transmission, transmission_texture) = match m.transmission() {
                Some(t) => (
                    self.factor(
                        &|| format!("{at}.KHR_materials_transmission.transmissionFactor"),
                        t.transmission_factor(),
                        0.0..=1.0,
                    )?,
                    self.texture(t.transmission_texture(), false, &name),
                ),
                None => (0.0, None),
            };
            let emissive_factor =
                self.colour(&format!("{at}.emissiveFactor"), m.emissive_factor())?;
            let emissive_strength = match m.emissive_strength() {
                Some(s) => self.factor(
                    &|| format!("{at}.KHR_materials_emissive_strength.emissiveStrength"),
                    s,
                    0.0..=validate::MAX_RADIOMETRIC,
                )?,
                None => 1.0,
            };
            let base_color = self.colour(
                &format!("{at}.pbrMetallicRoughness.baseColorFactor"),
                pbr.base_color_factor(),
            )?;
            let metallic = self.factor(
                &|| format!("{at}.pbrMetallicRoughness.metallicFactor"),
                pbr.metallic_factor(),
                0.0..=1.0,
            )?;
            let roughness = self.factor(
                &|| format!("{at}.pbrMetallicRoughness.roughnessFactor"),
                pbr.roughness_factor(),
                0.0..=1.0,
            )?;
            let ior = match m.ior() {
                Some(ior) => {
                    self.factor(&|| format!("{at}.KHR_materials_ior.ior"), ior, 1.0..=10.0)?
                }
                None => 1.5,
            };
            let alpha_mode = match m.alpha_mode() {
                gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                gltf::material::AlphaMode::Mask => AlphaMode::Mask {
                    cutoff: self.factor(
                        &|| format!("{at}.alphaCutoff"),
                        m.alpha_cutoff().unwrap_or(0.5),
                        0.0..=1.0,
                    )?,
                },
                gltf::material::AlphaMode::Blend => AlphaMode::Blend,
            };
            out.push(Material {
                name,
                base_color,
                base_color_texture,
                emission: Rgb::from_array(emissive_factor) * emissive_strength,
                emissive_texture,
                metallic,
                roughness,
                metallic_roughness_texture,
                transmission,
                transmission_texture,
                ior,
                double_sided: m.double_sided(),
                alpha_mode,
            });
        }
        // glTF's default material, for primitives without one.
        out.push(Material::default());
        Ok(out)
    }

    /// `values` when every one is `ok`; otherwise none, with `warning`.
    fn all_or_none<T>(&mut self, values: Vec<T>, ok: fn(&T) -> bool, warning: String) -> Vec<T> {
        if values.iter().all(ok) {
            values
        } else {
            self.warnings.push(warning);
            Vec::new()
        }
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
        if prim.get(&gltf::Semantic::Positions).is_none() {
            return Err(self.bad(format!("{name}: primitive has no POSITION")));
        }
        // Validation checked every accessor's layout and format, and that the attributes
        // agree in count, so the reads below cannot fail; the guard is the last line.
        let (positions, normals, uv0, flat) = validate::guarded(self.path, &name, || {
            let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| self.bad(format!("{name}: cannot read POSITION")))?
                .map(Vec3::from)
                .collect();
            let normals: Vec<Vec3> = reader
                .read_normals()
                .map(|it| it.map(Vec3::from).collect())
                .unwrap_or_default();
            let uv0: Vec<Vec2> = reader
                .read_tex_coords(0)
                .map(|it| it.into_f32().map(Vec2::from).collect())
                .unwrap_or_default();
            let flat: Vec<u32> = match reader.read_indices() {
                Some(it) => it.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            Ok((positions, normals, uv0, flat))
        })?;
        let n = positions.len();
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
        let normals = self.all_or_none(
            normals,
            |n| n.is_finite(),
            format!("{name}: non-finite normals; flat normals used instead"),
        );
        let uv0 = self.all_or_none(
            uv0,
            |uv| uv.is_finite(),
            format!("{name}: non-finite TEXCOORD_0; textures are sampled at (0, 0) instead"),
        );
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
}

fn node_name(node: &gltf::Node) -> String {
    node.name().map_or_else(
        || format!("node #{}", node.index()),
        |n| format!("node \"{n}\""),
    )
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
