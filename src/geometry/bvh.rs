//! The bounding volume hierarchy: obvhs builds a binary tree (PLOC, reinsertion, leaf
//! collapse), which is flattened into four-wide nodes with full-precision child boxes and
//! leaves of four-triangle packets stored structure-of-arrays in leaf order. Traversal is
//! our own: one ray against four child boxes or four triangles per step (SSE2 through glam's
//! `Vec4` on x86_64, scalar lanes elsewhere), children visited nearest first.
//!
//! Unlike obvhs's CWBVH traversal, which clamps every child box's entry distance to a fixed
//! 1e-4 and so loses hits closer than that, box entry is clamped at 0 and the far distance
//! is widened by `1 + 2γ(3)` (Ize, "Robust BVH Ray Traversal", 2013): every triangle hit at
//! 0 < t < t_max is found, in any scene units. Self-intersection is the job of the spawned
//! ray's origin offset (see `SurfacePosition`), not of a minimum distance.

use glam::{Vec3, Vec4};
use obvhs::{
    bvh2::{leaf_collapser::collapse, reinsertion::ReinsertionOptimizer, Bvh2},
    ploc::{PlocBuilder, PlocSearchDistance, SortPrecision},
};
use rayon::prelude::*;

use super::aabb::Aabb;
use super::lanes::V3;
use super::ray::Ray;
use super::surface::gamma;
use super::triangle::{
    moller_trumbore, PreparedTriangle, Triangle, TriangleHit, EDGE_SLACK, T_MAX_WIDENING,
};

/// The closest intersection: distance along the ray, triangle index into the slice the BVH
/// was built from, barycentrics of v1 and v2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the ray (scene units).
    pub t: f32,
    /// Index of the triangle in the slice given to [`Bvh::build`].
    pub triangle: u32,
    /// Weight of v1.
    pub b1: f32,
    /// Weight of v2.
    pub b2: f32,
}

/// Most triangles a leaf may hold (so at most two packets of four).
const MAX_LEAF_TRIANGLES: u32 = 8;
/// Triangle count above which the build spends less on reinsertion, to build a million
/// triangles in about a second on two cores.
const LARGE_SCENE: usize = 1 << 18;
/// Bit set in a child reference that names a leaf.
const LEAF_BIT: u32 = 1 << 31;
/// Bits of a leaf reference holding its packet count.
const LEAF_COUNT_BITS: u32 = 4;
/// Entries in the traversal stack kept on the call stack; deeper trees (only degenerate
/// scenes make them) use one on the heap.
const STACK_SIZE: usize = 128;

/// Four child boxes of an inner node, structure-of-arrays, and what each child is.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct Node4 {
    /// Slab planes of the four children: min x, max x, min y, max y, min z, max z.
    /// An empty slot has min = +∞ and max = −∞, which no ray enters.
    planes: [Vec4; 6],
    /// Inner node index, or `LEAF_BIT | first packet << LEAF_COUNT_BITS | packet count`.
    children: [u32; 4],
}

/// Four triangles prepared for Möller–Trumbore, structure-of-arrays. Unused lanes hold a
/// zero normal, which no ray hits.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(16))]
struct Triangle4 {
    v0: V3<Vec4>,
    e01: V3<Vec4>,
    e02: V3<Vec4>,
    n: V3<Vec4>,
    /// Input index of each lane's triangle.
    ids: [u32; 4],
}

/// A bounding volume hierarchy over a triangle soup: closest-hit and occlusion queries.
pub struct Bvh {
    nodes: Vec<Node4>,
    packets: Vec<Triangle4>,
    /// Reference of the root (a node or a leaf); `None` when nothing can be hit.
    root: Option<u32>,
    /// Traversal stack entries a query can need: three siblings per level.
    stack_size: usize,
    triangle_count: usize,
    bounds: Aabb,
}

impl Bvh {
    /// Builds over all triangles (degenerate ones are allowed and never hit). Parallel with
    /// rayon. Empty input gives an empty BVH that never hits.
    pub fn build(triangles: &[Triangle]) -> Bvh {
        let prepared: Vec<PreparedTriangle> =
            triangles.par_iter().map(PreparedTriangle::new).collect();
        let hittable: Vec<u32> = (0..triangles.len() as u32)
            .into_par_iter()
            .filter(|&i| prepared[i as usize].is_hittable())
            .collect();
        let boxes: Vec<obvhs::aabb::Aabb> = hittable
            .par_iter()
            .map(|&i| {
                let t = &triangles[i as usize];
                obvhs::aabb::Aabb::new(
                    t.v0.min(t.v1).min(t.v2).into(),
                    t.v0.max(t.v1).max(t.v2).into(),
                )
            })
            .collect();
        let bounds = boxes.iter().fold(Aabb::EMPTY, |b, a| Aabb {
            min: b.min.min(a.min.into()),
            max: b.max.max(a.max.into()),
        });
        // The edge slack lets a hit stray outside the triangle by up to 2 · EDGE_SLACK of
        // its extent on each axis (barycentrics down to −EDGE_SLACK); the tree's boxes must
        // hold those hits too.
        let boxes: Vec<obvhs::aabb::Aabb> = boxes
            .into_par_iter()
            .map(|b| {
                let pad = (b.max - b.min) * (4.0 * EDGE_SLACK);
                obvhs::aabb::Aabb::new(b.min - pad, b.max + pad)
            })
            .collect();
        let mut bvh = Bvh {
            nodes: Vec::new(),
            packets: Vec::new(),
            root: None,
            stack_size: 0,
            triangle_count: triangles.len(),
            bounds,
        };
        if hittable.is_empty() {
            return bvh;
        }
        let bvh2 = build_bvh2(&boxes);
        let mut flattener = Flattener {
            bvh2: &bvh2,
            prepared: &prepared,
            hittable: &hittable,
            nodes: &mut bvh.nodes,
            packets: &mut bvh.packets,
            max_depth: 0,
        };
        bvh.root = Some(flattener.flatten());
        bvh.stack_size = 3 * flattener.max_depth + 1;
        bvh
    }

    /// Number of triangles it was built from, degenerate ones included.
    pub fn triangle_count(&self) -> usize {
        self.triangle_count
    }

    /// Closest hit with 0 < t < t_max (t_max may be f32::INFINITY). Both faces are hit (no culling).
    pub fn closest_hit(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        if self.stack_size <= STACK_SIZE {
            self.traverse::<false>(ray, t_max, &mut [(0, 0.0); STACK_SIZE])
        } else {
            self.traverse::<false>(ray, t_max, &mut vec![(0, 0.0); self.stack_size])
        }
    }

    /// True if anything is hit with 0 < t < t_max.
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        if self.stack_size <= STACK_SIZE {
            self.traverse::<true>(ray, t_max, &mut [(0, 0.0); STACK_SIZE])
        } else {
            self.traverse::<true>(ray, t_max, &mut vec![(0, 0.0); self.stack_size])
        }
        .is_some()
    }

    /// Bytes of memory the BVH holds (for reports).
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Bvh>()
            + self.nodes.capacity() * std::mem::size_of::<Node4>()
            + self.packets.capacity() * std::mem::size_of::<Triangle4>()
    }

    /// World bounds of the hittable triangles; [`Aabb::EMPTY`] when there are none.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Depth-first traversal, nearest child first. With `ANY` it stops at the first hit
    /// (whose fields are then meaningless: only `Some` counts). `stack` holds
    /// (reference, entry distance) of subtrees still to visit.
    #[inline(always)]
    fn traverse<const ANY: bool>(
        &self,
        ray: &Ray,
        t_max: f32,
        stack: &mut [(u32, f32)],
    ) -> Option<Hit> {
        let mut cur = self.root?;
        let r = PreparedRay::new(ray);
        let mut best = BestHit::new(t_max);
        let mut sp = 0usize;
        loop {
            let descend = if cur & LEAF_BIT == 0 {
                let node = &self.nodes[cur as usize];
                let (mut mask, t_near) = r.intersect_node(node, best.t);
                if mask != 0 {
                    let near = t_near.to_array();
                    let c0 = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if mask == 0 {
                        cur = node.children[c0];
                    } else {
                        let c1 = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        if ANY {
                            // Any hit ends an occlusion query: order does not pay.
                            stack[sp] = (node.children[c1], 0.0);
                            sp += 1;
                            while mask != 0 {
                                let c = mask.trailing_zeros() as usize;
                                mask &= mask - 1;
                                stack[sp] = (node.children[c], 0.0);
                                sp += 1;
                            }
                            cur = node.children[c0];
                        } else if mask == 0 {
                            let (a, b) = if near[c0] <= near[c1] {
                                (c0, c1)
                            } else {
                                (c1, c0)
                            };
                            stack[sp] = (node.children[b], near[b]);
                            sp += 1;
                            cur = node.children[a];
                        } else {
                            // Three or four children: push all, sort them farthest first
                            // and take the nearest back off the top.
                            let base = sp;
                            stack[sp] = (node.children[c0], near[c0]);
                            stack[sp + 1] = (node.children[c1], near[c1]);
                            sp += 2;
                            while mask != 0 {
                                let c = mask.trailing_zeros() as usize;
                                mask &= mask - 1;
                                stack[sp] = (node.children[c], near[c]);
                                sp += 1;
                            }
                            sort_far_first(&mut stack[base..sp]);
                            sp -= 1;
                            cur = stack[sp].0;
                        }
                    }
                    true
                } else {
                    false
                }
            } else {
                if self.intersect_leaf::<ANY>(cur, &r, &mut best) && ANY {
                    break;
                }
                false
            };
            if descend {
                continue;
            }
            // Pop the next subtree that may still hold a closer hit.
            loop {
                if sp == 0 {
                    return best.into_hit(&self.packets);
                }
                sp -= 1;
                let (next, near) = stack[sp];
                if near <= best.t * FAR_WIDENING {
                    cur = next;
                    break;
                }
            }
        }
        best.into_hit(&self.packets)
    }

    /// Tests the packets of leaf `leaf` and records a closer hit in `best`; true if one was found.
    #[inline(always)]
    fn intersect_leaf<const ANY: bool>(
        &self,
        leaf: u32,
        r: &PreparedRay,
        best: &mut BestHit,
    ) -> bool {
        let first = ((leaf & !LEAF_BIT) >> LEAF_COUNT_BITS) as usize;
        let count = (leaf & ((1 << LEAF_COUNT_BITS) - 1)) as usize;
        let mut found = false;
        for (i, p) in self.packets[first..first + count].iter().enumerate() {
            let q = moller_trumbore(p.v0, p.e01, p.e02, p.n, r.org, r.dir);
            let slack = q.abs_den * Vec4::splat(EDGE_SLACK);
            let t_max = Vec4::splat(best.t);
            let t_max_widened = Vec4::splat(best.t * T_MAX_WIDENING);
            let inside = q.abs_den.cmpgt(Vec4::ZERO)
                & q.u.cmpge(-slack)
                & q.v.cmpge(-slack)
                & (q.u + q.v).cmple(q.abs_den + slack)
                & q.t_num.cmpgt(Vec4::ZERO)
                & q.t_num.cmplt(q.abs_den * t_max_widened);
            if !inside.any() {
                continue;
            }
            let t = q.t_num / q.abs_den;
            let valid = inside & t.cmpgt(Vec4::ZERO) & t.cmplt(t_max);
            if !valid.any() {
                continue;
            }
            if ANY {
                // Some lane is hit in (0, t_max): no need to say which.
                best.packet = (first + i) as u32;
                return true;
            }
            let t = Vec4::select(valid, t, Vec4::INFINITY);
            let t_hit = t.min_element();
            let lane = (t.cmpeq(Vec4::splat(t_hit)) & valid)
                .bitmask()
                .trailing_zeros() as usize;
            *best = BestHit {
                t: t_hit,
                packet: (first + i) as u32,
                lane: lane as u32,
                u: q.u[lane],
                v: q.v[lane],
                abs_den: q.abs_den[lane],
            };
            found = true;
        }
        found
    }
}

/// Sorts a few stack entries so the nearest ends on top (last).
#[inline(always)]
fn sort_far_first(entries: &mut [(u32, f32)]) {
    for i in 1..entries.len() {
        let mut j = i;
        while j > 0 && entries[j - 1].1 < entries[j].1 {
            entries.swap(j - 1, j);
            j -= 1;
        }
    }
}

/// The closest hit so far: distance and where to find the triangle and its barycentrics.
struct BestHit {
    /// Distance of the hit, or the query's t_max while there is none.
    t: f32,
    packet: u32,
    lane: u32,
    /// Scaled barycentrics and |det| of the Möller–Trumbore test; divided out at the end.
    u: f32,
    v: f32,
    abs_den: f32,
}

impl BestHit {
    fn new(t_max: f32) -> BestHit {
        BestHit {
            t: t_max,
            packet: u32::MAX,
            lane: 0,
            u: 0.0,
            v: 0.0,
            abs_den: 0.0,
        }
    }

    #[inline(always)]
    fn into_hit(self, packets: &[Triangle4]) -> Option<Hit> {
        let packet = packets.get(self.packet as usize)?;
        let h = TriangleHit::new(self.t, self.u, self.v, self.abs_den);
        Some(Hit {
            t: h.t,
            triangle: packet.ids[self.lane as usize],
            b1: h.b1,
            b2: h.b2,
        })
    }
}

/// A ray set up for four-wide tests: origin and direction in all lanes, reciprocal
/// direction, and which slab plane of each axis it enters first.
struct PreparedRay {
    org: V3<Vec4>,
    dir: V3<Vec4>,
    inv_dir: V3<Vec4>,
    /// Index into `Node4::planes` of the entry plane per axis; the exit plane is `near ^ 1`.
    near: [usize; 3],
}

/// Far box distances (and t_max, against which boxes are culled) are scaled by this to cover
/// the rounding of the slab test (Ize 2013).
const FAR_WIDENING: f32 = 1.0 + 2.0 * gamma(3);

impl PreparedRay {
    fn new(ray: &Ray) -> PreparedRay {
        // A zero direction component would give 0 · ∞ = NaN in the slab test; a tiny one
        // gives a huge but finite reciprocal with the same sign.
        let safe_inv = |d: f32| {
            let tiny = 1e-30f32;
            1.0 / if d.abs() < tiny { tiny.copysign(d) } else { d }
        };
        let inv = Vec3::new(
            safe_inv(ray.dir.x),
            safe_inv(ray.dir.y),
            safe_inv(ray.dir.z),
        );
        let side = |d: f32| usize::from(d < 0.0);
        PreparedRay {
            org: V3::splat(ray.origin),
            dir: V3::splat(ray.dir),
            inv_dir: V3::splat(inv),
            near: [side(inv.x), 2 + side(inv.y), 4 + side(inv.z)],
        }
    }

    /// Slab test against the four children of `node` over 0 ≤ t ≤ t_max: the mask of
    /// children entered and their entry distances.
    #[inline(always)]
    fn intersect_node(&self, node: &Node4, t_max: f32) -> (u32, Vec4) {
        let p = &node.planes;
        let [nx, ny, nz] = self.near;
        let tx0 = (p[nx] - self.org.x) * self.inv_dir.x;
        let ty0 = (p[ny] - self.org.y) * self.inv_dir.y;
        let tz0 = (p[nz] - self.org.z) * self.inv_dir.z;
        let tx1 = (p[nx ^ 1] - self.org.x) * self.inv_dir.x;
        let ty1 = (p[ny ^ 1] - self.org.y) * self.inv_dir.y;
        let tz1 = (p[nz ^ 1] - self.org.z) * self.inv_dir.z;
        let t_near = tx0.max(ty0).max(tz0).max(Vec4::ZERO);
        // Widened after clamping to t_max as well: a triangle lying in a box face may be
        // hit a few ulps before that face's computed distance.
        let t_far = tx1.min(ty1).min(tz1).min(Vec4::splat(t_max)) * Vec4::splat(FAR_WIDENING);
        (t_near.cmple(t_far).bitmask(), t_near)
    }
}

/// obvhs's binary tree over the (padded) triangle boxes, with leaves of up to
/// `MAX_LEAF_TRIANGLES`.
///
/// The padding also keeps boxes of neighbouring axis-aligned triangles from touching
/// exactly, which measured here makes a 4× faster tree on axis-aligned interiors.
fn build_bvh2(boxes: &[obvhs::aabb::Aabb]) -> Bvh2 {
    let mut bvh2 = PlocBuilder::with_capacity(boxes.len()).build(
        PlocSearchDistance::Medium,
        boxes,
        (0..boxes.len() as u32).collect(),
        SortPrecision::U64,
        3,
    );
    // Reinsertion is the costly part of the build and gains 10-30% in ray speed; spend
    // more of it where the scene is small enough for it to stay cheap.
    let (before, after) = if boxes.len() <= LARGE_SCENE {
        (0.3, 0.3)
    } else {
        (0.05, 0.1)
    };
    let mut reinsertion = ReinsertionOptimizer::default();
    reinsertion.run(&mut bvh2, before, None);
    collapse(&mut bvh2, MAX_LEAF_TRIANGLES, 3.0);
    reinsertion.run(&mut bvh2, after, None);
    bvh2
}

/// A binary node waiting to be flattened.
struct Pending {
    /// Index into the binary tree's nodes.
    index: usize,
    /// Four-wide node and child slot that will hold its reference; `None` for the root.
    parent: Option<(usize, usize)>,
    /// Four-wide level it lands on (the root's is 1).
    depth: usize,
}

/// Turns the binary tree into four-wide nodes and triangle packets, depth first.
struct Flattener<'a> {
    bvh2: &'a Bvh2,
    prepared: &'a [PreparedTriangle],
    /// Input index of each box given to the binary builder.
    hittable: &'a [u32],
    nodes: &'a mut Vec<Node4>,
    packets: &'a mut Vec<Triangle4>,
    /// Deepest level of four-wide nodes reached.
    max_depth: usize,
}

impl Flattener<'_> {
    /// Flattens the whole binary tree; returns the root's reference. Iterative, as the
    /// binary tree of a degenerate scene (many coincident triangles) can be thousands of
    /// levels deep.
    fn flatten(&mut self) -> u32 {
        let mut root = 0;
        // Binary nodes still to place, the root first.
        let mut todo = vec![Pending {
            index: 0,
            parent: None,
            depth: 1,
        }];
        while let Some(Pending {
            index,
            parent,
            depth,
        }) = todo.pop()
        {
            let node = &self.bvh2.nodes[index];
            let reference = if node.is_leaf() {
                self.leaf(node.first_index as usize, node.prim_count as usize)
            } else {
                self.max_depth = self.max_depth.max(depth);
                let me = self.nodes.len();
                let children = self.open_children(index);
                let mut planes = [Vec4::INFINITY, Vec4::NEG_INFINITY].repeat(3);
                for (slot, &c) in children.iter().enumerate() {
                    let b = self.bvh2.nodes[c].aabb;
                    for axis in 0..3 {
                        planes[2 * axis][slot] = b.min[axis];
                        planes[2 * axis + 1][slot] = b.max[axis];
                    }
                }
                self.nodes.push(Node4 {
                    planes: planes.try_into().expect("six planes"),
                    children: [0; 4],
                });
                // Reverse, so the first child is placed next (depth-first order).
                for (slot, &c) in children.iter().enumerate().rev() {
                    todo.push(Pending {
                        index: c,
                        parent: Some((me, slot)),
                        depth: depth + 1,
                    });
                }
                me as u32
            };
            match parent {
                Some((p, slot)) => self.nodes[p].children[slot] = reference,
                None => root = reference,
            }
        }
        root
    }

    /// Up to four binary nodes below inner node `index`: its children, opening the one of
    /// largest surface area until there are four or only leaves remain.
    fn open_children(&self, index: usize) -> Vec<usize> {
        let first = self.bvh2.nodes[index].first_index as usize;
        let mut children = vec![first, first + 1];
        while children.len() < 4 {
            let area = |i: usize| self.bvh2.nodes[i].aabb.half_area();
            let largest = children
                .iter()
                .enumerate()
                .filter(|(_, &c)| !self.bvh2.nodes[c].is_leaf())
                .max_by(|(_, &a), (_, &b)| area(a).total_cmp(&area(b)))
                .map(|(slot, _)| slot);
            let Some(slot) = largest else { break };
            let first = self.bvh2.nodes[children[slot]].first_index as usize;
            children[slot] = first;
            children.push(first + 1);
        }
        children
    }

    /// The reference of a leaf holding binary-tree primitives `first..first + count`.
    fn leaf(&mut self, first: usize, count: usize) -> u32 {
        let start = self.packets.len();
        let ids = &self.bvh2.primitive_indices[first..first + count];
        for chunk in ids.chunks(4) {
            let mut p = Triangle4 {
                ids: [u32::MAX; 4],
                ..Default::default()
            };
            for (lane, &id) in chunk.iter().enumerate() {
                let input = self.hittable[id as usize];
                let t = &self.prepared[input as usize];
                let set = |dst: &mut V3<Vec4>, src: V3<f32>| {
                    dst.x[lane] = src.x;
                    dst.y[lane] = src.y;
                    dst.z[lane] = src.z;
                };
                set(&mut p.v0, t.v0);
                set(&mut p.e01, t.e01);
                set(&mut p.e02, t.e02);
                set(&mut p.n, t.n);
                p.ids[lane] = input;
            }
            self.packets.push(p);
        }
        let packet_count = self.packets.len() - start;
        debug_assert!(packet_count > 0 && packet_count < (1 << LEAF_COUNT_BITS));
        debug_assert!(start < (1 << (31 - LEAF_COUNT_BITS)));
        LEAF_BIT | (start as u32) << LEAF_COUNT_BITS | packet_count as u32
    }
}
