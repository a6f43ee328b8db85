//! Surface scattering for light transport.
//!
//! A glTF material ([`Material`]) is turned, at one surface point, into one of three ideal
//! BSDFs ([`Bsdf`]): Lambertian diffuse, a smooth conductor (mirror) or a smooth dielectric.
//! glTF's continuous parameters are mapped as a stochastic mix by weight:
//!
//! - `metallic` m and `roughness` r: a mirror with reflectance = base colour, chosen with
//!   probability m·(1 − r). A fully rough metal scatters diffusely (glTF's default material,
//!   metallic 1 roughness 1, is therefore white diffuse), a polished one is a mirror; kiln has
//!   no glossy lobe in between, only this mix;
//! - `transmission` t (KHR_materials_transmission): a smooth dielectric with the material's
//!   `ior` (KHR_materials_ior, default 1.5), chosen with probability (1 − m)·t (roughness does
//!   not blur transmission);
//! - otherwise Lambertian diffuse with albedo = base colour.
//!
//! Choosing one lobe per interaction with these probabilities and weighting it by 1 is an
//! unbiased estimate of the mixture. The diffuse weight is what light maps hold irradiance
//! for.

mod fresnel;
mod texture;

pub use fresnel::{fresnel_dielectric, refract};
pub use texture::Texture;

use crate::math::{sampling, Frame, Rgb};
use glam::{Vec2, Vec3};

/// How a glTF material's alpha is used (glTF `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    Opaque,
    /// Cut-out: where alpha < cutoff the surface is absent and light passes.
    Mask {
        cutoff: f32,
    },
    /// Treated as opaque for light transport.
    Blend,
}

/// A texture reference: index into [`crate::scene::Scene::textures`]. Only TEXCOORD_0 is
/// supported for material textures.
pub type TextureId = u32;

/// A glTF material as kiln uses it for light transport.
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    /// Linear base colour factor (albedo or specular reflectance) and alpha.
    pub base_color: [f32; 4],
    pub base_color_texture: Option<TextureId>,
    /// Emitted radiance in W/(m²·sr): emissiveFactor × KHR_materials_emissive_strength.
    pub emission: Rgb,
    pub emissive_texture: Option<TextureId>,
    pub metallic: f32,
    pub roughness: f32,
    /// glTF metallicRoughness texture: roughness in G, metallic in B.
    pub metallic_roughness_texture: Option<TextureId>,
    /// KHR_materials_transmission factor in [0,1].
    pub transmission: f32,
    pub transmission_texture: Option<TextureId>,
    /// Index of refraction of the dielectric (KHR_materials_ior).
    pub ior: f32,
    /// Both faces are front faces (they receive light maps and emit).
    pub double_sided: bool,
    pub alpha_mode: AlphaMode,
}

impl Default for Material {
    /// glTF's default material: white, dielectric, rough, single-sided, opaque.
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color: [1.0; 4],
            base_color_texture: None,
            emission: Rgb::BLACK,
            emissive_texture: None,
            metallic: 1.0,
            roughness: 1.0,
            metallic_roughness_texture: None,
            transmission: 0.0,
            transmission_texture: None,
            ior: 1.5,
            double_sided: false,
            alpha_mode: AlphaMode::Opaque,
        }
    }
}

/// What a material is at one surface point, textures applied.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceMaterial {
    /// Linear base colour (albedo / reflectance).
    pub base_color: Rgb,
    pub alpha: f32,
    pub metallic: f32,
    pub roughness: f32,
    pub transmission: f32,
    pub ior: f32,
}

impl SurfaceMaterial {
    /// Probability weights of the three lobes (diffuse, mirror, dielectric); they sum to 1.
    pub fn lobe_weights(&self) -> [f32; 3] {
        let m = self.metallic.clamp(0.0, 1.0);
        let r = self.roughness.clamp(0.0, 1.0);
        let t = self.transmission.clamp(0.0, 1.0);
        let mirror = m * (1.0 - r);
        let glass = (1.0 - m) * t;
        [1.0 - mirror - glass, mirror, glass]
    }

    /// Weight of the diffuse lobe: the part of the surface that light maps describe.
    pub fn diffuse_weight(&self) -> f32 {
        self.lobe_weights()[0]
    }

    /// Diffuse reflectance of the mixture, weight × base colour: what multiplies E/π to give
    /// the outgoing diffuse radiance.
    pub fn diffuse_albedo(&self) -> Rgb {
        self.base_color * self.diffuse_weight()
    }

    /// Picks one lobe with probability equal to its weight, using `u` in [0,1).
    pub fn choose_bsdf(&self, u: f32) -> Bsdf {
        let [d, m, _] = self.lobe_weights();
        if u < d {
            Bsdf::Diffuse {
                albedo: self.base_color,
            }
        } else if u < d + m {
            Bsdf::Mirror {
                reflectance: self.base_color,
            }
        } else {
            Bsdf::Dielectric {
                ior: self.ior,
                tint: self.base_color,
            }
        }
    }
}

impl Material {
    /// The material's factors alone, textures not applied: what it is "in general", for
    /// classifying it (diffuse, mirror, glass) before any surface point is known.
    pub fn nominal(&self) -> SurfaceMaterial {
        self.at(&[], Vec2::ZERO)
    }

    /// The material at texture coordinate `uv0`; with no `textures` given, the factors alone.
    pub fn at(&self, textures: &[Texture], uv0: Vec2) -> SurfaceMaterial {
        let tex = |id: Option<TextureId>| {
            id.and_then(|i| textures.get(i as usize))
                .map(|t| t.sample(uv0))
        };
        let mut base = self.base_color;
        if let Some(t) = tex(self.base_color_texture) {
            for k in 0..4 {
                base[k] *= t[k];
            }
        }
        let (mut metallic, mut roughness) = (self.metallic, self.roughness);
        let mut transmission = self.transmission;
        if let Some(t) = tex(self.metallic_roughness_texture) {
            roughness *= t[1];
            metallic *= t[2];
        }
        if let Some(t) = tex(self.transmission_texture) {
            transmission *= t[0];
        }
        SurfaceMaterial {
            base_color: Rgb::new(base[0], base[1], base[2]),
            alpha: base[3],
            metallic,
            roughness,
            transmission,
            ior: self.ior,
        }
    }

    /// Emitted radiance (W/(m²·sr)) at texture coordinate `uv0`, from the front face.
    pub fn emission_at(&self, textures: &[Texture], uv0: Vec2) -> Rgb {
        match self.emissive_texture {
            Some(i) => {
                let t = textures[i as usize].sample(uv0);
                self.emission * Rgb::new(t[0], t[1], t[2])
            }
            None => self.emission,
        }
    }

    pub fn is_emissive(&self) -> bool {
        !self.emission.is_black()
    }

    /// Whether a face of a surface of this material is a front face for light transport (it
    /// emits, and receives light maps and photons): the face its geometric normal points out
    /// of (`normal_side`), or either face of a double-sided material.
    pub fn is_front_face(&self, normal_side: bool) -> bool {
        normal_side || self.double_sided
    }

    /// True where a MASK material is cut out at this point (light passes through).
    pub fn is_cut_out(&self, textures: &[Texture], uv0: Vec2) -> bool {
        match self.alpha_mode {
            AlphaMode::Mask { cutoff } => {
                let alpha = self.base_color[3]
                    * self
                        .base_color_texture
                        .map_or(1.0, |i| textures[i as usize].sample(uv0)[3]);
                alpha < cutoff
            }
            _ => false,
        }
    }
}

/// Whether light is being carried from the camera (radiance) or from the lights
/// (importance / photon flux); refraction scales radiance by (η_i/η_t)² but not flux.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transport {
    Radiance,
    Flux,
}

/// An ideal BSDF at one surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    /// Lambertian: f = albedo/π.
    Diffuse { albedo: Rgb },
    /// Smooth conductor: perfect reflection scaled by `reflectance`.
    Mirror { reflectance: Rgb },
    /// Smooth dielectric of index `ior` (outside is 1), exact Fresnel, refraction and total
    /// internal reflection; transmitted light is multiplied by `tint`.
    Dielectric { ior: f32, tint: Rgb },
}

/// Kind of a sampled scattering event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lobe {
    Diffuse,
    SpecularReflection,
    SpecularTransmission,
}

/// A sampled incident/outgoing direction and its Monte Carlo weight.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// The new direction (unit, world space), pointing away from the surface.
    pub wi: Vec3,
    /// f · |cos θ| / pdf: the factor the carried quantity is multiplied by.
    pub weight: Rgb,
    pub lobe: Lobe,
    /// Index of refraction on `wi`'s side over that on `wo`'s: `ior` where `wi` enters a
    /// dielectric, 1/ior where it leaves one, 1 for reflection. Under [`Transport::Radiance`]
    /// `weight` holds a factor 1/eta², which leaving the dielectric again undoes.
    pub eta: f32,
}

impl Bsdf {
    pub fn is_specular(&self) -> bool {
        !matches!(self, Bsdf::Diffuse { .. })
    }

    /// Samples a direction wi given wo (both away from the surface) and the shading normal `n`
    /// (either orientation: the side of `wo` is the side of incidence). `u` in [0,1)² and `u_lobe`
    /// in [0,1) choose the direction and, for dielectrics, reflection vs transmission.
    pub fn sample(
        &self,
        n: Vec3,
        wo: Vec3,
        u: Vec2,
        u_lobe: f32,
        transport: Transport,
    ) -> Option<BsdfSample> {
        let cos_o = n.dot(wo);
        if cos_o == 0.0 {
            return None;
        }
        // The normal on the side wo leaves from.
        let n_o = if cos_o > 0.0 { n } else { -n };
        match *self {
            Bsdf::Diffuse { albedo } => {
                let wi = Frame::from_normal(n_o).to_world(sampling::cosine_hemisphere(u));
                Some(BsdfSample {
                    wi,
                    weight: albedo,
                    lobe: Lobe::Diffuse,
                    eta: 1.0,
                })
            }
            Bsdf::Mirror { reflectance } => Some(BsdfSample {
                wi: reflect(wo, n_o),
                weight: reflectance,
                lobe: Lobe::SpecularReflection,
                eta: 1.0,
            }),
            Bsdf::Dielectric { ior, tint } => {
                // Entering when wo is on the side the normal points to.
                let eta = if cos_o > 0.0 { ior } else { 1.0 / ior };
                let cos_i = cos_o.abs();
                let f = fresnel_dielectric(cos_i, eta);
                if u_lobe < f {
                    Some(BsdfSample {
                        wi: reflect(wo, n_o),
                        weight: Rgb::WHITE,
                        lobe: Lobe::SpecularReflection,
                        eta: 1.0,
                    })
                } else {
                    let wi = refract(wo, n_o, eta)?;
                    let scale = match transport {
                        Transport::Radiance => 1.0 / (eta * eta),
                        Transport::Flux => 1.0,
                    };
                    Some(BsdfSample {
                        wi,
                        weight: tint * scale,
                        lobe: Lobe::SpecularTransmission,
                        eta,
                    })
                }
            }
        }
    }
}

/// Mirror reflection of `wo` (pointing away from the surface) about the normal `n`.
pub fn reflect(wo: Vec3, n: Vec3) -> Vec3 {
    2.0 * wo.dot(n) * n - wo
}
