//! Vertex normals from faces, for meshes that carry none.

use glam::Vec3;

/// Area-weighted vertex normals (unit; zero at vertices of degenerate triangles only) of the
/// mesh `positions`, `triangles`, for primitives that have none.
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for &[a, b, c] in triangles {
        let (pa, pb, pc) = (
            positions[a as usize],
            positions[b as usize],
            positions[c as usize],
        );
        let face = (pb - pa).cross(pc - pa);
        for v in [a, b, c] {
            n[v as usize] += face;
        }
    }
    n.iter().map(|v| v.normalize_or_zero()).collect()
}
