//! The light-map atlas: a second UV set over every light-mapped mesh, all
//! charts packed into one shared atlas (more pages only when one would exceed
//! [`AtlasSettings::max_size`]).
//!
//! The unwrap itself is [`uvunwrap`]'s; this module fixes the texel density,
//! chooses between one growing page and several fixed-size ones, and hands out
//! one UV per output vertex *per instance*, so callers never see uvunwrap's
//! instance rectangles.
//!
//! # UV convention
//!
//! uvunwrap puts `(0, 0)` at the corner of texel row 0, column 0, with `v`
//! growing with the row. That already is glTF's convention (`v = 0` on the
//! image's top row), so UVs are passed through unchanged: texel `(x, y)` of a
//! `W × H` page covers `[x/W, (x+1)/W] × [y/H, (y+1)/H]`. Every output triangle
//! keeps a positive signed area in `(u, v)` in its index order (clockwise as
//! seen in the image).

use glam::{Vec2, Vec3};

/// Texels per metre that give the measured Cornell box (five walls of about
/// 0.55 m, two blocks and the light quad: 1.93 m², 17 charts) the texels of a
/// 512 × 512 light map. uvunwrap's own search for the highest density that
/// fits the box on one 512² page finds 302 texels/m; at 300 [`build_atlas`]
/// packs it on a page of 344 × 562 texels (193k, 74% of 512²), as uvunwrap
/// grows a page to the least area rather than to a square.
pub const DEFAULT_TEXELS_PER_UNIT: f32 = 300.0;

/// Default largest page side in texels.
pub const DEFAULT_MAX_SIZE: u32 = 4096;

/// Default empty texels around each chart (charts end up at least twice that
/// far apart).
pub const DEFAULT_PADDING: u32 = 2;

/// How the atlas is sized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AtlasSettings {
    /// Texel density in texels per metre (per world unit), the same on every
    /// mesh and instance.
    pub texels_per_unit: f32,
    /// Largest page side in texels. Everything goes on one page that grows to
    /// fit unless that page would exceed `max_size` on a side; then on as many
    /// `max_size × max_size` pages as needed, each instance on one page.
    pub max_size: u32,
    /// Empty texels around each chart, so charts are at least `2 × padding`
    /// texels apart and `padding` texels from the page edges (dilation fills
    /// this gutter). At least 1.
    pub padding: u32,
}

impl Default for AtlasSettings {
    fn default() -> Self {
        AtlasSettings {
            texels_per_unit: DEFAULT_TEXELS_PER_UNIT,
            max_size: DEFAULT_MAX_SIZE,
            padding: DEFAULT_PADDING,
        }
    }
}

/// One mesh to unwrap.
#[derive(Clone, Copy, Debug)]
pub struct AtlasMeshInput<'a> {
    /// Vertex positions in the mesh's own (local) units. For a mesh drawn
    /// once they may already be in world space, with an instance scale of 1.
    pub positions: &'a [Vec3],
    /// Three indices into `positions` per triangle.
    pub indices: &'a [u32],
    /// World scale of each instance drawing this mesh (metres per local
    /// unit), one entry per instance, at least one. The mesh is unwrapped once
    /// and every instance gets its own region of the atlas at this scale. Keep
    /// the scales of one mesh within a small range: all instances share one
    /// layout padded for the smallest.
    pub instance_scales: &'a [f32],
}

/// The unwrapped atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct Atlas {
    /// Page width in texels.
    pub width: u32,
    /// Page height in texels.
    pub height: u32,
    /// Number of pages, all `width × height`.
    pub pages: u32,
    /// Texel density used, in texels per metre.
    pub texels_per_unit: f32,
    /// Empty texels around each chart (the settings' padding).
    pub padding: u32,
    /// One per input mesh, in input order.
    pub meshes: Vec<AtlasMesh>,
}

/// An unwrapped mesh: seam vertices duplicated, the same triangles in the same
/// order as the input.
#[derive(Clone, Debug, PartialEq)]
pub struct AtlasMesh {
    /// `xref[k]`: the input vertex that output vertex `k` copies.
    pub xref: Vec<u32>,
    /// Three output vertex indices per triangle, triangle `t` being input
    /// triangle `t`.
    pub indices: Vec<u32>,
    /// One per entry of the input's `instance_scales`.
    pub instances: Vec<AtlasInstance>,
}

/// Where one instance of a mesh lies in the atlas.
#[derive(Clone, Debug, PartialEq)]
pub struct AtlasInstance {
    /// Page holding the whole instance.
    pub page: u32,
    /// Light-map UV of each output vertex in `[0, 1]` of the page, `v = 0` at
    /// the image's top row (glTF's convention): texel `(x, y)` covers
    /// `[x/W, (x+1)/W] × [y/H, (y+1)/H]`. Vertices of zero-area triangles
    /// collapse onto a UV of their chart.
    pub uv: Vec<Vec2>,
}

/// Bad input to [`build_atlas`].
#[derive(Debug, thiserror::Error)]
pub enum AtlasError {
    /// A setting is out of range.
    #[error("atlas setting {setting} must be {requirement}")]
    InvalidSetting {
        /// The setting's name.
        setting: &'static str,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A mesh has no instance scale.
    #[error("atlas mesh {mesh} has no instance (instance_scales is empty)")]
    NoInstance {
        /// Index of the mesh in the input.
        mesh: usize,
    },
    /// The unwrapper rejected the input (it names the mesh where one is at
    /// fault), or, when the atlas needs several pages, one instance does not
    /// fit a `max_size` page: lower the density or split the mesh.
    #[error("light-map unwrap failed: {0}")]
    Unwrap(#[from] uvunwrap::Error),
}

/// Unwraps all meshes into one atlas at `settings.texels_per_unit`.
///
/// Everything goes on one page, grown to the least area that holds it, while
/// that page stays within `settings.max_size` on both sides. Only otherwise
/// are `max_size × max_size` pages used, with each instance kept whole on one
/// page (a light-mapped primitive samples one texture), so there no instance
/// may exceed a page.
///
/// Meshes drawn once have their charts packed individually (densest); meshes
/// with several instances are unwrapped once and laid out as one rectangle
/// per instance. Zero-area triangles get no UV area.
pub fn build_atlas(
    meshes: &[AtlasMeshInput],
    settings: &AtlasSettings,
) -> Result<Atlas, AtlasError> {
    validate(meshes, settings)?;
    let positions: Vec<Vec<[f32; 3]>> = meshes
        .iter()
        .map(|m| m.positions.iter().map(|p| p.to_array()).collect())
        .collect();
    let options = |page_size| uvunwrap::Options {
        density: uvunwrap::Density::Fixed {
            texels_per_unit: settings.texels_per_unit,
            page_size,
        },
        padding: settings.padding,
        ..uvunwrap::Options::default()
    };

    // Surface area times density squared bounds the page area from below: skip
    // the single-page attempt when it cannot fit.
    let texels: f64 = meshes
        .iter()
        .map(|m| {
            let scale2: f64 = m.instance_scales.iter().map(|&k| (k * k) as f64).sum();
            mesh_area(m) * scale2
        })
        .sum::<f64>()
        * (settings.texels_per_unit as f64).powi(2);
    let max = settings.max_size;
    if texels <= max as f64 * max as f64 {
        let inputs: Vec<uvunwrap::MeshInput> = meshes
            .iter()
            .zip(&positions)
            .map(|(m, p)| match m.instance_scales {
                [scale] => uvunwrap::MeshInput {
                    scale: *scale,
                    ..uvunwrap::MeshInput::new(p, m.indices)
                },
                scales => uvunwrap::MeshInput {
                    instance_scales: scales,
                    ..uvunwrap::MeshInput::new(p, m.indices)
                },
            })
            .collect();
        let single = uvunwrap::generate(&inputs, &options(None))?;
        if single.width <= max && single.height <= max {
            return Ok(convert(single, settings));
        }
    }
    // Paged: every mesh as instances, so that no instance spans two pages.
    let inputs: Vec<uvunwrap::MeshInput> = meshes
        .iter()
        .zip(&positions)
        .map(|(m, p)| uvunwrap::MeshInput {
            instance_scales: m.instance_scales,
            ..uvunwrap::MeshInput::new(p, m.indices)
        })
        .collect();
    let paged = uvunwrap::generate(&inputs, &options(Some(max)))?;
    Ok(convert(paged, settings))
}

fn validate(meshes: &[AtlasMeshInput], settings: &AtlasSettings) -> Result<(), AtlasError> {
    if !(settings.texels_per_unit.is_finite() && settings.texels_per_unit > 0.0) {
        return Err(AtlasError::InvalidSetting {
            setting: "texels_per_unit",
            requirement: "finite and > 0",
        });
    }
    if settings.padding == 0 {
        return Err(AtlasError::InvalidSetting {
            setting: "padding",
            requirement: ">= 1",
        });
    }
    if settings.max_size <= 2 * settings.padding {
        return Err(AtlasError::InvalidSetting {
            setting: "max_size",
            requirement: "> 2 × padding",
        });
    }
    match meshes.iter().position(|m| m.instance_scales.is_empty()) {
        Some(mesh) => Err(AtlasError::NoInstance { mesh }),
        None => Ok(()),
    }
}

/// Surface area of a mesh in its own units squared; indices out of range are
/// left for uvunwrap to report.
fn mesh_area(m: &AtlasMeshInput) -> f64 {
    let vertex = |i: u32| m.positions.get(i as usize).copied().unwrap_or(Vec3::ZERO);
    m.indices
        .chunks_exact(3)
        .map(|t| {
            let (a, b, c) = (vertex(t[0]), vertex(t[1]), vertex(t[2]));
            0.5 * (b - a).cross(c - a).length() as f64
        })
        .filter(|a| a.is_finite())
        .sum()
}

/// uvunwrap's atlas as one UV set per instance.
fn convert(atlas: uvunwrap::Atlas, settings: &AtlasSettings) -> Atlas {
    let meshes = atlas
        .meshes
        .into_iter()
        .map(|m| {
            let xref = m.vertices.iter().map(|v| v.xref).collect();
            let instances = if m.instances.is_empty() {
                // Packed directly: on one page, so every charted vertex has it.
                let page = m.vertices.iter().find_map(|v| v.page).unwrap_or(0);
                vec![AtlasInstance {
                    page,
                    uv: m.vertices.iter().map(|v| Vec2::from(v.uv)).collect(),
                }]
            } else {
                m.instances
                    .iter()
                    .map(|rect| {
                        let (min, max) = (Vec2::from(rect.min), Vec2::from(rect.max));
                        AtlasInstance {
                            page: rect.page,
                            uv: m
                                .vertices
                                .iter()
                                .map(|v| min + Vec2::from(v.uv) * (max - min))
                                .collect(),
                        }
                    })
                    .collect()
            };
            AtlasMesh {
                xref,
                indices: m.indices,
                instances,
            }
        })
        .collect();
    Atlas {
        width: atlas.width,
        height: atlas.height,
        pages: atlas.page_count.max(1),
        texels_per_unit: settings.texels_per_unit,
        padding: settings.padding,
        meshes,
    }
}
