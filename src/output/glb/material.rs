//! The light-mapped materials: `MOZ_lightmap` on the materials the light-mapped primitives
//! draw, pointing at the texture of their atlas page; copied where plain primitives draw them
//! too or where they are drawn on several pages.

use serde_json::{json, Value};

use super::plan::{LightmappedMaterial, MaterialOutput};
use super::rewrite::Rewrite;

/// The extension that attaches the light map to a material.
const MOZ_LIGHTMAP: &str = "MOZ_lightmap";

/// What names of light-map textures and of material copies add for `page`: nothing for page 0,
/// so that a one-page atlas reads as before pages existed.
pub(super) fn page_label(page: u32) -> String {
    if page == 0 {
        String::new()
    } else {
        format!(", page {page}")
    }
}

impl Rewrite<'_> {
    /// The output material for light-mapped primitives on atlas page `page` drawn with source
    /// material `material` (None: the default material), as the plan decided.
    ///
    /// # Panics
    /// When (`material`, `page`) is not one of the plan's light-mapped materials.
    pub(super) fn lightmapped_material(&self, material: Option<usize>, page: u32) -> usize {
        match self.plan.lightmapped_materials[&LightmappedMaterial { material, page }] {
            MaterialOutput::InPlace(m) | MaterialOutput::Copy(m) => m,
        }
    }

    /// Adds `MOZ_lightmap` (the page's texture, texCoord 1, the intensity) to the light-mapped
    /// materials, copying or creating them as the plan decided.
    pub(super) fn write_materials(&mut self) {
        if self.lightmap_textures.is_empty() {
            return;
        }
        let mut materials = self.source.array("materials").to_vec();
        for (&LightmappedMaterial { material, page }, &output) in &self.plan.lightmapped_materials {
            let out = match output {
                MaterialOutput::InPlace(m) => m,
                MaterialOutput::Copy(out) => {
                    debug_assert_eq!(
                        out,
                        materials.len(),
                        "copies are appended in the plan's order"
                    );
                    let label = page_label(page);
                    let copy = match material {
                        Some(m) => {
                            let mut copy = materials[m].clone();
                            if let Some(name) = copy.get("name").and_then(Value::as_str) {
                                copy["name"] = json!(format!("{name} (light-mapped{label})"));
                            }
                            copy
                        }
                        None => {
                            json!({ "name": format!("kiln light-mapped default material{label}") })
                        }
                    };
                    materials.push(copy);
                    out
                }
            };
            let lightmap = json!({
                "index": self.lightmap_textures[page as usize],
                "texCoord": 1,
                "intensity": self.lightmap_intensity,
            });
            let extensions = materials[out]
                .as_object_mut()
                .expect("materials are objects")
                .entry("extensions")
                .or_insert_with(|| json!({}));
            extensions[MOZ_LIGHTMAP] = lightmap;
        }
        if !materials.is_empty() {
            self.json["materials"] = Value::Array(materials);
        }
        let used = self
            .json
            .as_object_mut()
            .expect("the root is an object")
            .entry("extensionsUsed")
            .or_insert_with(|| json!([]));
        if let Some(list) = used
            .as_array_mut()
            .filter(|l| !l.iter().any(|e| e == MOZ_LIGHTMAP))
        {
            list.push(json!(MOZ_LIGHTMAP));
        }
    }
}
