//! `kiln info`: what a scene contains, in numbers a user can check.

use super::Scene;
use crate::light::Light;
use crate::math::Rgb;
use std::fmt;

/// A light as listed by `kiln info`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LightSummary {
    pub kind: &'static str,
    /// Emitted power in W (RGB); directional lights: through the scene's bounding disc.
    pub power: Rgb,
}

/// Counts of materials by how kiln treats them (see [`crate::material`]).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MaterialKinds {
    pub diffuse: usize,
    pub mirror: usize,
    pub glass: usize,
    /// Materials mixing several lobes (e.g. metallic 0.5).
    pub mixed: usize,
    pub emissive: usize,
    pub cutout: usize,
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct SceneSummary {
    pub name: String,
    pub triangles: usize,
    pub meshes: usize,
    pub primitives: usize,
    pub instances: usize,
    pub materials: usize,
    pub material_kinds: MaterialKinds,
    pub textures: usize,
    pub cameras: Vec<String>,
    /// Area lights are grouped: one entry with their count and total power.
    pub lights: Vec<LightSummary>,
    pub area_light_triangles: usize,
    /// Total emitting area in m² (per side).
    pub emissive_area: f32,
    pub bounds_min: [f32; 3],
    pub bounds_max: [f32; 3],
    pub bvh_bytes: usize,
    pub warnings: Vec<String>,
}

impl Scene {
    pub fn summary(&self) -> SceneSummary {
        let sphere = self.bounding_sphere();
        let mut lights = Vec::new();
        let mut area_power = Rgb::BLACK;
        let mut area_count = 0;
        let mut emissive_area = 0.0;
        for l in &self.lights {
            match l {
                Light::Area(a) => {
                    area_power += l.power(sphere);
                    area_count += 1;
                    emissive_area += a.area;
                }
                _ => lights.push(LightSummary {
                    kind: l.kind(),
                    power: l.power(sphere),
                }),
            }
        }
        if area_count > 0 {
            lights.push(LightSummary {
                kind: "area",
                power: area_power,
            });
        }
        let mut kinds = MaterialKinds::default();
        // The trailing default material counts only when some primitive uses it.
        let default_id = self.materials.len() as u32 - 1;
        let used_default = self.primitives.iter().any(|p| p.material == default_id);
        for (i, m) in self.materials.iter().enumerate() {
            if i as u32 == default_id && !used_default {
                continue;
            }
            let w = m.nominal().lobe_weights();
            match w.iter().filter(|&&x| x > 0.0).count() {
                1 if w[0] > 0.0 => kinds.diffuse += 1,
                1 if w[1] > 0.0 => kinds.mirror += 1,
                1 => kinds.glass += 1,
                _ => kinds.mixed += 1,
            }
            kinds.emissive += m.is_emissive() as usize;
            kinds.cutout +=
                matches!(m.alpha_mode, crate::material::AlphaMode::Mask { .. }) as usize;
        }
        let mut meshes: Vec<usize> = self.primitives.iter().map(|p| p.mesh).collect();
        meshes.sort_unstable();
        meshes.dedup();
        SceneSummary {
            name: self.name.clone(),
            triangles: self.triangles.len(),
            meshes: meshes.len(),
            primitives: self.primitives.len(),
            instances: self.instances.len(),
            materials: self.materials.len() - (!used_default) as usize,
            material_kinds: kinds,
            textures: self.textures.len(),
            cameras: self.cameras.iter().map(|c| c.name.clone()).collect(),
            lights,
            area_light_triangles: area_count,
            emissive_area,
            bounds_min: self.bounds.min.to_array(),
            bounds_max: self.bounds.max.to_array(),
            bvh_bytes: self.bvh.memory_bytes(),
            warnings: self.warnings.clone(),
        }
    }
}

impl fmt::Display for SceneSummary {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let rgb = |c: Rgb| format!("({:.4}, {:.4}, {:.4})", c.r, c.g, c.b);
        writeln!(f, "scene      {}", self.name)?;
        writeln!(
            f,
            "triangles  {} in {} meshes ({} primitives, {} instances)",
            self.triangles, self.meshes, self.primitives, self.instances
        )?;
        let k = &self.material_kinds;
        writeln!(
            f,
            "materials  {}: {} diffuse, {} mirror, {} glass, {} mixed; {} emissive, {} cut-out; {} textures",
            self.materials, k.diffuse, k.mirror, k.glass, k.mixed, k.emissive, k.cutout, self.textures
        )?;
        if self.lights.is_empty() {
            writeln!(f, "lights     none")?;
        } else {
            writeln!(f, "lights")?;
        }
        for l in &self.lights {
            if l.kind == "area" {
                writeln!(
                    f,
                    "  area         power {} W  ({} emissive triangles, {:.6} m²)",
                    rgb(l.power),
                    self.area_light_triangles,
                    self.emissive_area
                )?;
            } else {
                writeln!(f, "  {:<12} power {} W", l.kind, rgb(l.power))?;
            }
        }
        writeln!(
            f,
            "cameras    {}",
            if self.cameras.is_empty() {
                "none".into()
            } else {
                self.cameras.join(", ")
            }
        )?;
        writeln!(
            f,
            "bounds     ({:.4}, {:.4}, {:.4}) .. ({:.4}, {:.4}, {:.4}) m",
            self.bounds_min[0],
            self.bounds_min[1],
            self.bounds_min[2],
            self.bounds_max[0],
            self.bounds_max[1],
            self.bounds_max[2]
        )?;
        writeln!(
            f,
            "bvh        {:.1} MiB",
            self.bvh_bytes as f64 / (1 << 20) as f64
        )?;
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        Ok(())
    }
}
