//! Light-map atlas, texel rasterisation and dilation, through the public API.
//!
//! The scene fixtures at the top (Cornell box, brute-force ray probe) are also
//! used by `benches/atlas.rs`.

use glam::{Vec2, Vec3};
use kiln::lightmap::{
    build_atlas, dilate, rasterize, Atlas, AtlasMeshInput, AtlasSettings, InstanceGeometry,
    RayProbe, TexelLayout, DEFAULT_TEXELS_PER_UNIT,
};

/// A triangle mesh with flat or smooth per-vertex normals, in metres.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<u32>,
}

impl Mesh {
    /// Adds a planar quad (corners in order) whose normal faces `towards`
    /// (a point in front of it); vertices are not shared with other quads.
    pub fn quad(&mut self, corners: [Vec3; 4], towards: Vec3) {
        let [a, b, c, _] = corners;
        let mut n = (b - a).cross(c - a).normalize();
        let flip = n.dot(towards - a) < 0.0;
        if flip {
            n = -n;
        }
        let base = self.positions.len() as u32;
        self.positions.extend(corners);
        self.normals.extend([n; 4]);
        let tris: [u32; 6] = if flip {
            [0, 2, 1, 0, 3, 2]
        } else {
            [0, 1, 2, 0, 2, 3]
        };
        self.indices.extend(tris.iter().map(|i| base + i));
    }

    pub fn triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.indices
            .chunks_exact(3)
            .map(|t| corners(t).map(|i| self.positions[i as usize]))
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// The measured Cornell box ([`kiln_fixtures::cornell`]) in metres: the room (five faces,
/// normals into the box), the short and tall blocks (normals outwards) and the light quad
/// 0.5 mm below the ceiling (normal down).
pub fn cornell_box() -> Vec<Mesh> {
    use kiln_fixtures::cornell::{
        block_inside, quad_m, QuadMm, BACK_WALL, CEILING, FLOOR, LEFT_WALL, LIGHT, RIGHT_WALL,
        SHORT_BLOCK, TALL_BLOCK,
    };
    let walls = [FLOOR, CEILING, BACK_WALL, RIGHT_WALL, LEFT_WALL].map(|q| quad_m(&q));
    // Inside the (convex) room: the mean of its corners.
    let centre = walls.iter().flatten().sum::<Vec3>() / 20.0;
    let mut room = Mesh::default();
    for q in walls {
        room.quad(q, centre);
    }
    let block = |quads: &[QuadMm; 5]| {
        let centre = block_inside(quads);
        let mut m = Mesh::default();
        for q in quads {
            let corners = quad_m(q);
            // Outwards: away from the block's centre.
            let face = corners.iter().sum::<Vec3>() / 4.0;
            m.quad(corners, face + (face - centre));
        }
        m
    };
    let (short, tall) = (block(&SHORT_BLOCK), block(&TALL_BLOCK));
    let mut light = Mesh::default();
    // Down, towards the room's inside.
    light.quad(quad_m(&LIGHT), centre);
    vec![room, short, tall, light]
}

/// Atlas inputs for meshes drawn once each, already in world space.
pub fn single_inputs(meshes: &[Mesh]) -> Vec<AtlasMeshInput<'_>> {
    meshes
        .iter()
        .map(|m| AtlasMeshInput {
            positions: &m.positions,
            indices: &m.indices,
            instance_scales: &[1.0],
        })
        .collect()
}

/// Instance geometry for meshes drawn once each, with global triangle ids
/// numbered mesh by mesh.
pub fn single_geometry<'a>(meshes: &'a [Mesh], ids: &'a [Vec<u32>]) -> Vec<InstanceGeometry<'a>> {
    meshes
        .iter()
        .zip(ids)
        .enumerate()
        .map(|(i, (m, ids))| InstanceGeometry {
            mesh: i,
            instance: 0,
            positions: &m.positions,
            normals: &m.normals,
            triangle_ids: ids,
        })
        .collect()
}

/// Global triangle ids, numbered mesh by mesh.
pub fn triangle_ids(meshes: &[Mesh]) -> Vec<Vec<u32>> {
    let mut next = 0;
    meshes
        .iter()
        .map(|m| {
            let ids = (next..next + m.triangle_count() as u32).collect();
            next += m.triangle_count() as u32;
            ids
        })
        .collect()
}

/// The three corners of a triangle of an index list.
pub fn corners(t: &[u32]) -> [u32; 3] {
    [t[0], t[1], t[2]]
}

/// Closest hit over `triangles` by brute force (Möller–Trumbore), with the
/// winding normal, for `t` in `(0, t_max]`.
pub fn brute_force_probe(
    triangles: &[[Vec3; 3]],
    o: Vec3,
    d: Vec3,
    t_max: f32,
) -> Option<RayProbe> {
    let mut best: Option<RayProbe> = None;
    for &[a, b, c] in triangles {
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let s = o - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        let t = e2.dot(q) / det;
        if u < 0.0 || v < 0.0 || u + v > 1.0 || t <= 0.0 || t > t_max {
            continue;
        }
        if best.is_none_or(|h| t < h.t) {
            best = Some(RayProbe {
                t,
                normal: e1.cross(e2).normalize(),
            });
        }
    }
    best
}

fn no_hit(_: Vec3, _: Vec3, _: f32) -> Option<RayProbe> {
    None
}

/// A chart id per triangle of each mesh, numbered within the mesh: triangles
/// sharing an output vertex belong to one chart (seam vertices are split per
/// chart).
fn chart_ids(atlas: &Atlas) -> Vec<Vec<u32>> {
    atlas
        .meshes
        .iter()
        .map(|m| {
            let mut parent: Vec<usize> = (0..m.xref.len()).collect();
            fn find(p: &mut [usize], mut i: usize) -> usize {
                while p[i] != i {
                    p[i] = p[p[i]];
                    i = p[i];
                }
                i
            }
            for t in m.indices.chunks_exact(3) {
                for k in 1..3 {
                    let (a, b) = (
                        find(&mut parent, t[0] as usize),
                        find(&mut parent, t[k] as usize),
                    );
                    parent[a] = b;
                }
            }
            let roots: Vec<usize> = m
                .indices
                .chunks_exact(3)
                .map(|t| find(&mut parent, t[0] as usize))
                .collect();
            let mut ids = std::collections::HashMap::new();
            roots
                .iter()
                .map(|r| {
                    let n = ids.len() as u32;
                    *ids.entry(*r).or_insert(n)
                })
                .collect()
        })
        .collect()
}

/// Texels of `page` that triangle `uv` (in [0,1] UVs) covers with positive
/// area, by the separating-axis test against each texel square.
fn covered_texels(uv: [Vec2; 3], width: u32, height: u32) -> Vec<(u32, u32)> {
    let size = Vec2::new(width as f32, height as f32);
    let t = uv.map(|p| (p * size).as_dvec2());
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    if area.abs() < 1e-9 {
        return Vec::new();
    }
    let lo = t[0].min(t[1]).min(t[2]);
    let hi = t[0].max(t[1]).max(t[2]);
    let mut out = Vec::new();
    let margin = 1e-4;
    for y in (lo.y.floor().max(0.0) as u32)..(hi.y.ceil() as u32).min(height) {
        for x in (lo.x.floor().max(0.0) as u32)..(hi.x.ceil() as u32).min(width) {
            let (x0, y0) = (x as f64 + margin, y as f64 + margin);
            let (x1, y1) = (x as f64 + 1.0 - margin, y as f64 + 1.0 - margin);
            let corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)];
            // Separating axes: the triangle's edge normals (box axes are
            // covered by the bounding-box loop, shrunk by the margin).
            let separated = (0..3).any(|i| {
                let (a, b, c) = (t[i], t[(i + 1) % 3], t[(i + 2) % 3]);
                let e = b - a;
                let side = |px: f64, py: f64| e.perp_dot(glam::DVec2::new(px, py) - a);
                let s_c = side(c.x, c.y).signum();
                corners.iter().all(|&(px, py)| side(px, py) * s_c < 0.0)
            });
            let outside_box = hi.x <= x0 || lo.x >= x1 || hi.y <= y0 || lo.y >= y1;
            if !separated && !outside_box {
                out.push((x, y));
            }
        }
    }
    out
}

/// Per texel of all pages: the chart that claims it (`u32::MAX`: none).
/// Panics if two charts claim one texel.
fn chart_map(atlas: &Atlas) -> Vec<u32> {
    let (w, h) = (atlas.width, atlas.height);
    let charts = chart_ids(atlas);
    let mut map = vec![u32::MAX; (w * h * atlas.pages) as usize];
    for (mi, m) in atlas.meshes.iter().enumerate() {
        for (ii, inst) in m.instances.iter().enumerate() {
            for (t, tri) in m.indices.chunks_exact(3).enumerate() {
                // Instances of one mesh are distinct charts.
                let chart = key(mi, ii, charts[mi][t]);
                for (x, y) in covered_texels(corners(tri).map(|k| inst.uv[k as usize]), w, h) {
                    let i = ((inst.page * h + y) * w + x) as usize;
                    assert!(
                        map[i] == u32::MAX || map[i] == chart,
                        "texel ({x}, {y}) of page {} claimed by two charts",
                        inst.page
                    );
                    map[i] = chart;
                }
            }
        }
    }
    map
}

/// A unique id for chart `chart` of instance `instance` of mesh `mesh`.
fn key(mesh: usize, instance: usize, chart: u32) -> u32 {
    ((mesh as u32) << 24) ^ ((instance as u32) << 12) ^ chart
}

fn cornell_atlas() -> (Vec<Mesh>, Atlas) {
    let meshes = cornell_box();
    let atlas = build_atlas(&single_inputs(&meshes), &AtlasSettings::default()).unwrap();
    (meshes, atlas)
}

#[test]
fn default_density_gives_the_cornell_box_about_512_squared() {
    let (_, atlas) = cornell_atlas();
    assert_eq!(atlas.pages, 1);
    assert_eq!(atlas.texels_per_unit, DEFAULT_TEXELS_PER_UNIT);
    // uvunwrap shapes the page to the least area, not to a square: ask for
    // the texels of a 512² light map, and a page no side of which is far off.
    let texels = atlas.width * atlas.height;
    assert!(
        (512 * 512 * 65 / 100..=512 * 512).contains(&texels) && atlas.width.max(atlas.height) < 640,
        "{} × {}",
        atlas.width,
        atlas.height
    );
}

/// A unit cube (outward normals), for instancing.
fn unit_cube() -> Mesh {
    let mut m = Mesh::default();
    let c = Vec3::splat(0.5);
    for axis in 0..3 {
        for side in [0.0, 1.0] {
            let corner = |a: f32, b: f32| {
                let mut p = Vec3::ZERO;
                p[axis] = side;
                p[(axis + 1) % 3] = a;
                p[(axis + 2) % 3] = b;
                p
            };
            let q = [
                corner(0.0, 0.0),
                corner(1.0, 0.0),
                corner(1.0, 1.0),
                corner(0.0, 1.0),
            ];
            let face = q.iter().sum::<Vec3>() / 4.0;
            m.quad(q, face + (face - c));
        }
    }
    m
}

/// Cornell box plus a cube mesh drawn three times (scales 0.1, 0.1, 0.15).
fn cornell_and_cubes() -> (Vec<Mesh>, Vec<Vec<f32>>, Atlas) {
    let mut meshes = cornell_box();
    meshes.push(unit_cube());
    let mut scales: Vec<Vec<f32>> = vec![vec![1.0]; meshes.len() - 1];
    scales.push(vec![0.1, 0.1, 0.15]);
    let inputs: Vec<AtlasMeshInput> = meshes
        .iter()
        .zip(&scales)
        .map(|(m, s)| AtlasMeshInput {
            positions: &m.positions,
            indices: &m.indices,
            instance_scales: s,
        })
        .collect();
    let atlas = build_atlas(&inputs, &AtlasSettings::default()).unwrap();
    (meshes, scales, atlas)
}

/// Checks that no two charts claim one texel and that charts are at least
/// `gap` empty texels apart.
fn assert_charts_apart(atlas: &Atlas, gap: u32) {
    let map = chart_map(atlas);
    let (w, h) = (atlas.width as i64, atlas.height as i64);
    let r = gap as i64;
    for page in 0..atlas.pages as i64 {
        for y in 0..h {
            for x in 0..w {
                let c = map[((page * h + y) * w + x) as usize];
                if c == u32::MAX {
                    continue;
                }
                for ny in (y - r).max(0)..=(y + r).min(h - 1) {
                    for nx in (x - r).max(0)..=(x + r).min(w - 1) {
                        let d = map[((page * h + ny) * w + nx) as usize];
                        assert!(
                            d == u32::MAX || d == c,
                            "charts {c} at ({x}, {y}) and {d} at ({nx}, {ny}) of page {page} are closer than {gap} texels"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn charts_never_overlap_and_keep_their_padding() {
    let (_, _, atlas) = cornell_and_cubes();
    assert_eq!(atlas.pages, 1);
    assert_charts_apart(&atlas, 2 * atlas.padding);
}

#[test]
fn uv_area_is_proportional_to_world_area_and_uvs_lie_in_the_page() {
    let (meshes, scales, atlas) = cornell_and_cubes();
    let size = Vec2::new(atlas.width as f32, atlas.height as f32);
    for (mi, (m, out)) in meshes.iter().zip(&atlas.meshes).enumerate() {
        assert_eq!(out.indices.len(), m.indices.len());
        assert_eq!(out.instances.len(), scales[mi].len());
        for (inst, &scale) in out.instances.iter().zip(&scales[mi]) {
            for uv in &inst.uv {
                assert!((0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y));
            }
            for t in out.indices.chunks_exact(3) {
                let p = corners(t).map(|k| m.positions[out.xref[k as usize] as usize] * scale);
                let world = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
                let uv = corners(t).map(|k| inst.uv[k as usize] * size);
                let texels = 0.5 * (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
                assert!(texels > 0.0, "UV triangles keep a positive winding");
                let ratio = texels / (world * atlas.texels_per_unit.powi(2));
                assert!(
                    (0.97..1.03).contains(&ratio),
                    "mesh {mi}: density ratio {ratio}"
                );
            }
        }
    }
}

#[test]
fn zero_area_triangles_do_not_break_the_unwrap() {
    let mut m = cornell_box().swap_remove(1);
    let n = m.positions.len() as u32;
    m.positions
        .extend([Vec3::ONE, Vec3::ONE, Vec3::new(2.0, 2.0, 2.0)]);
    m.normals.extend([Vec3::Y; 3]);
    // Two coincident corners, then three collinear ones.
    m.indices.extend([n, n + 1, 0, n, n + 1, n + 2]);
    let atlas = build_atlas(&single_inputs(&[m.clone()]), &AtlasSettings::default()).unwrap();
    let out = &atlas.meshes[0];
    assert_eq!(out.indices.len(), m.indices.len());
    assert!(out.instances[0]
        .uv
        .iter()
        .all(|uv| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)));
    let ids = triangle_ids(std::slice::from_ref(&m));
    let layout = rasterize(
        &atlas,
        &single_geometry(std::slice::from_ref(&m), &ids),
        4,
        &no_hit,
        &|_| {},
    );
    assert!(layout.covered_count() > 0);
    assert!(layout
        .samples
        .iter()
        .all(|s| s.position.is_finite() && s.weight.is_finite()));
}

/// Each quad of `meshes` as a mesh of its own.
fn quads(meshes: &[Mesh]) -> Vec<Mesh> {
    meshes
        .iter()
        .flat_map(|m| {
            m.indices.chunks_exact(6).map(|q| {
                let base = q.iter().min().copied().unwrap_or(0);
                Mesh {
                    positions: m.positions[base as usize..base as usize + 4].to_vec(),
                    normals: m.normals[base as usize..base as usize + 4].to_vec(),
                    indices: q.iter().map(|i| i - base).collect(),
                }
            })
        })
        .collect()
}

#[test]
fn scenes_beyond_max_size_go_on_several_pages() {
    let meshes = quads(&cornell_box());
    let settings = AtlasSettings {
        max_size: 256,
        ..AtlasSettings::default()
    };
    let atlas = build_atlas(&single_inputs(&meshes), &settings).unwrap();
    assert!(atlas.pages > 1, "{} pages", atlas.pages);
    assert_eq!((atlas.width, atlas.height), (256, 256));
    assert_charts_apart(&atlas, 2 * atlas.padding);
    let ids = triangle_ids(&meshes);
    let layout = rasterize(&atlas, &single_geometry(&meshes, &ids), 1, &no_hit, &|_| {});
    assert_eq!(layout.texel_count(), 256 * 256 * atlas.pages as usize);
}

#[test]
fn bad_settings_are_reported() {
    let meshes = cornell_box();
    let bad = AtlasSettings {
        texels_per_unit: 0.0,
        ..AtlasSettings::default()
    };
    assert!(build_atlas(&single_inputs(&meshes), &bad).is_err());
    let no_instance = [AtlasMeshInput {
        positions: &meshes[0].positions,
        indices: &meshes[0].indices,
        instance_scales: &[],
    }];
    assert!(build_atlas(&no_instance, &AtlasSettings::default()).is_err());
}

/// A quarter cylinder of radius 0.3 m with smooth normals, `n` segments.
fn curved_wall(n: u32) -> Mesh {
    let mut m = Mesh::default();
    for i in 0..=n {
        let a = i as f32 / n as f32 * std::f32::consts::FRAC_PI_2;
        let dir = Vec3::new(a.cos(), 0.0, a.sin());
        for y in [0.0, 0.4] {
            m.positions
                .push(Vec3::new(0.1, 0.05, 0.1) + dir * 0.3 + Vec3::Y * y);
            m.normals.push(-dir);
        }
    }
    for i in 0..n {
        let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
        // Wound to face the axis, the normals' side.
        m.indices.extend([a, c, b, c, d, b]);
    }
    m
}

/// Barycentric coordinates of `p` projected onto triangle `t`.
fn barycentric(t: [Vec3; 3], p: Vec3) -> Vec3 {
    let (e1, e2, d) = (t[1] - t[0], t[2] - t[0], p - t[0]);
    let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let (d1, d2) = (d.dot(e1), d.dot(e2));
    let det = d11 * d22 - d12 * d12;
    let v = (d22 * d1 - d12 * d2) / det;
    let w = (d11 * d2 - d12 * d1) / det;
    Vec3::new(1.0 - v - w, v, w)
}

#[test]
fn samples_lie_on_their_triangles_inside_their_texels() {
    let mut meshes = cornell_box();
    meshes.push(curved_wall(12));
    let atlas = build_atlas(&single_inputs(&meshes), &AtlasSettings::default()).unwrap();
    let ids = triangle_ids(&meshes);
    let layout = rasterize(&atlas, &single_geometry(&meshes, &ids), 4, &no_hit, &|_| {});
    // Global triangle id -> (mesh, triangle).
    let owner: Vec<(usize, usize)> = meshes
        .iter()
        .enumerate()
        .flat_map(|(mi, m)| (0..m.triangle_count()).map(move |t| (mi, t)))
        .collect();
    let size = Vec2::new(atlas.width as f32, atlas.height as f32);
    let mut supersampled = 0;
    for texel in 0..layout.texel_count() {
        let samples = layout.texel_samples(texel);
        if samples.is_empty() {
            assert_eq!(layout.footprints[texel], 0.0);
            continue;
        }
        let (x, y) = (
            (texel % atlas.width as usize) as f32,
            (texel / atlas.width as usize) as f32,
        );
        let weights: f32 = samples.iter().map(|s| s.weight).sum();
        assert!((weights - 1.0).abs() < 1e-5);
        let footprint = layout.footprints[texel] * atlas.texels_per_unit;
        assert!(
            (0.97..1.03).contains(&footprint),
            "footprint {footprint} texels"
        );
        supersampled += (samples.len() > 1) as usize;
        for s in samples {
            let (mi, t) = owner[s.triangle as usize];
            let (m, out) = (&meshes[mi], &atlas.meshes[mi]);
            let k = &out.indices[3 * t..3 * t + 3];
            let input = |c: usize| out.xref[k[c] as usize] as usize;
            let tri = [0, 1, 2].map(|c| m.positions[input(c)]);
            let b = barycentric(tri, s.position);
            assert!(b.min_element() > -1e-4, "sample outside its triangle: {b}");
            let on = tri[0] * b.x + tri[1] * b.y + tri[2] * b.z;
            assert!(
                on.distance(s.position) < 1e-5,
                "sample off its triangle's plane"
            );
            let normal =
                (m.normals[input(0)] * b.x + m.normals[input(1)] * b.y + m.normals[input(2)] * b.z)
                    .normalize();
            assert!(
                normal.dot(s.normal) > 0.9999,
                "shading normal {} vs {normal}",
                s.normal
            );
            let face = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
            assert!(face.dot(s.geometric_normal) > 0.9999);
            let uv = (0..3)
                .map(|c| out.instances[0].uv[k[c] as usize] * b[c])
                .sum::<Vec2>()
                * size;
            let slack = 1e-3;
            assert!(
                uv.x >= x - slack
                    && uv.x <= x + 1.0 + slack
                    && uv.y >= y - slack
                    && uv.y <= y + 1.0 + slack,
                "sample at texel {uv} lies outside texel ({x}, {y})"
            );
        }
    }
    assert!(supersampled > 0);
}

#[test]
fn every_touched_texel_gets_samples() {
    let meshes = cornell_box();
    let atlas = build_atlas(&single_inputs(&meshes), &AtlasSettings::default()).unwrap();
    let ids = triangle_ids(&meshes);
    let layout = rasterize(&atlas, &single_geometry(&meshes, &ids), 4, &no_hit, &|_| {});
    let mut touched = vec![false; layout.texel_count()];
    let mut centre_outside = 0;
    for m in &atlas.meshes {
        let inst = &m.instances[0];
        for t in m.indices.chunks_exact(3) {
            let uv = corners(t).map(|k| inst.uv[k as usize]);
            for (x, y) in covered_texels(uv, atlas.width, atlas.height) {
                touched[layout.index(inst.page, x, y)] = true;
            }
        }
    }
    for (texel, &t) in touched.iter().enumerate() {
        if t {
            assert!(
                layout.is_covered(texel),
                "texel {texel} touched but not covered"
            );
            let centre = Vec2::new(
                (texel % atlas.width as usize) as f32 + 0.5,
                (texel / atlas.width as usize) as f32 + 0.5,
            );
            // Count texels whose centre lies outside every triangle.
            let inside_any = atlas.meshes.iter().any(|m| {
                m.indices.chunks_exact(3).any(|k| {
                    let size = Vec2::new(atlas.width as f32, atlas.height as f32);
                    let p = [0, 1, 2].map(|c| m.instances[0].uv[k[c] as usize] * size);
                    let e = [0, 1, 2].map(|i| (p[(i + 1) % 3] - p[i]).perp_dot(centre - p[i]));
                    e.iter().all(|&v| v >= 0.0)
                })
            });
            centre_outside += !inside_any as usize;
        }
    }
    assert!(centre_outside > 0, "no conservative-only texel to check");
    let extra = layout.covered_count() - touched.iter().filter(|&&t| t).count();
    assert!(
        extra * 100 <= layout.covered_count(),
        "{extra} texels covered by slivers only"
    );
}

/// An L of floor (y = 0, normal +y) and wall (x = 0, normal +x), each reaching
/// `overlap` metres behind the other, and a closed cube sunk into the floor.
fn junction_scene(overlap: f32) -> Vec<Mesh> {
    let mut floor = Mesh::default();
    floor.quad(
        [
            Vec3::new(-overlap, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(-overlap, 0.0, 1.0),
        ],
        Vec3::new(0.5, 1.0, 0.5),
    );
    let mut wall = Mesh::default();
    wall.quad(
        [
            Vec3::new(0.0, -overlap, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(0.0, -overlap, 1.0),
        ],
        Vec3::new(1.0, 0.5, 0.5),
    );
    let mut cube = unit_cube();
    for p in &mut cube.positions {
        *p = Vec3::new(0.4, -0.05, 0.4) + *p * Vec3::new(0.2, 0.09, 0.2);
    }
    vec![floor, wall, cube]
}

#[test]
fn junction_samples_stay_in_front_of_the_surfaces_they_meet() {
    let tpu = 32.0;
    let meshes = junction_scene(1.0 / tpu);
    let settings = AtlasSettings {
        texels_per_unit: tpu,
        ..AtlasSettings::default()
    };
    let atlas = build_atlas(&single_inputs(&meshes), &settings).unwrap();
    let ids = triangle_ids(&meshes);
    let geometry = single_geometry(&meshes, &ids);
    let triangles: Vec<[Vec3; 3]> = meshes.iter().flat_map(Mesh::triangles).collect();
    let probe = |o: Vec3, d: Vec3, t: f32| brute_force_probe(&triangles, o, d, t);
    let fixed = rasterize(&atlas, &geometry, 4, &probe, &|_| {});
    let naive = rasterize(&atlas, &geometry, 4, &no_hit, &|_| {});

    let (floor, wall) = (
        0..ids[0].len() as u32,
        ids[1][0]..ids[1][0] + ids[1].len() as u32,
    );
    let behind = |layout: &TexelLayout| {
        layout
            .samples
            .iter()
            .filter(|s| {
                (floor.contains(&s.triangle) && s.position.x < -1e-6)
                    || (wall.contains(&s.triangle) && s.position.y < -1e-6)
            })
            .count()
    };
    assert!(
        behind(&naive) > 0,
        "the scene has samples behind the junction"
    );
    assert_eq!(behind(&fixed), 0, "samples left behind the junction");

    let inside_cube = |p: Vec3| {
        p.x > 0.4 + 1e-6 && p.x < 0.6 - 1e-6 && p.z > 0.4 + 1e-6 && p.z < 0.6 - 1e-6 && p.y < 0.04
    };
    let floor_inside = |layout: &TexelLayout| {
        layout
            .samples
            .iter()
            .filter(|s| floor.contains(&s.triangle) && inside_cube(s.position))
            .count()
    };
    assert!(floor_inside(&naive) > 0);
    assert_eq!(
        floor_inside(&fixed),
        0,
        "floor samples left inside the cube"
    );
    // Texels wholly under the cube are left for dilation, the rest stay.
    assert!(fixed.covered_count() < naive.covered_count());
    assert!(fixed.covered_count() * 10 > naive.covered_count() * 9);
}

#[test]
fn rasterisation_is_deterministic_across_thread_counts() {
    let (meshes, scales, atlas) = cornell_and_cubes();
    let ids = triangle_ids(&meshes);
    let cube = meshes.len() - 1;
    let cube_world: Vec<Vec<Vec3>> = scales[cube]
        .iter()
        .enumerate()
        .map(|(i, &k)| {
            let offset = Vec3::new(0.1 + 0.15 * i as f32, 0.0, 0.05);
            meshes[cube]
                .positions
                .iter()
                .map(|p| *p * k + offset)
                .collect()
        })
        .collect();
    let mut geometry = single_geometry(&meshes[..cube], &ids[..cube]);
    for (i, world) in cube_world.iter().enumerate() {
        geometry.push(InstanceGeometry {
            mesh: cube,
            instance: i,
            positions: world,
            normals: &meshes[cube].normals,
            triangle_ids: &ids[cube],
        });
    }
    let triangles: Vec<[Vec3; 3]> = meshes[..cube]
        .iter()
        .flat_map(Mesh::triangles)
        .chain(cube_world.iter().flat_map(|w| {
            meshes[cube]
                .indices
                .chunks_exact(3)
                .map(move |t| [w[t[0] as usize], w[t[1] as usize], w[t[2] as usize]])
        }))
        .collect();
    let probe = |o: Vec3, d: Vec3, t: f32| brute_force_probe(&triangles, o, d, t);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let inputs: Vec<AtlasMeshInput> = meshes
                .iter()
                .zip(&scales)
                .map(|(m, s)| AtlasMeshInput {
                    positions: &m.positions,
                    indices: &m.indices,
                    instance_scales: s,
                })
                .collect();
            let a = build_atlas(&inputs, &AtlasSettings::default()).unwrap();
            let layout = rasterize(&a, &geometry, 4, &probe, &|_| {});
            (a, layout)
        })
    };
    let (a1, l1) = run(1);
    let (a3, l3) = run(3);
    assert_eq!(a1, atlas);
    assert_eq!(a1, a3);
    assert_eq!(l1, l3);
}

#[test]
fn dilation_fills_the_padding_for_bilinear_lookups() {
    let (meshes, atlas) = cornell_atlas();
    let ids = triangle_ids(&meshes);
    let layout = rasterize(&atlas, &single_geometry(&meshes, &ids), 1, &no_hit, &|_| {});
    let (w, h) = (atlas.width as usize, atlas.height as usize);
    let colour = |t: usize| [1.0 + (t % 7) as f32, 2.0, 3.0, 1.0];
    let mut pixels: Vec<[f32; 4]> = (0..layout.texel_count())
        .map(|t| {
            if layout.is_covered(t) {
                colour(t)
            } else {
                [0.0; 4]
            }
        })
        .collect();
    dilate(atlas.width, atlas.height, &mut pixels, atlas.padding);
    let reach = atlas.padding as usize;
    for (t, pixel) in pixels.iter().enumerate() {
        if layout.is_covered(t) {
            assert_eq!(*pixel, colour(t));
            continue;
        }
        assert_eq!(pixel[3], 0.0, "filled texels keep alpha 0");
        let (x, y) = (t % w, t / w);
        let near = (y.saturating_sub(reach)..(y + reach + 1).min(h)).any(|ny| {
            (x.saturating_sub(reach)..(x + reach + 1).min(w))
                .any(|nx| layout.is_covered(ny * w + nx))
        });
        if near {
            assert!(
                pixel[0] >= 1.0,
                "texel ({x}, {y}) within the padding left empty"
            );
        }
    }
    // Bilinear taps around every vertex of every triangle read filled texels.
    let size = Vec2::new(w as f32, h as f32);
    for m in &atlas.meshes {
        for t in m.indices.chunks_exact(3) {
            let p = corners(t).map(|k| m.instances[0].uv[k as usize] * size);
            let centroid = (p[0] + p[1] + p[2]) / 3.0;
            for q in p
                .iter()
                .map(|&v| v + (centroid - v) * 1e-3)
                .chain([centroid])
            {
                let base = (q - 0.5).floor();
                for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
                    let (x, y) = ((base.x + dx) as usize, (base.y + dy) as usize);
                    assert!(
                        pixels[y * w + x][0] >= 1.0,
                        "bilinear tap ({x}, {y}) is empty"
                    );
                }
            }
        }
    }
}

#[test]
fn dilation_averages_covered_neighbours_ring_by_ring() {
    let mut baked = vec![[0.0f32; 4]; 25];
    baked[12] = [4.0, 8.0, 12.0, 1.0];
    baked[13] = [2.0, 2.0, 2.0, 1.0];
    let mut pixels = baked.clone();
    dilate(5, 5, &mut pixels, 1);
    assert_eq!(pixels[7], [3.0, 5.0, 7.0, 0.0], "above both: their average");
    assert_eq!(pixels[11], [4.0, 8.0, 12.0, 0.0]);
    assert_eq!(
        pixels[0], [0.0; 4],
        "two rings out: still empty after one pass"
    );
    let mut pixels = baked.clone();
    dilate(5, 5, &mut pixels, 2);
    assert!(pixels.iter().all(|p| p[0] > 0.0));
    assert_eq!(pixels[12][3], 1.0);
}
