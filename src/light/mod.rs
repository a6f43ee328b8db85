//! Light sources: KHR_lights_punctual point, spot and directional lights, and emissive
//! triangles as area lights. Each light knows its emitted power (for photon emission in
//! proportion to power), how to emit a photon, and how to sample the light arriving at a
//! point (for explicit shadow rays).
//!
//! Units (DEVELOPERS.md): point/spot intensity is radiant intensity I in W/sr, directional
//! intensity is irradiance E in W/m² on a surface facing the light, emission is radiance in
//! W/(m²·sr).

use crate::geometry::{Aabb, Ray, Triangle};
use crate::material::Texture;
use crate::math::{sampling, Frame, Rgb};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Solid angle (sr) below which the spherical-triangle warp loses precision (pbrt-v4's
/// limit): smaller emitter pieces are sampled by area.
pub const MIN_SPHERICAL_SOLID_ANGLE: f32 = 3e-4;

/// A sphere that bounds the scene: directional lights emit photons from a disc this size.
#[derive(Clone, Copy, Debug)]
pub struct BoundingSphere {
    pub center: Vec3,
    pub radius: f32,
}

impl BoundingSphere {
    /// The sphere through the corners of `bounds`; the unit sphere at the origin when
    /// `bounds` is empty.
    pub fn around(bounds: &Aabb) -> BoundingSphere {
        if bounds.is_empty() {
            return BoundingSphere {
                center: Vec3::ZERO,
                radius: 1.0,
            };
        }
        BoundingSphere {
            center: (bounds.min + bounds.max) * 0.5,
            radius: ((bounds.max - bounds.min).length() * 0.5).max(1e-6),
        }
    }
}

/// An emissive triangle.
#[derive(Clone, Debug)]
pub struct AreaLight {
    /// Index of the triangle in the scene's triangle list.
    pub triangle_id: u32,
    pub triangle: Triangle,
    /// Unit normal of the emitting front face.
    pub normal: Vec3,
    pub area: f32,
    /// TEXCOORD_0 at the three corners (for emissive textures).
    pub uv0: [Vec2; 3],
    /// Emitted radiance in W/(m²·sr) before the texture.
    pub radiance: Rgb,
    pub texture: Option<u32>,
    /// Mean of the texture over the triangle (WHITE without texture), for the power.
    pub mean_texture: Rgb,
    /// Emits from both faces (doubleSided material).
    pub two_sided: bool,
}

impl AreaLight {
    /// Radiance (W/(m²·sr)) leaving the front face at barycentrics (b1, b2).
    pub fn radiance_at(&self, textures: &[Texture], b1: f32, b2: f32) -> Rgb {
        match self.texture {
            Some(t) => {
                let uv = self.uv0[0] * (1.0 - b1 - b2) + self.uv0[1] * b1 + self.uv0[2] * b2;
                let c = textures[t as usize].sample(uv);
                self.radiance * Rgb::new(c[0], c[1], c[2])
            }
            None => self.radiance,
        }
    }

    fn sides(&self) -> f32 {
        if self.two_sided {
            2.0
        } else {
            1.0
        }
    }
}

#[derive(Clone, Debug)]
pub enum Light {
    Point {
        position: Vec3,
        /// Radiant intensity in W/sr.
        intensity: Rgb,
    },
    Spot {
        position: Vec3,
        /// Unit axis the spot points along.
        direction: Vec3,
        /// Radiant intensity on the axis in W/sr.
        intensity: Rgb,
        /// cos of glTF innerConeAngle: full intensity inside.
        cos_inner: f32,
        /// cos of glTF outerConeAngle: zero outside.
        cos_outer: f32,
    },
    Directional {
        /// Unit direction the light travels in.
        direction: Vec3,
        /// Irradiance in W/m² on a surface facing the light.
        irradiance: Rgb,
    },
    Area(AreaLight),
}

/// A photon leaving a light: its ray and the flux it carries (W), for one of `n` photons the
/// light emits, before dividing by `n`.
#[derive(Clone, Copy, Debug)]
pub struct Emission {
    pub ray: Ray,
    /// Emitted flux divided by the sample's pdf (W): the light's power for uniform emission.
    pub flux: Rgb,
    /// Normal of the emitting surface (area lights), for offsetting the ray; zero otherwise.
    pub normal: Vec3,
    /// Error bound of the ray origin (area lights).
    pub origin_error: Vec3,
}

/// Light arriving at a receiving point from a punctual or directional light.
#[derive(Clone, Copy, Debug)]
pub struct IncidentSample {
    /// Unit direction from the receiver towards the light.
    pub wi: Vec3,
    /// The light's position (the shadow ray's end, exact); for directional lights a point
    /// beyond the scene.
    pub position: Vec3,
    /// Irradiance per unit receiver cosine (W/m²): the receiver's irradiance is
    /// `contribution · cos θ_receiver` when the shadow ray is clear.
    pub contribution: Rgb,
}

/// The glTF spot falloff t², with
/// t = clamp((cos − cos_outer)/(cos_inner − cos_outer), 0, 1) (KHR_lights_punctual's reference).
pub fn spot_falloff(cos_theta: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    if cos_inner - cos_outer <= 1e-6 {
        return if cos_theta >= cos_outer { 1.0 } else { 0.0 };
    }
    let t = ((cos_theta - cos_outer) / (cos_inner - cos_outer)).clamp(0.0, 1.0);
    t * t
}

impl Light {
    /// Emitted power in W. Directional lights count the flux through the disc of the scene's
    /// bounding sphere, which is what photon emission launches.
    pub fn power(&self, bounds: BoundingSphere) -> Rgb {
        match self {
            Light::Point { intensity, .. } => *intensity * (4.0 * PI),
            Light::Spot {
                intensity,
                cos_inner,
                cos_outer,
                ..
            } => {
                // ∫ falloff dω = 2π[(1 − cos_i) + (cos_i − cos_o)/3] for the t² ramp.
                *intensity * (2.0 * PI * ((1.0 - cos_inner) + (cos_inner - cos_outer) / 3.0))
            }
            Light::Directional { irradiance, .. } => {
                *irradiance * (PI * bounds.radius * bounds.radius)
            }
            Light::Area(a) => a.radiance * a.mean_texture * (PI * a.area * a.sides()),
        }
    }

    /// Emits one photon from `u` (four uniforms in [0,1)): the direction/position samples.
    pub fn sample_emission(
        &self,
        u_pos: Vec2,
        u_dir: Vec2,
        bounds: BoundingSphere,
        textures: &[Texture],
    ) -> Emission {
        let punctual = |position: Vec3, dir: Vec3, flux: Rgb| Emission {
            ray: Ray::new(position, dir),
            flux,
            normal: Vec3::ZERO,
            origin_error: Vec3::ZERO,
        };
        match self {
            Light::Point {
                position,
                intensity,
            } => punctual(
                *position,
                sampling::uniform_sphere(u_dir),
                *intensity * (4.0 * PI),
            ),
            Light::Spot {
                position,
                direction,
                intensity,
                cos_inner,
                cos_outer,
            } => {
                // Uniform in the outer cone, weighted by the falloff.
                let local = sampling::uniform_cone(u_dir, *cos_outer);
                let dir = Frame::from_normal(*direction).to_world(local);
                let weight = spot_falloff(local.z, *cos_inner, *cos_outer)
                    / sampling::uniform_cone_pdf(*cos_outer);
                punctual(*position, dir, *intensity * weight)
            }
            Light::Directional { direction, .. } => {
                let frame = Frame::from_normal(*direction);
                let d = sampling::concentric_disk(u_pos) * bounds.radius;
                let origin = bounds.center - *direction * (2.0 * bounds.radius)
                    + frame.s * d.x
                    + frame.t * d.y;
                punctual(origin, *direction, self.power(bounds))
            }
            Light::Area(a) => {
                let (b1, b2) = sampling::uniform_triangle(u_pos);
                let sp = a.triangle.surface_point(b1, b2);
                // Pick a side with the first direction uniform, then cosine about that side.
                let (n, u_x) = if a.two_sided {
                    if u_dir.x < 0.5 {
                        (a.normal, u_dir.x * 2.0)
                    } else {
                        (-a.normal, (u_dir.x - 0.5) * 2.0)
                    }
                } else {
                    (a.normal, u_dir.x)
                };
                let dir = Frame::from_normal(n)
                    .to_world(sampling::cosine_hemisphere(Vec2::new(u_x, u_dir.y)));
                // pdf = 1/(area·sides) · cos/π, so flux/pdf = L · π · area · sides.
                let flux = a.radiance_at(textures, b1, b2) * (PI * a.area * a.sides());
                Emission {
                    ray: Ray::new(sp.spawn_origin(n, dir), dir),
                    flux,
                    normal: n,
                    origin_error: sp.error,
                }
            }
        }
    }

    /// The light arriving at point `p` from this punctual or directional light (one direction
    /// each). `None` when it cannot reach `p` (outside a spot's cone), and for area lights.
    pub fn sample_incident(&self, p: Vec3, bounds: BoundingSphere) -> Option<IncidentSample> {
        match self {
            Light::Point {
                position,
                intensity,
            } => punctual_incident(p, *position, *intensity),
            Light::Spot {
                position,
                direction,
                intensity,
                cos_inner,
                cos_outer,
            } => {
                let to_p = (p - *position).normalize_or_zero();
                let falloff = spot_falloff(to_p.dot(*direction), *cos_inner, *cos_outer);
                if falloff == 0.0 {
                    return None;
                }
                punctual_incident(p, *position, *intensity * falloff)
            }
            Light::Directional {
                direction,
                irradiance,
            } => {
                let far = 2.0 * bounds.radius + (p - bounds.center).length();
                Some(IncidentSample {
                    wi: -*direction,
                    position: p - *direction * far,
                    contribution: *irradiance,
                })
            }
            // An area light has no single direction: `Scene::direct_irradiance` integrates it
            // analytically.
            Light::Area(_) => None,
        }
    }

    /// True for lights with a delta distribution in position or direction (no surface to hit).
    pub fn is_delta(&self) -> bool {
        !matches!(self, Light::Area(_))
    }

    /// Short name of the light's kind, for summaries.
    pub fn kind(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Spot { .. } => "spot",
            Light::Directional { .. } => "directional",
            Light::Area(_) => "area",
        }
    }
}

fn punctual_incident(p: Vec3, position: Vec3, intensity: Rgb) -> Option<IncidentSample> {
    let d = position - p;
    let dist2 = d.length_squared();
    if dist2 == 0.0 {
        return None;
    }
    Some(IncidentSample {
        wi: d / dist2.sqrt(),
        position,
        contribution: intensity / dist2,
    })
}
