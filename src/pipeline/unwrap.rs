//! From the scene to the light-map atlas and its texels: which primitives are light-mapped,
//! their unwrap (one per glTF primitive, one atlas region per drawing node) and the texel
//! sample points in world space.

use crate::lightmap::lookup::TriangleUv;
use crate::lightmap::{
    build_atlas, rasterize, Atlas, AtlasError, AtlasMeshInput, AtlasSettings, InstanceGeometry,
    RayProbe, TexelLayout,
};
use crate::output::LightmappedPrimitive;
use crate::scene::Scene;
use glam::Vec3;

/// The atlas of a scene and where each of its meshes came from.
pub struct SceneAtlas {
    pub atlas: Atlas,
    /// For atlas mesh m, the scene primitive it unwraps.
    pub primitive_of_mesh: Vec<u32>,
    /// For atlas mesh m, the scene instances drawing it, in the order of its atlas instances.
    pub instances_of_mesh: Vec<Vec<u32>>,
}

/// The light-mapped primitives: those with a diffuse part (emissive ones included, since their
/// texels hold the light they receive).
fn light_mapped(scene: &Scene) -> Vec<u32> {
    (0..scene.primitives.len() as u32)
        .filter(|&p| {
            let prim = &scene.primitives[p as usize];
            !prim.indices.is_empty()
                && scene.materials[prim.material as usize]
                    .nominal()
                    .diffuse_weight()
                    > 0.0
        })
        .collect()
}

/// Unwraps every light-mapped primitive into one atlas.
pub fn unwrap(scene: &Scene, settings: &AtlasSettings) -> crate::error::Result<SceneAtlas> {
    let prims = light_mapped(scene);
    let mut instances_of: Vec<Vec<u32>> = vec![Vec::new(); scene.primitives.len()];
    for (i, inst) in scene.instances.iter().enumerate() {
        instances_of[inst.primitive as usize].push(i as u32);
    }
    let flat: Vec<Vec<u32>> = prims
        .iter()
        .map(|&p| {
            scene.primitives[p as usize]
                .indices
                .iter()
                .flatten()
                .copied()
                .collect()
        })
        .collect();
    // A primitive drawn once is unwrapped in world space (exact texel density whatever its
    // transform); one drawn several times is unwrapped once, scaled per instance.
    let world: Vec<Option<Vec<Vec3>>> = prims
        .iter()
        .map(|&p| {
            let ids = &instances_of[p as usize];
            (ids.len() == 1).then(|| {
                let t = scene.instances[ids[0] as usize].transform;
                scene.primitives[p as usize]
                    .positions
                    .iter()
                    .map(|&v| t.transform_point3(v))
                    .collect()
            })
        })
        .collect();
    let scales: Vec<Vec<f32>> = prims
        .iter()
        .zip(&world)
        .map(|(&p, w)| match w {
            Some(_) => vec![1.0],
            None => instances_of[p as usize]
                .iter()
                .map(|&i| scene.instances[i as usize].scale())
                .collect(),
        })
        .collect();
    let inputs: Vec<AtlasMeshInput> = prims
        .iter()
        .enumerate()
        .map(|(m, &p)| AtlasMeshInput {
            positions: world[m]
                .as_deref()
                .unwrap_or(&scene.primitives[p as usize].positions),
            indices: &flat[m],
            instance_scales: &scales[m],
        })
        .collect();
    let atlas = build_atlas(&inputs, settings).map_err(|e| match e {
        // Said in the flags the user can change, not the unwrapper's own settings.
        AtlasError::Unwrap(uvunwrap::Error::ChartTooLarge {
            width,
            height,
            page_size,
        }) => crate::error::Error::setting(
            "--texels-per-unit",
            format!(
                "{} gives a chart of {width}×{height} texels, which does not fit a \
                 {page_size}×{page_size} atlas page: lower --texels-per-unit or raise \
                 --max-atlas",
                settings.texels_per_unit
            ),
        ),
        e => crate::error::Error::input(&scene.source, format!("light-map atlas: {e}")),
    })?;
    Ok(SceneAtlas {
        atlas,
        instances_of_mesh: prims
            .iter()
            .map(|&p| instances_of[p as usize].clone())
            .collect(),
        primitive_of_mesh: prims,
    })
}

impl SceneAtlas {
    /// Rasterises every instance's charts into texel sample points.
    pub fn texels(
        &self,
        scene: &Scene,
        samples_per_texel: u32,
        progress: &(dyn Fn(f32) + Sync),
    ) -> TexelLayout {
        let mut geometry: Vec<WorldInstance> = Vec::new();
        for (m, &p) in self.primitive_of_mesh.iter().enumerate() {
            let prim = &scene.primitives[p as usize];
            for (j, &i) in self.instances_of_mesh[m].iter().enumerate() {
                let inst = &scene.instances[i as usize];
                let positions: Vec<Vec3> = prim
                    .positions
                    .iter()
                    .map(|&v| inst.transform.transform_point3(v))
                    .collect();
                let normals: Vec<Vec3> = if prim.normals.is_empty() {
                    crate::geometry::vertex_normals(&positions, &prim.indices)
                } else {
                    prim.normals
                        .iter()
                        .map(|&n| (inst.normal_matrix * n).normalize_or_zero())
                        .collect()
                };
                let triangle_ids = (0..prim.indices.len() as u32)
                    .map(|t| inst.first_triangle + t)
                    .collect();
                geometry.push(WorldInstance {
                    mesh: m,
                    instance: j,
                    positions,
                    normals,
                    triangle_ids,
                });
            }
        }
        let instances: Vec<InstanceGeometry> = geometry
            .iter()
            .map(|g| InstanceGeometry {
                mesh: g.mesh,
                instance: g.instance,
                positions: &g.positions,
                normals: &g.normals,
                triangle_ids: &g.triangle_ids,
            })
            .collect();
        let probe = |origin: Vec3, dir: Vec3, t_max: f32| {
            let ray = crate::geometry::Ray::new(origin, dir);
            scene.bvh.closest_hit(&ray, t_max).map(|h| RayProbe {
                t: h.t,
                normal: scene.triangles[h.triangle as usize].normal(),
            })
        };
        rasterize(&self.atlas, &instances, samples_per_texel, &probe, progress)
    }

    /// Where every scene triangle lies in the atlas, in world winding (`None`: not mapped).
    pub fn triangle_uvs(&self, scene: &Scene) -> Vec<Option<TriangleUv>> {
        let mut out = vec![None; scene.triangles.len()];
        for (m, instances) in self.instances_of_mesh.iter().enumerate() {
            let mesh = &self.atlas.meshes[m];
            for (j, &i) in instances.iter().enumerate() {
                let inst = &scene.instances[i as usize];
                let atlas_inst = &mesh.instances[j];
                for (t, corners) in mesh.indices.chunks_exact(3).enumerate() {
                    let uv = |k: usize| atlas_inst.uv[corners[k] as usize];
                    let uv = if inst.mirrored {
                        [uv(0), uv(2), uv(1)]
                    } else {
                        [uv(0), uv(1), uv(2)]
                    };
                    out[(inst.first_triangle + t as u32) as usize] = Some(TriangleUv {
                        page: atlas_inst.page,
                        uv,
                    });
                }
            }
        }
        out
    }

    /// The glTF rewrite of every light-mapped node primitive, each on its instance's atlas
    /// page.
    pub fn lightmapped_primitives(&self, scene: &Scene) -> Vec<LightmappedPrimitive> {
        let mut out = Vec::new();
        for (m, &p) in self.primitive_of_mesh.iter().enumerate() {
            let prim = &scene.primitives[p as usize];
            let mesh = &self.atlas.meshes[m];
            for (j, &i) in self.instances_of_mesh[m].iter().enumerate() {
                out.push(LightmappedPrimitive {
                    node: scene.instances[i as usize].node,
                    mesh: prim.mesh,
                    primitive: prim.primitive,
                    xref: mesh.xref.clone(),
                    uv1: mesh.instances[j]
                        .uv
                        .iter()
                        .map(|uv| uv.to_array())
                        .collect(),
                    indices: mesh.indices.clone(),
                    page: mesh.instances[j].page,
                });
            }
        }
        out
    }
}

/// One drawn instance's vertices in world space, owned while the texels are rasterised.
struct WorldInstance {
    mesh: usize,
    instance: usize,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    triangle_ids: Vec<u32>,
}
