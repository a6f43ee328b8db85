//! The light-mapped materials: `MOZ_lightmap` on the materials the light-mapped primitives
//! draw, copied where plain primitives draw them too.

use serde_json::{json, Value};

use super::rewrite::Rewrite;

/// The extension that attaches the light map to a material.
const MOZ_LIGHTMAP: &str = "MOZ_lightmap";

impl Rewrite<'_> {
    /// The output material for light-mapped primitives drawn with source material `material`
    /// (None: the default material), following the rules in the module doc.
    ///
    /// # Panics
    /// When `material` is not one of the plan's light-mapped materials.
    pub(super) fn lightmapped_material(&self, material: Option<usize>) -> usize {
        let source_count = self.source.array("materials").len();
        let mut copies = self
            .plan
            .lightmapped_materials
            .iter()
            .filter(|m| m.is_none() || self.plan.plain_materials.contains(m));
        match material {
            Some(m) if !self.plan.plain_materials.contains(&Some(m)) => m,
            _ => {
                let k = copies
                    .position(|&m| m == material)
                    .expect("a light-mapped material of the plan");
                source_count + k
            }
        }
    }

    /// Adds `MOZ_lightmap` to the light-mapped materials, copying or creating them as
    /// [`Self::lightmapped_material`] decided.
    pub(super) fn write_materials(&mut self) {
        let Some(texture) = self.lightmap_texture else {
            return;
        };
        let lightmap =
            json!({ "index": texture, "texCoord": 1, "intensity": self.lightmap_intensity });
        let mut materials = self.source.array("materials").to_vec();
        for &material in &self.plan.lightmapped_materials {
            let out = self.lightmapped_material(material);
            if out >= materials.len() {
                debug_assert_eq!(
                    out,
                    materials.len(),
                    "copies are appended in the plan's order"
                );
                let copy = match material {
                    Some(m) => {
                        let mut copy = materials[m].clone();
                        if let Some(name) = copy.get("name").and_then(Value::as_str) {
                            copy["name"] = json!(format!("{name} (light-mapped)"));
                        }
                        copy
                    }
                    None => json!({ "name": "kiln light-mapped default material" }),
                };
                materials.push(copy);
            }
            let extensions = materials[out]
                .as_object_mut()
                .expect("materials are objects")
                .entry("extensions")
                .or_insert_with(|| json!({}));
            extensions[MOZ_LIGHTMAP] = lightmap.clone();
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
