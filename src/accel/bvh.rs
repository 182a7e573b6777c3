//! A bounding volume hierarchy built with the binned surface area heuristic, in parallel,
//! as a binary tree, then collapsed into wide nodes for traversal: eight children per node
//! where the processor has AVX (one node test is one pass of 8-lane instructions), four
//! (SSE) elsewhere. Each wide node stores its children's boxes as a structure of arrays, so
//! a step tests all of them at once and descends into the nearest hit child first.
//!
//! The hierarchy knows only boxes: the caller keeps its primitives in the order
//! [`Bvh::build`] returns and supplies the primitive test as a closure, which is
//! monomorphised into the traversal loop (no dynamic dispatch).

use super::stack::{prefetch, Stack};
use crate::geometry::simd::F4;
use crate::geometry::{gamma, Bounds3, Vec3};

/// SAH bins per axis: more for large nodes, whose splits shape the upper tree that every
/// ray walks (binning them is linear in the primitives either way), fewer for the many small
/// nodes, whose cost is the bins' own.
const N_BINS: usize = 16;
const N_BINS_LARGE: usize = 32;
/// Nodes of at least this many primitives get [`N_BINS_LARGE`] bins.
const LARGE_NODE: usize = 256;
const MAX_LEAF: usize = 8;
/// The SAH's price of one traversal step, in single triangle tests (see [`leaf_price`]).
const TRAVERSAL_COST: f32 = 0.5;
const PARALLEL_THRESHOLD: usize = 16 * 1024;
/// Past this depth splits are medians, so the depth stays below the traversal stack size
/// whatever the input.
const MAX_SAH_DEPTH: usize = 40;

/// One node: the box, and either a primitive range (leaf) or the offset of the second child.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct Node {
    min: [f32; 3],
    /// leaf: first primitive; interior: second child index minus this node's index
    offset: u32,
    max: [f32; 3],
    /// leaf: primitive count (> 0); interior: 0 in the low 16 bits, split axis above
    meta: u32,
}

impl Node {
    #[inline(always)]
    fn count(&self) -> u32 {
        self.meta & 0xffff
    }

    fn bounds(&self) -> Bounds3 {
        Bounds3 {
            min: Vec3::from_array(self.min),
            max: Vec3::from_array(self.max),
        }
    }
}

/// Traversal node: up to `W` children's boxes (structure of arrays) and their links.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct WideNode<const W: usize> {
    /// rows 0–2: the children's lower x, y, z; rows 3–5: their upper x, y, z
    b: [[f32; W]; 6],
    /// leaf child: first primitive; interior child: node index
    child: [u32; W],
    /// leaf child: primitive count (> 0); interior child: 0; empty slot: 0 with an empty box
    count: [u32; W],
}

impl<const W: usize> WideNode<W> {
    const EMPTY: Self = WideNode {
        b: [
            [f32::INFINITY; W],
            [f32::INFINITY; W],
            [f32::INFINITY; W],
            [f32::NEG_INFINITY; W],
            [f32::NEG_INFINITY; W],
            [f32::NEG_INFINITY; W],
        ],
        child: [0; W],
        count: [0; W],
    };
}

/// How many children a traversal node has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// four (SSE, every x86_64 processor)
    Four,
    /// eight (AVX; only where the processor has it)
    Eight,
}

impl Width {
    /// The widest this processor traverses: eight with AVX, else four.
    pub fn best() -> Width {
        #[cfg(target_arch = "x86_64")]
        if crate::geometry::simd::avx::available() {
            return Width::Eight;
        }
        Width::Four
    }
}

/// The traversal nodes, of one width for the whole hierarchy.
#[derive(Clone, Debug)]
enum WideNodes {
    Four(Vec<WideNode<4>>),
    /// only built where [`Width::best`] found AVX (the traversal is compiled with it)
    Eight(Vec<WideNode<8>>),
}

/// A built hierarchy: the wide nodes that traversal reads, and what statistics and tests
/// want of the binary tree they were collapsed from (which is not kept).
#[derive(Clone, Debug)]
pub struct Bvh {
    wide: WideNodes,
    bounds: Bounds3,
    binary_nodes: usize,
    depth: usize,
}

impl Default for Bvh {
    fn default() -> Self {
        Bvh {
            wide: WideNodes::Four(Vec::new()),
            bounds: Bounds3::EMPTY,
            binary_nodes: 0,
            depth: 0,
        }
    }
}

fn node_area(n: &Node) -> f32 {
    n.bounds().surface_area()
}

/// Collapses the depth-first binary tree into `W`-wide nodes: each wide node takes a binary
/// node's children and repeatedly opens the interior child of largest area until it has
/// `W`. Wide nodes are laid out depth first.
fn widen<const W: usize>(nodes: &[Node]) -> Vec<WideNode<W>> {
    let mut wide = crate::memory::with_capacity_on_huge_pages(nodes.len() / (W - 1) + 1);
    if nodes.is_empty() {
        return wide;
    }
    fn fill<const W: usize>(nodes: &[Node], root: usize, wide: &mut Vec<WideNode<W>>) -> usize {
        let slot = wide.len();
        wide.push(WideNode::EMPTY);
        let mut kids: Vec<usize> = if nodes[root].count() > 0 {
            vec![root]
        } else {
            vec![root + 1, root + nodes[root].offset as usize]
        };
        while kids.len() < W {
            let best = kids
                .iter()
                .enumerate()
                .filter(|(_, &k)| nodes[k].count() == 0)
                .max_by(|a, b| {
                    node_area(&nodes[*a.1])
                        .partial_cmp(&node_area(&nodes[*b.1]))
                        .unwrap_or(std::cmp::Ordering::Equal)
                })
                .map(|(i, _)| i);
            let Some(i) = best else { break };
            let k = kids.remove(i);
            kids.insert(i, k + nodes[k].offset as usize);
            kids.insert(i, k + 1);
        }
        let mut n = WideNode::EMPTY;
        for (j, &k) in kids.iter().enumerate() {
            let c = &nodes[k];
            for a in 0..3 {
                n.b[a][j] = c.min[a];
                n.b[3 + a][j] = c.max[a];
            }
            if c.count() > 0 {
                n.child[j] = c.offset;
                n.count[j] = c.count();
            }
        }
        for (j, &k) in kids.iter().enumerate() {
            if nodes[k].count() == 0 {
                n.child[j] = fill(nodes, k, wide) as u32;
            }
        }
        wide[slot] = n;
        slot
    }
    fill(nodes, 0, &mut wide);
    wide
}

/// A box in four SSE lanes (the fourth is 0 and unused), so that the builder's unions are two
/// `minps`/`maxps` instead of six scalar `f32::min`/`max` (whose NaN rule costs a compare and
/// a blend each): building coffee's 235k triangles took 1.8 G instructions with `Bounds3`.
#[derive(Clone, Copy)]
struct Box4 {
    lo: F4,
    hi: F4,
}

impl Box4 {
    #[inline(always)]
    fn empty() -> Box4 {
        Box4 {
            lo: F4::load(&[f32::INFINITY, f32::INFINITY, f32::INFINITY, 0.0]),
            hi: F4::load(&[f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY, 0.0]),
        }
    }

    fn from_bounds(b: &Bounds3) -> Box4 {
        Box4 {
            lo: F4::load(&[b.min.x, b.min.y, b.min.z, 0.0]),
            hi: F4::load(&[b.max.x, b.max.y, b.max.z, 0.0]),
        }
    }

    /// Union with `o`: `min(o, self)` per lane, which keeps `self`'s lane where `o`'s is NaN,
    /// as `f32::min` does.
    #[inline(always)]
    fn union(self, o: Box4) -> Box4 {
        Box4 {
            lo: o.lo.min(self.lo),
            hi: o.hi.max(self.hi),
        }
    }

    /// Union with the point `p` (its fourth lane is ignored).
    #[inline(always)]
    fn union_point(self, p: F4) -> Box4 {
        Box4 {
            lo: p.min(self.lo),
            hi: p.max(self.hi),
        }
    }

    /// `self.to_bounds().surface_area()` in the lanes: the same products, summed in the same
    /// order (0 for an empty box).
    #[inline(always)]
    fn surface_area(self) -> f32 {
        if self.hi.lt(self.lo).bits() & 0b111 != 0 {
            return 0.0;
        }
        let d = self.hi - self.lo;
        let p = (d * d.yzx()).to_array();
        2.0 * (p[0] + p[1] + p[2])
    }

    fn to_bounds(self) -> Bounds3 {
        let (l, h) = (self.lo.to_array(), self.hi.to_array());
        Bounds3 {
            min: Vec3::new(l[0], l[1], l[2]),
            max: Vec3::new(h[0], h[1], h[2]),
        }
    }
}

/// One primitive while building: its box and its centroid, whose fourth lane carries the
/// primitive's index (as bits) and whether it is packable (the top bit).
#[derive(Clone, Copy)]
struct PrimRef {
    b: Box4,
    centroid: F4,
}

const PACKABLE_BIT: u32 = 1 << 31;

impl PrimRef {
    fn new(b: &Bounds3, index: usize, packable: bool) -> PrimRef {
        let c = b.centroid();
        let tag = index as u32 | if packable { PACKABLE_BIT } else { 0 };
        PrimRef {
            b: Box4::from_bounds(b),
            centroid: F4::load(&[c.x, c.y, c.z, f32::from_bits(tag)]),
        }
    }

    #[inline(always)]
    fn tag(&self) -> u32 {
        self.centroid.to_array()[3].to_bits()
    }

    fn index(&self) -> u32 {
        self.tag() & !PACKABLE_BIT
    }

    #[inline(always)]
    fn packable(&self) -> bool {
        self.tag() & PACKABLE_BIT != 0
    }

    #[inline(always)]
    fn centroid(&self, axis: usize) -> f32 {
        self.centroid.to_array()[axis]
    }
}

/// Per-ray constants of the slab test.
#[derive(Clone, Copy, Debug)]
pub struct RayBoxes {
    o: Vec3,
    inv_d: Vec3,
    /// rows of [`Node4::b`] holding the near and far planes on each axis
    near: [usize; 3],
    far: [usize; 3],
}

impl RayBoxes {
    /// Precompute for a ray origin and direction.
    #[inline(always)]
    pub fn new(o: Vec3, d: Vec3) -> RayBoxes {
        let inv_d = Vec3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
        let neg = [inv_d.x < 0.0, inv_d.y < 0.0, inv_d.z < 0.0];
        let row = |a: usize, upper: bool| a + 3 * usize::from(upper);
        RayBoxes {
            o,
            inv_d,
            near: [row(0, neg[0]), row(1, neg[1]), row(2, neg[2])],
            far: [row(0, !neg[0]), row(1, !neg[1]), row(2, !neg[2])],
        }
    }

    /// The single-box test (the reference the wide test is checked against).
    #[cfg(test)]
    fn hit(&self, n: &Node, t_max: f32) -> bool {
        let sel = |neg: bool, lo: f32, hi: f32| if neg { (hi, lo) } else { (lo, hi) };
        let neg = |a: usize| self.near[a] >= 3;
        let (x0, x1) = sel(neg(0), n.min[0], n.max[0]);
        let (y0, y1) = sel(neg(1), n.min[1], n.max[1]);
        let (z0, z1) = sel(neg(2), n.min[2], n.max[2]);
        let scale = 1.0 + 2.0 * gamma(3);
        let tx0 = (x0 - self.o.x) * self.inv_d.x;
        let tx1 = (x1 - self.o.x) * self.inv_d.x * scale;
        let ty0 = (y0 - self.o.y) * self.inv_d.y;
        let ty1 = (y1 - self.o.y) * self.inv_d.y * scale;
        let tz0 = (z0 - self.o.z) * self.inv_d.z;
        let tz1 = (z1 - self.o.z) * self.inv_d.z * scale;
        // NaN (0 * inf) compares false and so keeps the box, which is conservative.
        let t0 = tx0.max(ty0).max(tz0).max(0.0);
        let t1 = tx1.min(ty1).min(tz1).min(t_max);
        t0 <= t1
    }
}

/// The slab test of all children of a `W`-wide node: their entry distances and the mask of
/// those hit within t_max. Both widths give, lane for lane, the same results.
trait WideTest<const W: usize> {
    fn hit_wide(&self, n: &WideNode<W>, t_max: f32) -> ([f32; W], u32);
}

impl WideTest<4> for RayBoxes {
    #[inline(always)]
    fn hit_wide(&self, n: &WideNode<4>, t_max: f32) -> ([f32; 4], u32) {
        let scale = F4::splat(1.0 + 2.0 * gamma(3));
        let o = [self.o.x, self.o.y, self.o.z];
        let inv = [self.inv_d.x, self.inv_d.y, self.inv_d.z];
        let mut t0 = F4::splat(0.0);
        let mut t1 = F4::splat(t_max);
        for a in 0..3 {
            let (oa, ia) = (F4::splat(o[a]), F4::splat(inv[a]));
            let tn = (F4::load(&n.b[self.near[a]]) - oa) * ia;
            let tf = (F4::load(&n.b[self.far[a]]) - oa) * ia * scale;
            t0 = t0.max(tn);
            t1 = t1.min(tf);
        }
        (t0.to_array(), t0.le(t1).bits())
    }
}

#[cfg(target_arch = "x86_64")]
impl RayBoxes {
    /// The eight-box test with AVX lanes (the same operations as the four-box one).
    #[target_feature(enable = "avx")]
    #[inline]
    fn hit8(&self, n: &WideNode<8>, t_max: f32) -> ([f32; 8], u32) {
        use crate::geometry::simd::avx::F8;
        let scale = F8::splat(1.0 + 2.0 * gamma(3));
        let o = [self.o.x, self.o.y, self.o.z];
        let inv = [self.inv_d.x, self.inv_d.y, self.inv_d.z];
        let mut t0 = F8::splat(0.0);
        let mut t1 = F8::splat(t_max);
        for a in 0..3 {
            let (oa, ia) = (F8::splat(o[a]), F8::splat(inv[a]));
            let tn = F8::load(&n.b[self.near[a]]).sub(oa).mul(ia);
            let tf = F8::load(&n.b[self.far[a]]).sub(oa).mul(ia).mul(scale);
            t0 = t0.max(tn);
            t1 = t1.min(tf);
        }
        (t0.to_array(), t0.le_bits(t1))
    }
}

#[cfg(target_arch = "x86_64")]
impl WideTest<8> for RayBoxes {
    #[inline(always)]
    #[allow(unsafe_code)]
    fn hit_wide(&self, n: &WideNode<8>, t_max: f32) -> ([f32; 8], u32) {
        // SAFETY: 8-wide nodes exist only where `Width::best` found AVX, and they are
        // traversed only inside functions compiled with it (`closest8`, `any8`).
        unsafe { self.hit8(n, t_max) }
    }
}

/// Most binary levels a hierarchy has: SAH splits up to `MAX_SAH_DEPTH`, then medians,
/// which halve at most 2³² primitives down to leaves.
const MAX_BINARY_DEPTH: usize = MAX_SAH_DEPTH + 34;

/// Traversal stack entries a `W`-wide node walk can need: every wide node on the path
/// pushes at most `W − 1` children and spans at least one binary level.
const fn stack_size(w: usize) -> usize {
    (w - 1) * MAX_BINARY_DEPTH
}

/// Closest-hit walk of `W`-wide nodes (see [`Bvh::traverse_leaves`]).
#[inline(always)]
fn closest<const W: usize, const S: usize, F: ClosestLeaf, P: Fn(u32, u32)>(
    nodes: &[WideNode<W>],
    rb: &RayBoxes,
    t_max: &mut f32,
    warm: P,
    mut test: F,
) -> bool
where
    RayBoxes: WideTest<W>,
{
    if nodes.is_empty() {
        return false;
    }
    let mut hit = false;
    // (node, entry distance): popped nodes beyond the current closest hit are skipped.
    let mut stack: Stack<(u32, f32), S> = Stack::new();
    let mut cur = 0usize;
    loop {
        let node = &nodes[cur];
        let (t, mask) = rb.hit_wide(node, *t_max);
        // One hit child (or none): no ordering needed.
        if mask & mask.wrapping_sub(1) == 0 {
            if mask != 0 {
                let j = mask.trailing_zeros() as usize;
                if node.count[j] == 0 {
                    cur = node.child[j] as usize;
                    continue;
                }
                if test.hits(node.child[j], node.count[j], t_max) {
                    hit = true;
                }
            }
            match pop_within(&mut stack, *t_max) {
                Some(c) => cur = c,
                None => return hit,
            }
            continue;
        }
        // Hit children in ascending entry distance.
        let mut ord = [0u8; W];
        let mut n = 0;
        let mut m = mask;
        while m != 0 {
            let j = m.trailing_zeros() as usize;
            m &= m - 1;
            // Fetches start now and overlap the ordering and the nearer children's tests.
            if node.count[j] > 0 {
                warm(node.child[j], node.count[j]);
            } else {
                prefetch(nodes.as_ptr().wrapping_add(node.child[j] as usize));
            }
            let mut k = n;
            while k > 0 && t[ord[k - 1] as usize] > t[j] {
                ord[k] = ord[k - 1];
                k -= 1;
            }
            ord[k] = j as u8;
            n += 1;
        }
        let mut inner = [0u8; W];
        let mut ni = 0;
        for &j in &ord[..n] {
            let j = j as usize;
            if t[j] > *t_max {
                continue;
            }
            if node.count[j] > 0 {
                if test.hits(node.child[j], node.count[j], t_max) {
                    hit = true;
                }
            } else {
                inner[ni] = j as u8;
                ni += 1;
            }
        }
        if ni == 0 {
            match pop_within(&mut stack, *t_max) {
                Some(c) => cur = c,
                None => return hit,
            }
        } else {
            // Push the farther ones (farthest first), descend into the nearest.
            for &j in inner[1..ni].iter().rev() {
                stack.push((node.child[j as usize], t[j as usize]));
            }
            cur = node.child[inner[0] as usize] as usize;
        }
    }
}

/// Pops pushed nodes until one whose entry distance is within `t_max` (closer hits found
/// since it was pushed make the others pointless).
#[inline(always)]
fn pop_within<const S: usize>(stack: &mut Stack<(u32, f32), S>, t_max: f32) -> Option<usize> {
    while let Some((c, tc)) = stack.pop() {
        if tc <= t_max {
            return Some(c as usize);
        }
    }
    None
}

/// The leaf test of a closest-hit walk ([`Bvh::traverse_leaves`]), a trait for the reason
/// given at [`AnyLeaf`] (the surface hits' leaf test had been left out of line too).
pub trait ClosestLeaf {
    /// Tests the leaf (`first`, `count`) for hits before `*t_max`, lowering it to the
    /// closest; true when one was found.
    fn hits(&mut self, first: u32, count: u32, t_max: &mut f32) -> bool;
}

impl<F: FnMut(u32, u32, &mut f32) -> bool> ClosestLeaf for F {
    #[inline(always)]
    fn hits(&mut self, first: u32, count: u32, t_max: &mut f32) -> bool {
        self(first, count, t_max)
    }
}

/// The leaf test of an any-hit walk ([`Bvh::any_hit_leaves`]). A trait rather than a
/// closure so that an implementation can force its test inline into the walk with
/// `#[inline(always)]` on [`AnyLeaf::blocks`]: a closure's inlining is the compiler's
/// choice, and after an unrelated change elsewhere it left the shadow rays' leaf test out of
/// line (a call per leaf: 12 % more instructions in killeroo-simple's shadow rays).
pub trait AnyLeaf {
    /// True when a primitive of the leaf (`first`, `count`) blocks the ray before `t_max`.
    fn blocks(&mut self, first: u32, count: u32, t_max: f32) -> bool;
}

impl<F: FnMut(u32, u32, f32) -> bool> AnyLeaf for F {
    #[inline(always)]
    fn blocks(&mut self, first: u32, count: u32, t_max: f32) -> bool {
        self(first, count, t_max)
    }
}

/// Any-hit walk of `W`-wide nodes (see [`Bvh::any_hit_leaves`]).
#[inline(always)]
fn any<const W: usize, const S: usize, F: AnyLeaf>(
    nodes: &[WideNode<W>],
    rb: &RayBoxes,
    t_max: f32,
    mut test: F,
) -> bool
where
    RayBoxes: WideTest<W>,
{
    if nodes.is_empty() {
        return false;
    }
    let mut stack: Stack<u32, S> = Stack::new();
    let mut cur = 0usize;
    loop {
        let node = &nodes[cur];
        let (_, mut mask) = rb.hit_wide(node, t_max);
        let mut next = None;
        while mask != 0 {
            let j = mask.trailing_zeros() as usize;
            mask &= mask - 1;
            if node.count[j] > 0 {
                if test.blocks(node.child[j], node.count[j], t_max) {
                    return true;
                }
            } else if next.is_none() {
                next = Some(node.child[j]);
            } else {
                // Its fetch overlaps the walk below `next` (on a tree larger than the caches
                // each node is a dependent miss). Leaves are tested at once: prefetching
                // them took more instructions than it saved time.
                prefetch(nodes.as_ptr().wrapping_add(node.child[j] as usize));
                stack.push(node.child[j]);
            }
        }
        match next.or_else(|| stack.pop()) {
            Some(c) => cur = c as usize,
            None => return false,
        }
    }
}

/// [`closest`] of 8-wide nodes, compiled with AVX (the leaf test is forced inline into it:
/// see [`ClosestLeaf`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn closest8<F: ClosestLeaf, P: Fn(u32, u32)>(
    nodes: &[WideNode<8>],
    rb: &RayBoxes,
    t_max: &mut f32,
    warm: P,
    test: F,
) -> bool {
    closest::<8, { stack_size(8) }, F, P>(nodes, rb, t_max, warm, test)
}

/// [`any`] of 8-wide nodes, compiled with AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn any8<F: AnyLeaf>(nodes: &[WideNode<8>], rb: &RayBoxes, t_max: f32, test: F) -> bool {
    any::<8, { stack_size(8) }, F>(nodes, rb, t_max, test)
}

impl Bvh {
    /// Builds over primitive bounds; returns the hierarchy and the primitive order its
    /// leaves refer to (leaf ranges index into that order).
    pub fn build(bounds: &[Bounds3]) -> (Bvh, Vec<u32>) {
        Self::build_with(bounds, &[])
    }

    /// [`Self::build`] knowing which primitives the caller tests four at a time (`packable[i]`,
    /// missing entries false): the cost model prices a leaf of such primitives by its packets.
    pub fn build_with(bounds: &[Bounds3], packable: &[bool]) -> (Bvh, Vec<u32>) {
        Self::build_wide(bounds, packable, Width::best())
    }

    /// [`Self::build_with`] with nodes of the given width (eight falls back to four where
    /// the processor lacks AVX).
    pub fn build_wide(bounds: &[Bounds3], packable: &[bool], width: Width) -> (Bvh, Vec<u32>) {
        let mut refs: Vec<PrimRef> = bounds
            .iter()
            .enumerate()
            .map(|(i, b)| PrimRef::new(b, i, packable.get(i).copied().unwrap_or(false)))
            .collect();
        if refs.is_empty() {
            return (Bvh::default(), Vec::new());
        }
        let nodes = build_recursive(&mut refs, 0, 0);
        let order = refs.iter().map(PrimRef::index).collect();
        let wide = match (width, Width::best()) {
            (Width::Eight, Width::Eight) => WideNodes::Eight(widen(&nodes)),
            _ => WideNodes::Four(widen(&nodes)),
        };
        let bvh = Bvh {
            wide,
            bounds: nodes[0].bounds(),
            binary_nodes: nodes.len(),
            depth: binary_depth(&nodes, 0),
        };
        (bvh, order)
    }

    /// Bounds of everything.
    pub fn bounds(&self) -> Bounds3 {
        self.bounds
    }

    /// Number of nodes of the binary tree.
    pub fn node_count(&self) -> usize {
        self.binary_nodes
    }

    /// Closest-hit traversal. `test(prim, t_max)` tests primitive `prim` (an index into the
    /// build order) and, on a closer hit, lowers `t_max` and returns true.
    #[inline(always)]
    pub fn traverse<F: FnMut(u32, &mut f32) -> bool>(
        &self,
        rb: &RayBoxes,
        t_max: &mut f32,
        mut test: F,
    ) -> bool {
        self.traverse_leaves(rb, t_max, |first, count, t_max| {
            let mut hit = false;
            for i in first..first + count {
                if test(i, t_max) {
                    hit = true;
                }
            }
            hit
        })
    }

    /// Closest-hit traversal by leaves: `test(child, count, t_max)` tests a leaf as its node
    /// stores it (`child` and `count` as built, or as rewritten through [`Self::leaves_mut`])
    /// and, on a closer hit, lowers `t_max` and returns true.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub fn traverse_leaves<F: FnMut(u32, u32, &mut f32) -> bool>(
        &self,
        rb: &RayBoxes,
        t_max: &mut f32,
        test: F,
    ) -> bool {
        self.traverse_leaves_warm(rb, t_max, |_, _| {}, test)
    }

    /// [`Self::traverse_leaves`] that calls `warm(child, count)` for a hit leaf some time
    /// before it is tested (where a node has several hit children), for the caller to
    /// prefetch the leaf's data; interior nodes are prefetched here.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub fn traverse_leaves_warm<F: ClosestLeaf, P: Fn(u32, u32)>(
        &self,
        rb: &RayBoxes,
        t_max: &mut f32,
        warm: P,
        test: F,
    ) -> bool {
        match &self.wide {
            WideNodes::Four(n) => closest::<4, { stack_size(4) }, F, P>(n, rb, t_max, warm, test),
            // SAFETY: 8-wide nodes are built only where the processor has AVX.
            #[cfg(target_arch = "x86_64")]
            WideNodes::Eight(n) => unsafe { closest8(n, rb, t_max, warm, test) },
            #[cfg(not(target_arch = "x86_64"))]
            WideNodes::Eight(_) => unreachable!("8-wide nodes need AVX"),
        }
    }

    /// Any-hit traversal: stops at the first primitive for which `test(prim, t_max)` is true.
    #[inline(always)]
    pub fn any_hit<F: FnMut(u32, f32) -> bool>(
        &self,
        rb: &RayBoxes,
        t_max: f32,
        mut test: F,
    ) -> bool {
        self.any_hit_leaves(rb, t_max, |first, count, t_max| {
            (first..first + count).any(|i| test(i, t_max))
        })
    }

    /// Any-hit traversal by leaves (see [`Self::traverse_leaves`]): stops at the first leaf
    /// for which `test(child, count, t_max)` is true.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub fn any_hit_leaves<F: AnyLeaf>(&self, rb: &RayBoxes, t_max: f32, test: F) -> bool {
        match &self.wide {
            WideNodes::Four(n) => any::<4, { stack_size(4) }, F>(n, rb, t_max, test),
            // SAFETY: as in `traverse_leaves`.
            #[cfg(target_arch = "x86_64")]
            WideNodes::Eight(n) => unsafe { any8(n, rb, t_max, test) },
            #[cfg(not(target_arch = "x86_64"))]
            WideNodes::Eight(_) => unreachable!("8-wide nodes need AVX"),
        }
    }

    /// The leaves of the wide hierarchy as (child, count) slots, in node order, for a caller
    /// that re-encodes them (its own leaf tests then decode them). `count` must stay non-zero.
    pub fn leaves_mut(&mut self) -> Box<dyn Iterator<Item = (&mut u32, &mut u32)> + '_> {
        fn slots<const W: usize>(
            nodes: &mut [WideNode<W>],
        ) -> impl Iterator<Item = (&mut u32, &mut u32)> {
            nodes.iter_mut().flat_map(|n| {
                n.child
                    .iter_mut()
                    .zip(n.count.iter_mut())
                    .filter(|(_, c)| **c > 0)
            })
        }
        match &mut self.wide {
            WideNodes::Four(n) => Box::new(slots(n)),
            WideNodes::Eight(n) => Box::new(slots(n)),
        }
    }

    /// Children per traversal node.
    pub fn width(&self) -> Width {
        match self.wide {
            WideNodes::Four(_) => Width::Four,
            WideNodes::Eight(_) => Width::Eight,
        }
    }

    /// Maximum depth of the binary tree (for tests and statistics).
    pub fn depth(&self) -> usize {
        self.depth
    }
}

/// Depth of the binary subtree at `i`.
fn binary_depth(nodes: &[Node], i: usize) -> usize {
    let n = &nodes[i];
    if n.count() > 0 {
        1
    } else {
        1 + binary_depth(nodes, i + 1).max(binary_depth(nodes, i + n.offset as usize))
    }
}

fn leaf(bounds: Bounds3, first: usize, count: usize) -> Node {
    Node {
        min: bounds.min.to_array(),
        offset: first as u32,
        max: bounds.max.to_array(),
        meta: count as u32,
    }
}

/// The SAH's price of testing `n` primitives, in single triangle tests: a packet of four
/// triangles costs about 1.2 (`packets`: every one of them goes into packets).
///
/// A split's sides are priced as the leaf would be. They were priced per primitive while
/// leaves were priced by packets, so a split of eight packable triangles seemed to cost more
/// than twice their leaf, and every node of up to eight became a leaf. Priced alike, coffee's
/// closest-hit traversal takes 11 % fewer instructions, and shadow rays 9 % fewer.
#[inline(always)]
fn leaf_price(n: u32, packets: bool) -> f32 {
    if packets {
        n.div_ceil(4) as f32 * 1.2
    } else {
        n as f32
    }
}

/// The binned-SAH splits of `refs` along the three axes of the centroid bounds `cb`, binned in
/// one pass over the primitives. Each axis gets its cost (count times area summed over the
/// two sides) and the last bin of the left side, or None when the centroids do not spread
/// along it or every split leaves a side empty.
fn sah_splits<const B: usize>(
    refs: &[PrimRef],
    cb: &Bounds3,
    packets: bool,
) -> [Option<(f32, usize)>; 3] {
    let extent = cb.diagonal().to_array();
    let valid = extent.map(|e| e > 0.0 && e.is_finite());
    if !valid.iter().any(|&v| v) {
        return [None; 3];
    }
    // An axis without extent gets bins it does not use (its scale may be infinite).
    let scale = extent.map(|e| B as f32 / e);
    let scale = F4::load(&[scale[0], scale[1], scale[2], 0.0]);
    let min = F4::load(&[cb.min.x, cb.min.y, cb.min.z, 0.0]);
    let mut count = [[0u32; B]; 3];
    let mut boxes = [[Box4::empty(); B]; 3];
    for r in refs {
        // In [0, B] on the axes that are used, as the partition's `as usize` gives.
        let t = ((r.centroid - min) * scale).trunc_i32();
        for a in 0..3 {
            let b = (t[a] as u32 as usize).min(B - 1);
            count[a][b] += 1;
            boxes[a][b] = boxes[a][b].union(r.b);
        }
    }
    std::array::from_fn(|a| {
        if valid[a] {
            best_bin_split(&count[a], &boxes[a], packets)
        } else {
            None
        }
    })
}

/// The cheapest split of one axis's bins (see [`sah_splits`]): after each non-empty bin but
/// the last, the price of the two sides (a split after an empty bin costs what the split
/// before it costs, and the first of equal costs wins). The sweeps visit the non-empty bins
/// only: most bins of small nodes are empty, and testing each had been a third of the
/// build's instructions, with a misprediction in every few.
fn best_bin_split<const B: usize>(
    bin_count: &[u32; B],
    bin_boxes: &[Box4; B],
    packets: bool,
) -> Option<(f32, usize)> {
    let price = |n: u32| leaf_price(n, packets);
    let mut used = [0u8; B];
    let mut m = 0;
    for (i, &c) in bin_count.iter().enumerate() {
        used[m] = i as u8;
        m += usize::from(c > 0);
    }
    // The right side of a split before used bin k: used bins k.. (k >= 1).
    let mut right_area = [0.0f32; B];
    let mut right_count = [0u32; B];
    let mut acc = Box4::empty();
    let mut cnt = 0;
    for k in (1..m).rev() {
        let i = used[k] as usize;
        acc = acc.union(bin_boxes[i]);
        cnt += bin_count[i];
        right_area[k] = acc.surface_area();
        right_count[k] = cnt;
    }
    let mut best: Option<(f32, usize)> = None;
    let mut acc = Box4::empty();
    let mut cnt = 0;
    for k in 0..m.saturating_sub(1) {
        let i = used[k] as usize;
        acc = acc.union(bin_boxes[i]);
        cnt += bin_count[i];
        let cost = price(cnt) * acc.surface_area() + price(right_count[k + 1]) * right_area[k + 1];
        if best.is_none_or(|(b, _)| cost < b) {
            best = Some((cost, i));
        }
    }
    best
}

/// Builds the subtree over `refs` (which start at `first` in the global order); returns its
/// nodes in depth-first order with relative second-child offsets. The vector is reserved for
/// the most nodes a binary tree over `refs` has (2n − 1), so it never grows: growing it by
/// doubling had copied it into fresh memory each time (a fifth of coffee's page faults
/// while loading).
fn build_recursive(refs: &mut [PrimRef], first: usize, depth: usize) -> Vec<Node> {
    let mut out = Vec::with_capacity(2 * refs.len());
    build_into(refs, first, depth, &mut out);
    out
}

/// Appends the subtree over `refs` to `out`. Large subtrees build their halves in parallel:
/// the first straight into `out`, the second into a vector of its own that is appended
/// after it; small ones build both halves straight into `out`.
fn build_into(refs: &mut [PrimRef], first: usize, depth: usize, out: &mut Vec<Node>) {
    let n = refs.len();
    let mut b4 = Box4::empty();
    let mut cb4 = Box4::empty();
    let mut packable = 0;
    for r in refs.iter() {
        b4 = b4.union(r.b);
        cb4 = cb4.union_point(r.centroid);
        packable += usize::from(r.packable());
    }
    let (bounds, cb) = (b4.to_bounds(), cb4.to_bounds());
    // One primitive, or one packet: no split of a packet's triangles costs less than the
    // packet (measured: splitting them when the cost model says so changed nothing).
    if n == 1 || (packable == n && n <= 4) {
        out.push(leaf(bounds, first, n));
        return;
    }
    // Binned SAH on each axis with a centroid extent; the cheapest split wins.
    let mut best = f32::INFINITY;
    let mut best_split = 0;
    let mut axis = cb.max_extent();
    let (bins, splits) = if n >= LARGE_NODE {
        let s = sah_splits::<N_BINS_LARGE>(refs, &cb, packable == n);
        (N_BINS_LARGE, s)
    } else {
        (N_BINS, sah_splits::<N_BINS>(refs, &cb, packable == n))
    };
    for (a, s) in splits.into_iter().enumerate() {
        if let Some((cost, split)) = s {
            if cost < best {
                best = cost;
                best_split = split;
                axis = a;
            }
        }
    }
    let extent = cb.max[axis] - cb.min[axis];
    let (mid, median) = if extent <= 0.0 || !extent.is_finite() {
        if n <= MAX_LEAF {
            out.push(leaf(bounds, first, n));
            return;
        }
        (n / 2, false)
    } else {
        let scale = bins as f32 / extent;
        let total = bounds.surface_area();
        let split_cost = TRAVERSAL_COST + if total > 0.0 { best / total } else { 0.0 };
        let leaf_cost = leaf_price(n as u32, packable == n);
        if !best.is_finite() || depth > MAX_SAH_DEPTH {
            if n <= MAX_LEAF {
                out.push(leaf(bounds, first, n));
                return;
            }
            (n / 2, true)
        } else if n <= MAX_LEAF && leaf_cost <= split_cost {
            out.push(leaf(bounds, first, n));
            return;
        } else {
            // Left: the bins up to `best_split`, i.e. the binned position (the value that
            // `sah_splits` truncates, computed by the same operations) below the next bin's
            // start: the same sides as truncating it, with a comparison instead of a
            // conversion (a saturating float-to-integer cast is a dozen instructions).
            let (lo, limit) = (cb.min[axis], (best_split + 1) as f32);
            let mut i = 0;
            let mut j = n;
            while i < j {
                if (refs[i].centroid(axis) - lo) * scale < limit {
                    i += 1;
                } else {
                    j -= 1;
                    refs.swap(i, j);
                }
            }
            if i == 0 || i == n {
                (n / 2, true)
            } else {
                (i, false)
            }
        }
    };
    if median {
        // Median split (fallback): order by centroid so the halves are spatially coherent.
        refs.select_nth_unstable_by(mid, |a, b| {
            a.centroid(axis)
                .partial_cmp(&b.centroid(axis))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
    }
    let (l, r) = refs.split_at_mut(mid);
    let me = out.len();
    out.push(Node {
        min: bounds.min.to_array(),
        offset: 0,
        max: bounds.max.to_array(),
        meta: (axis as u32) << 16,
    });
    if n > PARALLEL_THRESHOLD {
        let ((), right) = rayon::join(
            || build_into(l, first, depth + 1, out),
            || build_recursive(r, first + mid, depth + 1),
        );
        out[me].offset = (out.len() - me) as u32;
        out.extend_from_slice(&right);
    } else {
        build_into(l, first, depth + 1, out);
        out[me].offset = (out.len() - me) as u32;
        build_into(r, first + mid, depth + 1, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec3;
    use crate::sampling::{uniform_sample_sphere, Rng};

    /// The widths this processor traverses.
    fn widths() -> Vec<Width> {
        if Width::best() == Width::Eight {
            vec![Width::Four, Width::Eight]
        } else {
            eprintln!("no AVX here: only the 4-wide nodes are tested");
            vec![Width::Four]
        }
    }

    #[test]
    fn finds_same_boxes_as_brute_force() {
        for width in widths() {
            same_boxes_as_brute_force(width);
        }
    }

    fn same_boxes_as_brute_force(width: Width) {
        let mut rng = Rng::new(3);
        let boxes: Vec<Bounds3> = (0..5000)
            .map(|_| {
                let c = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 10.0;
                let e = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 0.2;
                Bounds3::new(c - e, c + e)
            })
            .collect();
        let (bvh, order) = Bvh::build_wide(&boxes, &[], width);
        assert_eq!(bvh.width(), width);
        let mut sorted = order.clone();
        sorted.sort();
        assert_eq!(sorted, (0..5000).collect::<Vec<u32>>());
        assert!(bvh.depth() < 64);
        for _ in 0..200 {
            let o = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 12.0 - Vec3::splat(1.0);
            let d = vec3(
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
                rng.uniform() - 0.5,
            );
            let rb = RayBoxes::new(o, d);
            let mut visited = vec![false; boxes.len()];
            let mut t = f32::INFINITY;
            bvh.traverse(&rb, &mut t, |i, _| {
                visited[order[i as usize] as usize] = true;
                false
            });
            let box_hit = |k: usize| rb.hit(&leaf(boxes[k], 0, 1), f32::INFINITY);
            for (k, seen) in visited.iter().enumerate() {
                assert!(
                    *seen || !box_hit(k),
                    "box {k} hit by the ray but not visited"
                );
            }
            let any = bvh.any_hit(&rb, f32::INFINITY, |i, _| {
                box_hit(order[i as usize] as usize)
            });
            assert_eq!(any, (0..boxes.len()).any(box_hit));
        }
    }

    #[test]
    fn wide_box_tests_agree_with_the_single_box_test() {
        let mut rng = Rng::new(11);
        let random_box = |rng: &mut Rng| {
            let c = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0 - Vec3::splat(2.0);
            let e = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 0.7;
            Bounds3::new(c - e, c + e)
        };
        for _ in 0..2000 {
            let mut n4 = WideNode::<4>::EMPTY;
            let mut n8 = WideNode::<8>::EMPTY;
            // Some slots stay empty, as in a node with fewer children.
            let used = 1 + (rng.uniform() * 8.0) as usize % 8;
            let boxes: Vec<Bounds3> = (0..used).map(|_| random_box(&mut rng)).collect();
            for (j, b) in boxes.iter().enumerate() {
                for a in 0..3 {
                    n8.b[a][j] = b.min[a];
                    n8.b[3 + a][j] = b.max[a];
                    if j < 4 {
                        n4.b[a][j] = b.min[a];
                        n4.b[3 + a][j] = b.max[a];
                    }
                }
            }
            let o = vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 6.0 - Vec3::splat(3.0);
            let d = uniform_sample_sphere(rng.uniform2());
            let t_max = if rng.uniform() < 0.5 {
                2.0
            } else {
                f32::INFINITY
            };
            let rb = RayBoxes::new(o, d);
            let (t4, m4) = WideTest::<4>::hit_wide(&rb, &n4, t_max);
            for (j, b) in boxes.iter().enumerate().take(4) {
                assert_eq!(
                    m4 & (1 << j) != 0,
                    rb.hit(&leaf(*b, 0, 1), t_max),
                    "lane {j}"
                );
            }
            assert_eq!(m4 >> boxes.len().min(4), 0, "an empty slot was hit");
            #[cfg(target_arch = "x86_64")]
            if Width::best() == Width::Eight {
                let (t8, m8) = WideTest::<8>::hit_wide(&rb, &n8, t_max);
                assert_eq!(m8 & 0xf, m4);
                assert_eq!(m8 >> boxes.len(), 0, "an empty slot was hit");
                for (j, b) in boxes.iter().enumerate() {
                    assert_eq!(
                        m8 & (1 << j) != 0,
                        rb.hit(&leaf(*b, 0, 1), t_max),
                        "lane {j}"
                    );
                    if j < 4 && m4 & (1 << j) != 0 {
                        assert_eq!(t8[j].to_bits(), t4[j].to_bits());
                    }
                }
            }
        }
    }

    /// A random box: sometimes flat, empty or huge on some axis.
    fn random_box(rng: &mut Rng) -> Bounds3 {
        let mut lo = [0.0f32; 3];
        let mut hi = [0.0f32; 3];
        for a in 0..3 {
            lo[a] = (rng.uniform() - 0.5) * 20.0;
            hi[a] = match (rng.uniform() * 8.0) as u32 {
                0 => lo[a],
                1 => lo[a] - 1.0,
                2 => lo[a] + 1e30,
                _ => lo[a] + rng.uniform() * 5.0,
            };
        }
        Bounds3 {
            min: Vec3::new(lo[0], lo[1], lo[2]),
            max: Vec3::new(hi[0], hi[1], hi[2]),
        }
    }

    #[test]
    fn box4_surface_area_is_the_bounds_area_bit_for_bit() {
        let mut rng = Rng::new(17);
        let mut nonzero = 0;
        for _ in 0..20_000 {
            let b = random_box(&mut rng);
            let want = b.surface_area();
            assert_eq!(
                Box4::from_bounds(&b).surface_area().to_bits(),
                want.to_bits(),
                "{b:?}"
            );
            nonzero += usize::from(want > 0.0);
        }
        assert_eq!(Box4::empty().surface_area(), 0.0);
        assert!(nonzero > 5_000, "{nonzero}");
    }

    /// The split of `best_bin_split` by brute force: every split after a bin, each side's box
    /// and count gathered from the bins afresh.
    fn best_split_by_brute_force<const B: usize>(
        count: &[u32; B],
        boxes: &[Box4; B],
        packets: bool,
    ) -> Option<(f32, usize)> {
        let side = |r: std::ops::Range<usize>| {
            let n: u32 = count[r.clone()].iter().sum();
            let b = boxes[r].iter().fold(Box4::empty(), |acc, b| acc.union(*b));
            (n, b.to_bounds().surface_area())
        };
        let mut best: Option<(f32, usize)> = None;
        for (i, &c) in count.iter().enumerate().take(B - 1) {
            let ((nl, al), (nr, ar)) = (side(0..i + 1), side(i + 1..B));
            if c == 0 || nr == 0 {
                continue;
            }
            let cost = leaf_price(nl, packets) * al + leaf_price(nr, packets) * ar;
            if best.is_none_or(|(b, _)| cost < b) {
                best = Some((cost, i));
            }
        }
        best
    }

    #[test]
    fn best_bin_split_is_the_cheapest_split_after_a_used_bin() {
        let mut rng = Rng::new(23);
        let mut found = 0;
        for case in 0..3000 {
            let mut count = [0u32; N_BINS];
            let mut boxes = [Box4::empty(); N_BINS];
            // Few bins used in most cases (as in small nodes), all in some, none in a few.
            let used = match case % 5 {
                0 => 1.0,
                1 => 0.0,
                _ => rng.uniform(),
            };
            for i in 0..N_BINS {
                if rng.uniform() < used {
                    count[i] = 1 + (rng.uniform() * 9.0) as u32;
                    let mut b = random_box(&mut rng);
                    b.max = b.max.max(b.min);
                    boxes[i] = Box4::from_bounds(&b);
                }
            }
            for packets in [false, true] {
                let got = best_bin_split(&count, &boxes, packets);
                let want = best_split_by_brute_force(&count, &boxes, packets);
                let bits = |s: Option<(f32, usize)>| s.map(|(c, i)| (c.to_bits(), i));
                assert_eq!(bits(got), bits(want), "case {case}: {count:?}");
                found += usize::from(got.is_some());
            }
        }
        assert!(found > 3000, "{found}");
    }

    #[test]
    fn packet_leaves_are_priced_like_the_splits_of_them() {
        // Two neighbouring unit cubes, four boxes each: each side of the split has about
        // half the area of the whole.
        let cube = |x: f32| Bounds3::new(vec3(x, 0.0, 0.0), vec3(x + 1.0, 1.0, 1.0));
        let eight: Vec<Bounds3> = [0.0, 0.0, 0.0, 0.0, 1.2, 1.2, 1.2, 1.2]
            .into_iter()
            .map(cube)
            .collect();
        // As packets the split (0.5 + 1.2 · 0.56 · 2 = 1.8) costs less than one leaf of
        // two packets (2.4): root and two leaves. Each side priced per box (4.9), the
        // leaf won.
        let (bvh, _) = Bvh::build_with(&eight, &[true; 8]);
        assert_eq!(bvh.node_count(), 3);
        // One packet's worth is one leaf, even spread over both cubes.
        let (bvh, _) = Bvh::build_with(&eight[2..6], &[true; 4]);
        assert_eq!(bvh.node_count(), 1);
        // Single tests: the split (4.9) against a leaf of eight (8).
        let (bvh, _) = Bvh::build_with(&eight, &[]);
        assert_eq!(bvh.node_count(), 3);
    }

    #[test]
    fn degenerate_inputs() {
        for width in widths() {
            degenerate(width);
        }
    }

    fn degenerate(width: Width) {
        let (bvh, order) = Bvh::build_wide(&[], &[], width);
        assert_eq!(bvh.node_count(), 0);
        assert!(order.is_empty());
        let rb = RayBoxes::new(Vec3::ZERO, vec3(0.0, 0.0, 1.0));
        assert!(!bvh.any_hit(&rb, f32::INFINITY, |_, _| true));
        // Many identical boxes: must still build and cover all.
        let b = Bounds3::new(Vec3::ZERO, Vec3::splat(1.0));
        let (bvh, order) = Bvh::build_wide(&vec![b; 1000], &[], width);
        assert_eq!(order.len(), 1000);
        let rb = RayBoxes::new(vec3(0.5, 0.5, -1.0), vec3(0.0, 0.0, 1.0));
        let mut t = f32::INFINITY;
        let mut count = 0;
        bvh.traverse(&rb, &mut t, |_, _| {
            count += 1;
            false
        });
        assert_eq!(count, 1000);
    }
}
