//! The plan: which nodes get a mesh of their own, which source meshes are kept, which
//! materials the light-mapped primitives draw and which source accessors stay live, decided
//! from the source and the primitive list before anything is written.

use std::collections::{BTreeMap, BTreeSet, HashSet};

use serde_json::Value;

use super::LightmappedPrimitive;
use crate::output::accessor::primitive_accessors;
use crate::output::source::{array, index, SourceGltf};
use crate::output::OutputError;

/// Extensions whose data this rewrite cannot carry over.
const UNSUPPORTED_EXTENSIONS: [&str; 2] = ["KHR_draco_mesh_compression", "EXT_meshopt_compression"];

/// A source material (None: the default material) as light-mapped primitives on one atlas
/// page draw it. Ordered by material, then page.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(super) struct LightmappedMaterial {
    pub(super) material: Option<usize>,
    pub(super) page: u32,
}

/// Where a [`LightmappedMaterial`] goes in the output.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum MaterialOutput {
    /// The source material itself gets `MOZ_lightmap`.
    InPlace(usize),
    /// A copy (or, for the default material, a new material) appended at this output index.
    Copy(usize),
}

/// What goes where, decided from the source and the primitive list before anything is written.
pub(super) struct Plan<'a> {
    /// Light-mapped nodes → (primitive index → its entry).
    pub(super) by_node: BTreeMap<usize, BTreeMap<usize, &'a LightmappedPrimitive>>,
    /// Source mesh index → output mesh index, for the source meshes kept as they are.
    pub(super) kept_meshes: BTreeMap<usize, usize>,
    /// Light-mapped node → its own output mesh index.
    pub(super) node_meshes: BTreeMap<usize, usize>,
    /// The output material of each source material and page drawn by light-mapped primitives,
    /// following the rules in the module doc.
    pub(super) lightmapped_materials: BTreeMap<LightmappedMaterial, MaterialOutput>,
    /// Source accessors the output still references.
    pub(super) live_accessors: HashSet<usize>,
}

impl<'a> Plan<'a> {
    /// Checks `primitives` against `source` and the number of light-map pages (see
    /// [`super::write_lightmapped_glb`] for the errors) and plans the output.
    pub(super) fn new(
        source: &SourceGltf,
        primitives: &'a [LightmappedPrimitive],
        pages: usize,
    ) -> Result<Self, OutputError> {
        for name in UNSUPPORTED_EXTENSIONS {
            if array(&source.json, "extensionsUsed")
                .iter()
                .any(|e| e.as_str() == Some(name))
            {
                return Err(source.invalid(format!(
                    "{name} is not supported: decompress the asset first"
                )));
            }
        }
        let nodes = source.array("nodes");
        let meshes = source.array("meshes");
        let mut by_node: BTreeMap<usize, BTreeMap<usize, &LightmappedPrimitive>> = BTreeMap::new();
        for entry in primitives {
            let bad = |what: String| OutputError::InvalidPrimitive {
                path: source.path.clone(),
                node: entry.node,
                mesh: entry.mesh,
                primitive: entry.primitive,
                what,
            };
            let node = nodes
                .get(entry.node)
                .ok_or_else(|| bad("no such node".into()))?;
            if index(node, "mesh") != Some(entry.mesh) {
                return Err(bad(format!(
                    "the node draws mesh {:?}",
                    index(node, "mesh")
                )));
            }
            let primitive = meshes
                .get(entry.mesh)
                .map(|m| array(m, "primitives"))
                .and_then(|p| p.get(entry.primitive))
                .ok_or_else(|| bad("no such primitive".into()))?;
            check_entry(source, primitive, entry, pages).map_err(bad)?;
            if by_node
                .entry(entry.node)
                .or_default()
                .insert(entry.primitive, entry)
                .is_some()
            {
                return Err(bad("listed twice".into()));
            }
        }

        let mut drawn_by_plain_node = vec![false; meshes.len()];
        let mut drawn = vec![false; meshes.len()];
        for (n, node) in nodes.iter().enumerate() {
            if let Some(m) = index(node, "mesh").filter(|&m| m < meshes.len()) {
                drawn[m] = true;
                drawn_by_plain_node[m] |= !by_node.contains_key(&n);
            }
        }
        let kept_meshes: BTreeMap<usize, usize> = (0..meshes.len())
            .filter(|&m| drawn_by_plain_node[m] || !drawn[m])
            .enumerate()
            .map(|(out, m)| (m, out))
            .collect();
        let node_meshes = by_node
            .keys()
            .enumerate()
            .map(|(k, &n)| (n, kept_meshes.len() + k))
            .collect();

        // Plain primitives: those of kept meshes and the unlisted ones of light-mapped nodes.
        let mut plain_materials = HashSet::new();
        let mut lightmapped = BTreeSet::new();
        let mut live_accessors = HashSet::new();
        let mut plain = |primitive: &Value| {
            plain_materials.insert(index(primitive, "material"));
            live_accessors.extend(primitive_accessors(primitive));
        };
        for &m in kept_meshes.keys() {
            array(&meshes[m], "primitives").iter().for_each(&mut plain);
        }
        for (&n, listed) in &by_node {
            let mesh = &meshes[index(&nodes[n], "mesh").expect("checked above")];
            for (p, primitive) in array(mesh, "primitives").iter().enumerate() {
                if let Some(entry) = listed.get(&p) {
                    lightmapped.insert(LightmappedMaterial {
                        material: index(primitive, "material"),
                        page: entry.page,
                    });
                } else {
                    plain(primitive);
                }
            }
        }
        for skin in source.array("skins") {
            live_accessors.extend(index(skin, "inverseBindMatrices"));
        }
        for sampler in source
            .array("animations")
            .iter()
            .flat_map(|a| array(a, "samplers"))
        {
            live_accessors.extend(index(sampler, "input"));
            live_accessors.extend(index(sampler, "output"));
        }
        for node in nodes {
            live_accessors.extend(
                instancing_accessors(node)
                    .into_iter()
                    .filter_map(|v| v.as_u64().map(|a| a as usize)),
            );
        }
        // Accessors no source primitive uses are kept: something unknown may reference them.
        let primitive_accessors_used: HashSet<usize> = meshes
            .iter()
            .flat_map(|m| array(m, "primitives"))
            .flat_map(primitive_accessors)
            .collect();
        live_accessors.extend(
            (0..source.array("accessors").len()).filter(|a| !primitive_accessors_used.contains(a)),
        );

        let lightmapped_materials = material_outputs(
            &lightmapped,
            &plain_materials,
            source.array("materials").len(),
        );
        Ok(Self {
            by_node,
            kept_meshes,
            node_meshes,
            lightmapped_materials,
            live_accessors,
        })
    }
}

/// The output of each light-mapped (material, page): a source material that no plain
/// primitive draws gets `MOZ_lightmap` in place for the first (lowest) of its pages; every
/// other pair, and the default material, gets a copy appended after the `source_count` source
/// materials, in the order of `lightmapped`.
fn material_outputs(
    lightmapped: &BTreeSet<LightmappedMaterial>,
    plain: &HashSet<Option<usize>>,
    source_count: usize,
) -> BTreeMap<LightmappedMaterial, MaterialOutput> {
    let mut copies = 0;
    let mut previous: Option<LightmappedMaterial> = None;
    let mut outputs = BTreeMap::new();
    for &key in lightmapped {
        let first_page = previous.is_none_or(|p| p.material != key.material);
        previous = Some(key);
        let output = match key.material {
            Some(m) if first_page && !plain.contains(&key.material) => MaterialOutput::InPlace(m),
            _ => {
                copies += 1;
                MaterialOutput::Copy(source_count + copies - 1)
            }
        };
        outputs.insert(key, output);
    }
    outputs
}

/// The accessor indices of a node's EXT_mesh_gpu_instancing attributes.
fn instancing_accessors(node: &Value) -> Vec<&Value> {
    node.pointer("/extensions/EXT_mesh_gpu_instancing/attributes")
        .and_then(Value::as_object)
        .map(|attributes| attributes.values().collect())
        .unwrap_or_default()
}

/// Checks one entry against its source primitive.
fn check_entry(
    source: &SourceGltf,
    primitive: &Value,
    entry: &LightmappedPrimitive,
    pages: usize,
) -> Result<(), String> {
    if entry.page as usize >= pages {
        return Err(format!(
            "light-map page {} does not exist ({pages} given)",
            entry.page
        ));
    }
    for name in UNSUPPORTED_EXTENSIONS {
        if primitive.pointer(&format!("/extensions/{name}")).is_some() {
            return Err(format!("{name} is not supported"));
        }
    }
    if entry.xref.len() != entry.uv1.len() {
        return Err(format!(
            "{} xref entries but {} uv1 entries",
            entry.xref.len(),
            entry.uv1.len()
        ));
    }
    if !entry.indices.len().is_multiple_of(3) {
        return Err(format!(
            "{} indices is not a triangle list",
            entry.indices.len()
        ));
    }
    if let Some(&i) = entry
        .indices
        .iter()
        .find(|&&i| i as usize >= entry.xref.len())
    {
        return Err(format!(
            "index {i} out of range for {} new vertices",
            entry.xref.len()
        ));
    }
    if entry.uv1.iter().flatten().any(|c| !c.is_finite()) {
        return Err("uv1 is not finite".into());
    }
    let accessors = source.array("accessors");
    let attributes = primitive.get("attributes").and_then(Value::as_object);
    let position = attributes
        .and_then(|a| a.get("POSITION"))
        .and_then(Value::as_u64)
        .ok_or("the source primitive has no POSITION")?;
    let vertex_count = accessors
        .get(position as usize)
        .and_then(|a| index(a, "count"))
        .unwrap_or(0);
    if let Some(&x) = entry.xref.iter().find(|&&x| x as usize >= vertex_count) {
        return Err(format!(
            "xref {x} out of range for {vertex_count} source vertices"
        ));
    }
    Ok(())
}
