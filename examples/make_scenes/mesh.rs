//! Indexed triangle meshes with NORMAL and TEXCOORD_0, and the shapes the scenes
//! are built from. Every builder winds its triangles counter-clockwise seen from
//! the side its normals point to; [`MeshData::check_winding`] enforces it.

use std::f32::consts::PI;

use glam::{Mat3, Mat4, Quat, Vec2, Vec3};

/// Vertex arrays of equal length plus an index list (triangles or lines).
#[derive(Clone, Debug, Default)]
pub struct MeshData {
    pub positions: Vec<Vec3>,
    /// Unit shading normals, on the front side of each face.
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub indices: Vec<u32>,
}

impl MeshData {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    fn push_vertex(&mut self, p: Vec3, n: Vec3, uv: Vec2) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        self.uvs.push(uv);
        (self.positions.len() - 1) as u32
    }

    /// Appends `other`'s vertices and (re-based) indices.
    pub fn append(&mut self, other: &MeshData) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.normals.extend_from_slice(&other.normals);
        self.uvs.extend_from_slice(&other.uvs);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// `parts` merged into one mesh.
    pub fn merged(parts: &[MeshData]) -> MeshData {
        let mut out = MeshData::default();
        for part in parts {
            out.append(part);
        }
        out
    }

    /// The mesh moved by `m`; normals go through the inverse transpose, and a
    /// mirroring `m` (negative determinant) reverses the winding to keep it
    /// counter-clockwise from the front.
    pub fn transformed(&self, m: Mat4) -> MeshData {
        let normal_matrix = Mat3::from_mat4(m).inverse().transpose();
        let mut out = MeshData {
            positions: self
                .positions
                .iter()
                .map(|&p| m.transform_point3(p))
                .collect(),
            normals: self
                .normals
                .iter()
                .map(|&n| (normal_matrix * n).normalize())
                .collect(),
            uvs: self.uvs.clone(),
            indices: self.indices.clone(),
        };
        if m.determinant() < 0.0 {
            for triangle in out.indices.chunks_mut(3) {
                triangle.swap(1, 2);
            }
        }
        out
    }

    /// The same triangles with every corner its own vertex and indices 0, 1, 2, ...
    pub fn unindexed(&self) -> MeshData {
        let mut out = MeshData::default();
        for &i in &self.indices {
            let i = i as usize;
            out.push_vertex(self.positions[i], self.normals[i], self.uvs[i]);
        }
        out.indices = (0..self.indices.len() as u32).collect();
        out
    }

    /// A planar quad through `corners` (in either order around it), wound so that
    /// its normal points along `facing`, with UVs (0,0) (1,0) (1,1) (0,1) at the
    /// corners. A slightly non-planar quad gets its Newell normal.
    pub fn quad(corners: [Vec3; 4], facing: Vec3) -> MeshData {
        let newell = newell_normal(&corners);
        let corners = if newell.dot(facing) < 0.0 {
            [corners[0], corners[3], corners[2], corners[1]]
        } else {
            corners
        };
        let n = newell_normal(&corners).normalize();
        let mut out = MeshData::default();
        let uvs = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        for (p, uv) in corners.into_iter().zip(uvs) {
            out.push_vertex(p, n, uv);
        }
        out.indices = vec![0, 1, 2, 0, 2, 3];
        out
    }

    /// One triangle through `corners`, wound to face along `facing`, with a
    /// UVs (0,0), (1,0), (0.5,1) at its corners.
    pub fn triangle(corners: [Vec3; 3], facing: Vec3) -> MeshData {
        let [a, mut b, mut c] = corners;
        if (b - a).cross(c - a).dot(facing) < 0.0 {
            std::mem::swap(&mut b, &mut c);
        }
        let n = (b - a).cross(c - a).normalize();
        let mut out = MeshData::default();
        for (p, uv) in [(a, Vec2::ZERO), (b, Vec2::X), (c, Vec2::new(0.5, 1.0))] {
            out.push_vertex(p, n, uv);
        }
        out.indices = vec![0, 1, 2];
        out
    }

    /// An axis-aligned box between `min` and `max` with outward faces.
    pub fn cuboid(min: Vec3, max: Vec3) -> MeshData {
        let centre = (min + max) * 0.5;
        let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        let (a, b) = (min, max);
        let faces = [
            [
                c(a.x, a.y, a.z),
                c(a.x, a.y, b.z),
                c(a.x, b.y, b.z),
                c(a.x, b.y, a.z),
            ],
            [
                c(b.x, a.y, a.z),
                c(b.x, b.y, a.z),
                c(b.x, b.y, b.z),
                c(b.x, a.y, b.z),
            ],
            [
                c(a.x, a.y, a.z),
                c(b.x, a.y, a.z),
                c(b.x, a.y, b.z),
                c(a.x, a.y, b.z),
            ],
            [
                c(a.x, b.y, a.z),
                c(a.x, b.y, b.z),
                c(b.x, b.y, b.z),
                c(b.x, b.y, a.z),
            ],
            [
                c(a.x, a.y, a.z),
                c(a.x, b.y, a.z),
                c(b.x, b.y, a.z),
                c(b.x, a.y, a.z),
            ],
            [
                c(a.x, a.y, b.z),
                c(b.x, a.y, b.z),
                c(b.x, b.y, b.z),
                c(a.x, b.y, b.z),
            ],
        ];
        Self::closed_quads(&faces, centre)
    }

    /// Quads of a closed convex solid around `inside`, each facing away from it.
    pub fn closed_quads(faces: &[[Vec3; 4]], inside: Vec3) -> MeshData {
        let parts: Vec<MeshData> = faces
            .iter()
            .map(|f| {
                let centroid = (f[0] + f[1] + f[2] + f[3]) * 0.25;
                MeshData::quad(*f, centroid - inside)
            })
            .collect();
        MeshData::merged(&parts)
    }

    /// A box of size `size` whose base centre sits at `base`.
    pub fn block(base: Vec3, size: Vec3) -> MeshData {
        let half = Vec3::new(size.x * 0.5, 0.0, size.z * 0.5);
        MeshData::cuboid(base - half, base + Vec3::new(half.x, size.y, half.z))
    }

    /// A planar grid of quads spanned from `origin` by `u_axis` and `v_axis`
    /// (orthogonal unit vectors) at the parameter breaks `us` x `vs` (metres
    /// along each axis, increasing), facing along `facing`. Cells for which
    /// `skip(i, j)` holds are left out (holes); vertices are shared.
    pub fn planar_grid(
        origin: Vec3,
        u_axis: Vec3,
        v_axis: Vec3,
        us: &[f32],
        vs: &[f32],
        facing: Vec3,
        skip: impl Fn(usize, usize) -> bool,
    ) -> MeshData {
        let cross = u_axis.cross(v_axis);
        let flip = cross.dot(facing) < 0.0;
        let n = if flip { -cross } else { cross }.normalize();
        let (u_len, v_len) = (us[us.len() - 1] - us[0], vs[vs.len() - 1] - vs[0]);
        let mut out = MeshData::default();
        for &v in vs {
            for &u in us {
                let uv = Vec2::new((u - us[0]) / u_len, (v - vs[0]) / v_len);
                out.push_vertex(origin + u_axis * u + v_axis * v, n, uv);
            }
        }
        let row = us.len() as u32;
        for j in 0..vs.len() - 1 {
            for i in 0..us.len() - 1 {
                if skip(i, j) {
                    continue;
                }
                let a = j as u32 * row + i as u32;
                let (b, c, d) = (a + 1, a + 1 + row, a + row);
                if flip {
                    out.indices.extend([a, c, b, a, d, c]);
                } else {
                    out.indices.extend([a, b, c, a, c, d]);
                }
            }
        }
        out
    }

    /// A UV sphere with `segments` around and `rings` from pole to pole,
    /// smooth outward normals, and single triangles at the poles.
    pub fn uv_sphere(centre: Vec3, radius: f32, segments: u32, rings: u32) -> MeshData {
        let mut out = MeshData::default();
        for i in 0..=rings {
            let theta = PI * i as f32 / rings as f32;
            for j in 0..=segments {
                let phi = 2.0 * PI * j as f32 / segments as f32;
                let n = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    -theta.sin() * phi.sin(),
                );
                let uv = Vec2::new(j as f32 / segments as f32, i as f32 / rings as f32);
                out.push_vertex(centre + n * radius, n, uv);
            }
        }
        let row = segments + 1;
        for i in 0..rings {
            for j in 0..segments {
                let a = i * row + j;
                let (b, c, d) = (a + row, a + row + 1, a + 1);
                if i != 0 {
                    out.indices.extend([a, b, d]);
                }
                if i != rings - 1 {
                    out.indices.extend([d, b, c]);
                }
            }
        }
        out
    }

    /// # Panics
    /// If a non-degenerate triangle's geometric normal (from its winding)
    /// points away from its vertex normals, naming `mesh`.
    pub fn check_winding(&self, mesh: &str) {
        for (t, tri) in self.indices.chunks(3).enumerate() {
            let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| i as usize);
            let count = self.positions.len();
            if a >= count || b >= count || c >= count {
                continue;
            }
            let [pa, pb, pc] = [a, b, c].map(|i| self.positions[i]);
            let geometric = (pb - pa).cross(pc - pa);
            if !geometric.is_finite() || geometric.length() < 1e-12 {
                continue;
            }
            let shading = self.normals[a] + self.normals[b] + self.normals[c];
            assert!(
                geometric.dot(shading) > 0.0,
                "mesh {mesh}: triangle {t} is wound against its normals"
            );
        }
    }
}

/// Newell's normal of a polygon, not normalised (its length is twice the area).
fn newell_normal(corners: &[Vec3]) -> Vec3 {
    let mut n = Vec3::ZERO;
    for (i, &p) in corners.iter().enumerate() {
        n += p.cross(corners[(i + 1) % corners.len()]);
    }
    n
}

/// The rotation that turns a node's −Z towards `forward` with its +Y as close
/// to `up` as possible (cameras, spot and directional lights look down −Z).
pub fn look_rotation(forward: Vec3, up: Vec3) -> Quat {
    let z = -forward.normalize();
    let x = up.cross(z).normalize();
    let y = z.cross(x);
    Quat::from_mat3(&Mat3::from_cols(x, y, z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newell_normal_follows_counter_clockwise_order() {
        let square = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        assert!((newell_normal(&square) - Vec3::Z * 2.0).length() < 1e-6);
    }

    #[test]
    fn look_rotation_maps_minus_z_to_forward() {
        let forward = Vec3::new(0.3, -0.5, 1.0).normalize();
        let q = look_rotation(forward, Vec3::Y);
        assert!((q * Vec3::NEG_Z - forward).length() < 1e-5);
    }

    #[test]
    fn shapes_wind_outwards() {
        MeshData::cuboid(Vec3::ZERO, Vec3::ONE).check_winding("cuboid");
        MeshData::uv_sphere(Vec3::ZERO, 1.0, 16, 8).check_winding("sphere");
        let mirrored = MeshData::cuboid(Vec3::ZERO, Vec3::ONE)
            .transformed(Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)));
        mirrored.check_winding("mirrored cuboid");
    }
}
