//! `city.glb`: the large-scene stress test. A displaced 2.4 x 2.4 km terrain
//! (flat where the city stands, hills around it) and four building meshes with
//! recessed windows, ledges and parapets, instanced by a few hundred nodes with
//! rotations about Y, uniform scales and some mirrored (negative-determinant)
//! transforms. One sun, one aerial camera.
//!
//! The stored geometry stays small (one copy per building type); the expanded
//! triangle count — what a tracer sees once instances are flattened — is over
//! a million.

use std::path::Path;

use glam::{Quat, Vec2, Vec3};
use kiln_fixtures::document::{Camera, Document, Light, Material, Node, Primitive};
use kiln_fixtures::mesh::{look_rotation, MeshData};
use kiln_fixtures::SplitMix64;

use crate::{Summary, GENERATOR};

/// Half the terrain's side, metres.
const TERRAIN_HALF: f32 = 1200.0;
const TERRAIN_CELLS: usize = 64;
/// Terrain is exactly flat (y = 0) within this max-norm distance of the centre.
const FLAT_HALF: f32 = 620.0;
const LOTS: usize = 14;
const LOT_SIZE: f32 = 80.0;

/// Terrain height, metres: zero over the city, rolling hills beyond it.
fn terrain_height(x: f32, z: f32) -> f32 {
    let d = x.abs().max(z.abs()) - FLAT_HALF;
    if d <= 0.0 {
        return 0.0;
    }
    let t = (d / 300.0).min(1.0);
    let ramp = t * t * (3.0 - 2.0 * t);
    ramp * (40.0 + 25.0 * (x / 170.0).sin() * (z / 230.0).cos() + 15.0 * ((x + z) / 90.0).sin())
}

fn terrain() -> MeshData {
    let step = 2.0 * TERRAIN_HALF / TERRAIN_CELLS as f32;
    let breaks: Vec<f32> = (0..=TERRAIN_CELLS).map(|i| i as f32 * step).collect();
    let mut grid = MeshData::planar_grid(
        Vec3::new(-TERRAIN_HALF, 0.0, -TERRAIN_HALF),
        Vec3::X,
        Vec3::Z,
        &breaks,
        &breaks,
        Vec3::Y,
        |_, _| false,
    );
    let eps = 0.5;
    for (p, n) in grid.positions.iter_mut().zip(&mut grid.normals) {
        p.y = terrain_height(p.x, p.z);
        let dx = (terrain_height(p.x + eps, p.z) - terrain_height(p.x - eps, p.z)) / (2.0 * eps);
        let dz = (terrain_height(p.x, p.z + eps) - terrain_height(p.x, p.z - eps)) / (2.0 * eps);
        *n = Vec3::new(-dx, 1.0, -dz).normalize();
    }
    grid
}

/// One building type: a rectangular block of `floors` storeys with a grid of
/// recessed windows on every facade.
struct Building {
    name: &'static str,
    /// Footprint along x and z, metres.
    width: f32,
    depth: f32,
    floors: usize,
    floor_height: f32,
    /// Windows per floor on the ±z facades and on the ±x facades.
    windows_front: usize,
    windows_side: usize,
    window_size: Vec2,
    /// A ledge ring every this many floors (0: none).
    ledge_every: usize,
    /// Flat roof with a parapet and a plant room, or a pitched roof.
    pitched: bool,
}

const RECESS: f32 = 0.25;
const LEDGE_OUT: f32 = 0.35;
const LEDGE_THICK: f32 = 0.3;
const PARAPET: f32 = 1.1;

/// A facade: wall with window holes (shared-vertex grid) plus, per window, two
/// jambs, a sill, a head and a recessed pane. Returns (wall, panes).
fn facade(
    origin: Vec3,
    u: Vec3,
    facing: Vec3,
    width: f32,
    b: &Building,
    windows: usize,
) -> (MeshData, MeshData) {
    let height = b.floors as f32 * b.floor_height;
    let spacing = (width - windows as f32 * b.window_size.x) / windows as f32;
    let mut us = vec![0.0];
    for i in 0..windows {
        let start = spacing * 0.5 + i as f32 * (spacing + b.window_size.x);
        us.extend([start, start + b.window_size.x]);
    }
    us.push(width);
    let sill = (b.floor_height - b.window_size.y) * 0.55;
    let mut vs = vec![0.0];
    for k in 0..b.floors {
        let start = k as f32 * b.floor_height + sill;
        vs.extend([start, start + b.window_size.y]);
    }
    vs.push(height);
    let wall = MeshData::planar_grid(origin, u, Vec3::Y, &us, &vs, facing, |i, j| {
        i % 2 == 1 && j % 2 == 1
    });
    let mut panes = Vec::new();
    let mut reveals = Vec::new();
    let at = |s: f32, t: f32| origin + u * s + Vec3::Y * t;
    let back = -facing * RECESS;
    for i in 0..windows {
        let (ua, ub) = (us[1 + 2 * i], us[2 + 2 * i]);
        for k in 0..b.floors {
            let (va, vb) = (vs[1 + 2 * k], vs[2 + 2 * k]);
            let [p00, p10, p11, p01] = [at(ua, va), at(ub, va), at(ub, vb), at(ua, vb)];
            reveals.push(MeshData::quad([p00, p10, p10 + back, p00 + back], Vec3::Y));
            reveals.push(MeshData::quad(
                [p01, p11, p11 + back, p01 + back],
                Vec3::NEG_Y,
            ));
            reveals.push(MeshData::quad([p00, p01, p01 + back, p00 + back], u));
            reveals.push(MeshData::quad([p10, p11, p11 + back, p10 + back], -u));
            panes.push(MeshData::quad(
                [p00 + back, p10 + back, p11 + back, p01 + back],
                facing,
            ));
        }
    }
    reveals.push(wall);
    (MeshData::merged(&reveals), MeshData::merged(&panes))
}

/// A rectangular ring between the rectangles of half extents `inner` and
/// `outer` (x, z) at height `y`, facing `facing` (±Y).
fn ring(inner: Vec2, outer: Vec2, y: f32, facing: Vec3) -> MeshData {
    let us = [0.0, outer.x - inner.x, outer.x + inner.x, 2.0 * outer.x];
    let vs = [0.0, outer.y - inner.y, outer.y + inner.y, 2.0 * outer.y];
    MeshData::planar_grid(
        Vec3::new(-outer.x, y, -outer.y),
        Vec3::X,
        Vec3::Z,
        &us,
        &vs,
        facing,
        |i, j| i == 1 && j == 1,
    )
}

/// Vertical faces around the rectangle of half extents `half`, from `y0` to
/// `y1`, facing outwards (`sign` +1) or inwards (−1).
fn band(half: Vec2, y0: f32, y1: f32, sign: f32) -> MeshData {
    let (x, z) = (half.x, half.y);
    let c = |px: f32, y: f32, pz: f32| Vec3::new(px, y, pz);
    MeshData::merged(&[
        MeshData::quad(
            [c(-x, y0, z), c(x, y0, z), c(x, y1, z), c(-x, y1, z)],
            Vec3::Z * sign,
        ),
        MeshData::quad(
            [c(-x, y0, -z), c(x, y0, -z), c(x, y1, -z), c(-x, y1, -z)],
            Vec3::NEG_Z * sign,
        ),
        MeshData::quad(
            [c(x, y0, -z), c(x, y0, z), c(x, y1, z), c(x, y1, -z)],
            Vec3::X * sign,
        ),
        MeshData::quad(
            [c(-x, y0, -z), c(-x, y0, z), c(-x, y1, z), c(-x, y1, -z)],
            Vec3::NEG_X * sign,
        ),
    ])
}

/// The building's two primitives' geometry: (walls, ledges and roof; window panes).
fn building_geometry(b: &Building) -> (MeshData, MeshData) {
    let (hx, hz) = (b.width * 0.5, b.depth * 0.5);
    let height = b.floors as f32 * b.floor_height;
    let faces = [
        (
            Vec3::new(-hx, 0.0, hz),
            Vec3::X,
            Vec3::Z,
            b.width,
            b.windows_front,
        ),
        (
            Vec3::new(hx, 0.0, -hz),
            Vec3::NEG_X,
            Vec3::NEG_Z,
            b.width,
            b.windows_front,
        ),
        (
            Vec3::new(hx, 0.0, hz),
            Vec3::NEG_Z,
            Vec3::X,
            b.depth,
            b.windows_side,
        ),
        (
            Vec3::new(-hx, 0.0, -hz),
            Vec3::Z,
            Vec3::NEG_X,
            b.depth,
            b.windows_side,
        ),
    ];
    let mut solid = Vec::new();
    let mut panes = Vec::new();
    for (origin, u, facing, width, windows) in faces {
        let (wall, pane) = facade(origin, u, facing, width, b, windows);
        solid.push(wall);
        panes.push(pane);
    }
    let half = Vec2::new(hx, hz);
    let out = half + Vec2::splat(LEDGE_OUT);
    if b.ledge_every > 0 {
        for k in (b.ledge_every..b.floors).step_by(b.ledge_every) {
            let y = k as f32 * b.floor_height - LEDGE_THICK * 0.5;
            solid.push(ring(half, out, y, Vec3::NEG_Y));
            solid.push(ring(half, out, y + LEDGE_THICK, Vec3::Y));
            solid.push(band(out, y, y + LEDGE_THICK, 1.0));
        }
    }
    if b.pitched {
        let ridge = height + 0.45 * b.depth;
        let c = Vec3::new;
        solid.push(MeshData::quad(
            [
                c(-hx, height, hz),
                c(hx, height, hz),
                c(hx, ridge, 0.0),
                c(-hx, ridge, 0.0),
            ],
            Vec3::new(0.0, 1.0, 1.0),
        ));
        solid.push(MeshData::quad(
            [
                c(-hx, height, -hz),
                c(hx, height, -hz),
                c(hx, ridge, 0.0),
                c(-hx, ridge, 0.0),
            ],
            Vec3::new(0.0, 1.0, -1.0),
        ));
        for (x, facing) in [(hx, Vec3::X), (-hx, Vec3::NEG_X)] {
            solid.push(MeshData::triangle(
                [c(x, height, -hz), c(x, height, hz), c(x, ridge, 0.0)],
                facing,
            ));
        }
    } else {
        let inner = half - Vec2::splat(0.3);
        solid.push(band(half, height, height + PARAPET, 1.0));
        solid.push(ring(inner, half, height + PARAPET, Vec3::Y));
        solid.push(band(inner, height, height + PARAPET, -1.0));
        solid.push(MeshData::planar_grid(
            Vec3::new(-inner.x, height, -inner.y),
            Vec3::X,
            Vec3::Z,
            &[0.0, 2.0 * inner.x],
            &[0.0, 2.0 * inner.y],
            Vec3::Y,
            |_, _| false,
        ));
        let plant = Vec3::new(b.width * 0.3, 3.5, b.depth * 0.3);
        solid.push(MeshData::block(Vec3::new(0.0, height, 0.0), plant));
    }
    (MeshData::merged(&solid), MeshData::merged(&panes))
}

const BUILDINGS: [Building; 4] = [
    Building {
        name: "tower",
        width: 22.0,
        depth: 22.0,
        floors: 22,
        floor_height: 3.8,
        windows_front: 6,
        windows_side: 6,
        window_size: Vec2::new(2.0, 2.2),
        ledge_every: 5,
        pitched: false,
    },
    Building {
        name: "office",
        width: 44.0,
        depth: 20.0,
        floors: 8,
        floor_height: 4.0,
        windows_front: 12,
        windows_side: 5,
        window_size: Vec2::new(2.2, 2.4),
        ledge_every: 1,
        pitched: false,
    },
    Building {
        name: "slab",
        width: 60.0,
        depth: 12.0,
        floors: 14,
        floor_height: 3.0,
        windows_front: 18,
        windows_side: 3,
        window_size: Vec2::new(1.6, 1.6),
        ledge_every: 7,
        pitched: false,
    },
    Building {
        name: "house",
        width: 10.0,
        depth: 8.0,
        floors: 2,
        floor_height: 3.0,
        windows_front: 3,
        windows_side: 2,
        window_size: Vec2::new(1.2, 1.4),
        ledge_every: 0,
        pitched: true,
    },
];

pub fn city(dir: &Path) -> std::io::Result<Summary> {
    let mut doc = Document::new(GENERATOR);
    let grass = doc.add_material(Material::diffuse("terrain_grass", [0.25, 0.33, 0.16]));
    let concrete = doc.add_material(Material::diffuse("concrete", [0.55, 0.53, 0.5]));
    let brick = doc.add_material(Material::diffuse("brick", [0.45, 0.22, 0.15]));
    let window = doc.add_material(Material::diffuse("window_dark", [0.06, 0.08, 0.1]));

    let ground = doc.add_simple_mesh("terrain", terrain(), grass);
    doc.add_root(Node::named("terrain").with_mesh(ground));

    let meshes: Vec<usize> = BUILDINGS
        .iter()
        .map(|b| {
            let (solid, panes) = building_geometry(b);
            let wall_material = if b.pitched { brick } else { concrete };
            doc.add_mesh(
                b.name,
                &[
                    Primitive::triangles(solid, wall_material),
                    Primitive::triangles(panes, window),
                ],
            )
        })
        .collect();

    let mut rng = SplitMix64::new(0x6B69_6C6E_0C17_7001);
    let mut instances = Vec::new();
    for row in 0..LOTS {
        for col in 0..LOTS {
            let centre = Vec3::new(
                (col as f32 - (LOTS as f32 - 1.0) * 0.5) * LOT_SIZE,
                0.0,
                (row as f32 - (LOTS as f32 - 1.0) * 0.5) * LOT_SIZE,
            );
            let roll = rng.next_f32();
            let kind = match roll {
                r if r < 0.25 => 0,
                r if r < 0.5 => 1,
                r if r < 0.72 => 2,
                _ => 3,
            };
            // Lot (0, 0) is always mirrored so every build has one; others at 10 %.
            let mirrored = (row == 0 && col == 0) || rng.next_f32() < 0.1;
            let spots: Vec<(Vec3, f32)> = if kind == 3 {
                [(-18.0, -18.0), (18.0, -18.0), (18.0, 18.0), (-18.0, 18.0)]
                    .into_iter()
                    .map(|(dx, dz)| (centre + Vec3::new(dx, 0.0, dz), rng.next_f32() * 360.0))
                    .collect()
            } else {
                let quarter = rng.pick(&[0.0, 1.0, 2.0, 3.0]) * 90.0;
                let jitter = if rng.next_f32() < 0.3 {
                    (rng.next_f32() - 0.5) * 16.0
                } else {
                    0.0
                };
                vec![(centre, quarter + jitter)]
            };
            let several = spots.len() > 1;
            for (k, (position, yaw_deg)) in spots.into_iter().enumerate() {
                let s = match kind {
                    0 => rng.pick(&[0.8, 1.0, 1.2]),
                    2 => rng.pick(&[0.9, 1.0]),
                    _ => rng.pick(&[0.9, 1.0, 1.1]),
                };
                let scale = if mirrored {
                    Vec3::new(-s, s, s)
                } else {
                    Vec3::splat(s)
                };
                let mut name = format!("{}_{row:02}_{col:02}", BUILDINGS[kind].name);
                if several {
                    name.push(char::from(b'a' + k as u8));
                }
                if mirrored {
                    name.push_str("_mirrored");
                }
                instances.push(
                    doc.add_node(Node::named(&name).with_mesh(meshes[kind]).with_trs(
                        position,
                        Quat::from_rotation_y(yaw_deg.to_radians()),
                        scale,
                    )),
                );
            }
        }
    }
    doc.add_root(Node::named("buildings").with_children(instances));

    let sun = doc.add_light(Light::Directional {
        name: "sun".into(),
        color: [1.0, 0.95, 0.88],
        intensity: 5.0,
    });
    doc.add_root(Node::named("sun").with_light(sun).with_trs(
        Vec3::new(800.0, 1000.0, 500.0),
        look_rotation(Vec3::new(-0.5, -0.7, -0.35), Vec3::Y),
        Vec3::ONE,
    ));
    let eye = Vec3::new(-700.0, 320.0, 700.0);
    let camera = doc.add_camera(Camera {
        name: "camera".into(),
        yfov: 45f32.to_radians(),
        aspect_ratio: Some(16.0 / 9.0),
        znear: 1.0,
        zfar: Some(6000.0),
    });
    doc.add_root(Node::named("camera").with_camera(camera).with_trs(
        eye,
        look_rotation(Vec3::new(0.0, 30.0, 0.0) - eye, Vec3::Y),
        Vec3::ONE,
    ));
    doc.write_glb(dir, "city")?;
    Ok(Summary::of("city", &doc))
}
