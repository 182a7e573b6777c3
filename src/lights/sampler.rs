//! Choosing a light for direct lighting: uniformly, by power, or by a *light BVH* that knows
//! where the shading point is.
//!
//! The light BVH follows the published description of Conty Estevez and Kulla, "Importance
//! Sampling of Many Lights with Adaptive Tree Splitting" (HPG 2018), which pbrt-v4 also uses:
//! every bounded light (area, point, spot, goniometric, projection) is a leaf with a
//! [`LightBounds`] — a box, a power and an emission cone (axis, spread θo of the normals,
//! falloff θe beyond them) — and every interior node holds the union of its children's. A
//! light is chosen by walking down from the root, taking each child with probability
//! proportional to its [`LightBounds::importance`] at the shading point: a conservative bound
//! of how much the node can light that point (power over distance squared, times the best
//! cosines the box and cone allow). Unbounded lights (infinite and distant) are chosen beside
//! the tree, each with probability 1 / (their number + 1).
//!
//! [`LightSampler::pmf`] retraces one light's path from the root (each light keeps the
//! left/right turns to its leaf), so multiple importance sampling gets the exact probability
//! with which a BSDF-sampled hit on that light would have been chosen.
//!
//! At most 16 bounded lights get no tree: each one's own importance is evaluated and a light
//! is chosen in proportion to it (`flat`), the distribution that the tree's walk approximates.

use super::Light;
use crate::accel::Geometry;
use crate::geometry::{Bounds3, Vec3, PI};
use crate::sampling::{Distribution1D, ONE_MINUS_EPSILON};
use flat::{Flat, FLAT_MAX};
pub use group::Groups;
use quad::Quad;

mod flat;
mod group;
mod quad;

/// What a light can deliver, for the light BVH: spatial bounds, a power-like weight and an
/// emission cone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBounds {
    /// where the light is
    pub bounds: Bounds3,
    /// a weight proportional to the irradiance the light gives at unit distance head-on
    pub phi: f32,
    /// emission axis (unit)
    pub w: Vec3,
    /// cos θo: the normals (or main directions) lie within θo of `w`
    pub cos_theta_o: f32,
    /// cos θe: light leaves at most θe beyond the normals' cone
    pub cos_theta_e: f32,
    /// emits on both sides of its normals (the cone and its mirror image)
    pub two_sided: bool,
}

/// cos(max(0, a − b)) from the cosines and sines of a, b ∈ [0, π].
#[inline(always)]
fn cos_sub_clamped(cos_a: f32, sin_a: f32, cos_b: f32, sin_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

#[inline(always)]
fn sin_from_cos(c: f32) -> f32 {
    (1.0 - c * c).max(0.0).sqrt()
}

/// [`LightBounds`] in the form [`LightBounds::importance`] evaluates (box centre and squared
/// half diagonal, sin θo), computed once per light BVH node instead of at every visit.
#[derive(Clone, Copy, Debug)]
struct Importance {
    centre: Vec3,
    half_diag2: f32,
    w: Vec3,
    phi: f32,
    cos_theta_o: f32,
    sin_theta_o: f32,
    cos_theta_e: f32,
    two_sided: bool,
}

impl Importance {
    fn new(b: &LightBounds) -> Importance {
        Importance {
            centre: (b.bounds.min + b.bounds.max) * 0.5,
            half_diag2: b.bounds.diagonal().length_squared() * 0.25,
            w: b.w,
            phi: b.phi,
            cos_theta_o: b.cos_theta_o,
            sin_theta_o: sin_from_cos(b.cos_theta_o),
            cos_theta_e: b.cos_theta_e,
            two_sided: b.two_sided,
        }
    }

    /// See [`LightBounds::importance`].
    #[inline]
    fn at(&self, p: Vec3, n: Vec3) -> f32 {
        let pc = self.centre;
        let d2 = p.distance_squared(pc);
        let half_diag2 = self.half_diag2;
        let d2c = d2.max(half_diag2).max(1e-20);
        // The angle θu that the bounds' enclosing sphere subtends from p (everything when
        // p lies inside it).
        let (cos_u, sin_u) = if d2 <= half_diag2 {
            (-1.0, 0.0)
        } else {
            let s2 = half_diag2 / d2;
            ((1.0 - s2).max(0.0).sqrt(), s2.sqrt())
        };
        let wi = if d2 > 0.0 {
            (p - pc) / d2.sqrt()
        } else {
            Vec3::ZERO
        };
        // θw: the angle between the emission axis and the direction to p.
        let mut cos_w = self.w.dot(wi);
        if self.two_sided {
            cos_w = cos_w.abs();
        }
        let sin_w = sin_from_cos(cos_w);
        // θ' = max(0, θw − θo − θu); when θo + θu ≥ π every direction is possible.
        let sin_o = self.sin_theta_o;
        let cos_p = if self.cos_theta_o <= -cos_u {
            1.0
        } else {
            let cos_x = self.cos_theta_o * cos_u - sin_o * sin_u;
            let sin_x = sin_o * cos_u + self.cos_theta_o * sin_u;
            cos_sub_clamped(cos_w, sin_w, cos_x, sin_x)
        };
        // Nothing leaves more than θe beyond the cone (θe = 0: only inside it).
        if cos_p < self.cos_theta_e {
            return 0.0;
        }
        // The receiver's cosine, also relaxed by θu.
        let cos_i = if n == Vec3::ZERO {
            1.0
        } else {
            let c = n.dot(wi).abs();
            cos_sub_clamped(c, sin_from_cos(c), cos_u, sin_u)
        };
        let v = self.phi * cos_p * cos_i / d2c;
        if v.is_finite() {
            v.max(0.0)
        } else {
            0.0
        }
    }
}

impl LightBounds {
    /// A conservative estimate of how much these lights can light a point `p` with surface
    /// normal `n` (zero `n`: a point that receives from every direction). Zero only where
    /// no light inside the bounds can reach `p`.
    #[inline]
    pub fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        Importance::new(self).at(p, n)
    }

    /// The bounds of two sets of lights together.
    pub fn union(&self, o: &LightBounds) -> LightBounds {
        if self.phi <= 0.0 {
            return *o;
        }
        if o.phi <= 0.0 {
            return *self;
        }
        let (w, cos_o, cos_e) = union_cones(
            (self.w, self.cos_theta_o, self.cos_theta_e),
            (o.w, o.cos_theta_o, o.cos_theta_e),
        );
        LightBounds {
            bounds: self.bounds.union(o.bounds),
            phi: self.phi + o.phi,
            w,
            cos_theta_o: cos_o,
            cos_theta_e: cos_e,
            two_sided: self.two_sided || o.two_sided,
        }
    }
}

/// The smallest cone (axis, cos θo) containing two cones, and the larger falloff θe.
fn union_cones(a: (Vec3, f32, f32), b: (Vec3, f32, f32)) -> (Vec3, f32, f32) {
    let cos_e = a.2.min(b.2);
    // Let `a` be the wider cone.
    let (a, b) = if a.1 <= b.1 { (a, b) } else { (b, a) };
    let theta_a = a.1.clamp(-1.0, 1.0).acos();
    let theta_b = b.1.clamp(-1.0, 1.0).acos();
    let theta_d = a.0.dot(b.0).clamp(-1.0, 1.0).acos();
    if (theta_d + theta_b).min(PI) <= theta_a + 1e-6 {
        return (a.0, a.1, cos_e);
    }
    let theta_o = (theta_a + theta_d + theta_b) * 0.5;
    if theta_o >= PI {
        return (a.0, -1.0, cos_e);
    }
    // Rotate a's axis towards b's by θo − θa.
    let theta_r = theta_o - theta_a;
    let mut axis = a.0.cross(b.0);
    if axis.length_squared() < 1e-12 {
        axis = crate::geometry::coordinate_system(a.0).0;
    }
    let axis = axis.normalize();
    let (s, c) = theta_r.sin_cos();
    // Rodrigues' rotation of a.0 about `axis` (perpendicular to it).
    let w = (a.0 * c + axis.cross(a.0) * s).normalize();
    // A little slack for rounding: the union must contain both cones.
    (w, (theta_o + 1e-4).min(PI).cos(), cos_e)
}

/// One node of the light BVH: either two children or one light.
#[derive(Clone, Copy, Debug)]
struct Node {
    /// leaf: the light index; interior: the second child (the first follows the node)
    index: u32,
    /// interior: the number of its pair of children, whose importance is slot `pair % 2` of
    /// [`LightBvh::quads`]`[pair / 2]`; leaf: `u32::MAX`
    pair: u32,
}

impl Node {
    fn leaf(&self) -> bool {
        self.pair == u32::MAX
    }
}

/// A binary BVH over the scene's bounded lights, or for at most 16 of them their importance
/// side by side (see the module documentation).
#[derive(Clone, Debug)]
pub struct LightBvh {
    nodes: Vec<Node>,
    /// the two children's importance of every interior node, two nodes to a quad
    quads: Vec<Quad>,
    /// the number of interior nodes: while building, the next one's pair number (which
    /// quad and slot its children go to)
    pairs: usize,
    /// unbounded lights (infinite, distant), chosen beside the tree
    unbounded: Vec<u32>,
    /// for every light: (depth, turns) of its leaf, bit k set = the second child at depth k;
    /// `u32::MAX` depth for lights not in the tree
    trail: Vec<(u32, u64)>,
    /// probability of choosing one given unbounded light
    p_unbounded: f32,
    /// at most [`FLAT_MAX`] bounded lights: no tree, each chosen by its own importance
    flat: Option<Flat>,
    /// for every light: its lane in `flat` (`u32::MAX`: not in it)
    lane: Vec<u32>,
}

/// Deepest tree the 64-bit trails can describe; deeper subtrees become power-weighted
/// chains of leaves (never reached with the binned builder on real scenes).
const MAX_DEPTH: usize = 63;

impl LightBvh {
    /// Builds the tree (or the flat set) over `bounds[i]` (None: the light is unbounded; a zero-power light is
    /// left out and never chosen).
    pub fn new(bounds: &[Option<LightBounds>]) -> LightBvh {
        let mut unbounded = Vec::new();
        let mut items = Vec::new();
        for (i, b) in bounds.iter().enumerate() {
            match b {
                None => unbounded.push(i as u32),
                Some(lb) if lb.phi > 0.0 && lb.phi.is_finite() => items.push((i as u32, *lb)),
                Some(_) => {}
            }
        }
        let mut bvh = LightBvh {
            nodes: Vec::with_capacity(2 * items.len()),
            quads: Vec::with_capacity(items.len().div_ceil(2)),
            pairs: 0,
            trail: vec![(u32::MAX, 0); bounds.len()],
            p_unbounded: 0.0,
            unbounded,
            flat: None,
            lane: Vec::new(),
        };
        if items.len() > FLAT_MAX {
            bvh.build(&mut items, 0, 0);
        } else if !items.is_empty() {
            bvh.lane = vec![u32::MAX; bounds.len()];
            for (k, &(light, _)) in items.iter().enumerate() {
                bvh.lane[light as usize] = k as u32;
            }
            bvh.flat = Some(Flat::new(&items));
        }
        let bounded = !bvh.nodes.is_empty() || bvh.flat.is_some();
        let slots = bvh.unbounded.len() + usize::from(bounded);
        bvh.p_unbounded = if slots > 0 { 1.0 / slots as f32 } else { 0.0 };
        bvh
    }

    /// Appends the subtree of `items` and returns its node's index and bounds.
    fn build(
        &mut self,
        items: &mut [(u32, LightBounds)],
        depth: usize,
        turns: u64,
    ) -> (usize, LightBounds) {
        let at = self.nodes.len();
        if items.len() == 1 {
            let (light, lb) = items[0];
            self.nodes.push(Node {
                index: light,
                pair: u32::MAX,
            });
            self.trail[light as usize] = (depth as u32, turns);
            return (at, lb);
        }
        let lb = items[1..]
            .iter()
            .fold(items[0].1, |acc, (_, b)| acc.union(b));
        let pair = self.pairs;
        self.pairs += 1;
        if pair.is_multiple_of(2) {
            self.quads.push(Quad::default());
        }
        self.nodes.push(Node {
            index: 0,
            pair: pair as u32,
        });
        let mid = if depth >= MAX_DEPTH - 1 {
            items.len() / 2
        } else {
            split(items, &lb)
        };
        let (left, right) = items.split_at_mut(mid);
        let (_, lb0) = self.build(left, depth + 1, turns);
        let (r, lb1) = self.build(right, depth + 1, turns | (1u64 << depth.min(63)));
        self.nodes[at].index = r as u32;
        self.quads[pair / 2].set(pair % 2, &Importance::new(&lb0), &Importance::new(&lb1));
        (at, lb)
    }

    /// Chooses a light for a point `p` with normal `n` using `u`: (light, probability).
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<(usize, f32)> {
        self.sample_rest(p, n, u).map(|(i, pmf, _)| (i, pmf))
    }

    /// [`Self::sample`], with what is left of `u` after the choice: where it fell inside
    /// the chosen light's share, rescaled to `[0, 1)` (uniform and independent of the
    /// choice, for a choice among the pieces of the light).
    pub fn sample_rest(&self, p: Vec3, n: Vec3, u: f32) -> Option<(usize, f32, f32)> {
        let mut u = u;
        let nu = self.unbounded.len();
        if nu > 0 {
            let pu = self.p_unbounded;
            if u < pu * nu as f32 {
                let x = u / pu;
                let k = (x as usize).min(nu - 1);
                let rest = (x - k as f32).clamp(0.0, ONE_MINUS_EPSILON);
                return Some((self.unbounded[k] as usize, pu, rest));
            }
            u = ((u - pu * nu as f32) / (1.0 - pu * nu as f32)).min(ONE_MINUS_EPSILON);
        }
        let pmf = self.p_bounded();
        if let Some(f) = &self.flat {
            let (v, total) = f.importance(p, n);
            if !Flat::chooses_with(total) {
                return None;
            }
            let (k, rest) = f.choose(&v, total, u);
            return Some((f.light(k) as usize, pmf * (v[k] / total), rest));
        }
        if self.nodes.is_empty() {
            return None;
        }
        self.walk(u, pmf, |k| self.pair(k, p, n))
    }

    /// The walk of [`Self::sample_rest`] from the root with what is left of `u` and of the
    /// probability, taking each node's children's importance from `pair(node.pair)`.
    #[inline(always)]
    fn walk(
        &self,
        mut u: f32,
        mut pmf: f32,
        pair: impl Fn(usize) -> (f32, f32),
    ) -> Option<(usize, f32, f32)> {
        let mut at = 0usize;
        loop {
            let node = self.nodes.get(at)?;
            if node.leaf() {
                return Some((node.index as usize, pmf, u));
            }
            let (c0, c1) = (at + 1, node.index as usize);
            let (i0, i1) = pair(node.pair as usize);
            if i0 == 0.0 && i1 == 0.0 {
                return None;
            }
            let p0 = i0 / (i0 + i1);
            if u < p0 {
                u = (u / p0).min(ONE_MINUS_EPSILON);
                pmf *= p0;
                at = c0;
            } else {
                u = ((u - p0) / (1.0 - p0)).min(ONE_MINUS_EPSILON);
                // i1 / (i0 + i1), not 1 − p0: bit for bit what `pmf` computes.
                pmf *= i1 / (i0 + i1);
                at = c1;
            }
        }
    }

    /// The importance of the children of interior node number `k` at `p`, `n`.
    #[inline(always)]
    fn pair(&self, k: usize, p: Vec3, n: Vec3) -> (f32, f32) {
        let v = self.quads.get(k / 2).map_or([0.0; 4], |q| q.at(p, n));
        let s = 2 * (k % 2);
        (v[s], v[s + 1])
    }

    /// The probability that [`Self::sample`] at (`p`, `n`) chooses `light`.
    pub fn pmf(&self, p: Vec3, n: Vec3, light: usize) -> f32 {
        if let Some(f) = &self.flat {
            if let Some(&k) = self.lane.get(light).filter(|&&k| k != u32::MAX) {
                let (v, total) = f.importance(p, n);
                if !Flat::chooses_with(total) {
                    return 0.0;
                }
                return self.p_bounded() * (v[k as usize] / total);
            }
        }
        let Some(&(depth, turns)) = self.trail.get(light) else {
            return 0.0;
        };
        if depth == u32::MAX {
            return if self.unbounded.contains(&(light as u32)) {
                self.p_unbounded
            } else {
                0.0
            };
        }
        self.retrace(depth, turns, self.p_bounded(), |k| self.pair(k, p, n))
    }

    /// The probability of choosing among the bounded lights (the tree or the flat set).
    fn p_bounded(&self) -> f32 {
        1.0 - self.p_unbounded * self.unbounded.len() as f32
    }

    /// The walk of [`Self::pmf`]: the `depth` turns of `turns` from the root.
    #[inline(always)]
    fn retrace(
        &self,
        depth: u32,
        turns: u64,
        mut pmf: f32,
        pair: impl Fn(usize) -> (f32, f32),
    ) -> f32 {
        let mut at = 0usize;
        for k in 0..depth as usize {
            let Some(node) = self.nodes.get(at) else {
                return 0.0;
            };
            let (c0, c1) = (at + 1, node.index as usize);
            let (i0, i1) = pair(node.pair as usize);
            if i0 == 0.0 && i1 == 0.0 {
                return 0.0;
            }
            if turns >> k & 1 == 0 {
                pmf *= i0 / (i0 + i1);
                at = c0;
            } else {
                pmf *= i1 / (i0 + i1);
                at = c1;
            }
        }
        pmf
    }

    /// Number of lights in the tree.
    pub fn bounded_lights(&self) -> usize {
        self.flat.as_ref().map_or(0, Flat::len) + self.nodes.iter().filter(|n| n.leaf()).count()
    }
}

/// Partition `items` for a node with bounds `lb` and return the split point: the binned
/// split of least surface-area-orientation cost (Conty Estevez and Kulla, eq. 3), along each
/// axis of the centroid bounds.
fn split(items: &mut [(u32, LightBounds)], lb: &LightBounds) -> usize {
    const BINS: usize = 12;
    let centroid = |b: &LightBounds| (b.bounds.min + b.bounds.max) * 0.5;
    let cb = items
        .iter()
        .fold(Bounds3::EMPTY, |acc, (_, b)| acc.union_point(centroid(b)));
    let extent = cb.diagonal();
    let max_extent = extent.max_component();
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let bin_of = |b: &LightBounds| {
            let t = (centroid(b)[axis] - cb.min[axis]) / extent[axis];
            ((t * BINS as f32) as usize).min(BINS - 1)
        };
        let mut bins: [Option<LightBounds>; BINS] = [None; BINS];
        for (_, b) in items.iter() {
            let k = bin_of(b);
            bins[k] = Some(match bins[k] {
                Some(acc) => acc.union(b),
                None => *b,
            });
        }
        let kr = max_extent / extent[axis];
        for s in 1..BINS {
            let join = |r: &[Option<LightBounds>]| {
                r.iter()
                    .flatten()
                    .fold(None, |acc: Option<LightBounds>, b| {
                        Some(acc.map_or(*b, |a| a.union(b)))
                    })
            };
            let (Some(l), Some(r)) = (join(&bins[..s]), join(&bins[s..])) else {
                continue;
            };
            let cost = kr * (cost_of(&l) + cost_of(&r));
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, s));
            }
        }
    }
    let mid = match best {
        Some((_, axis, s)) => {
            let t = |b: &LightBounds| {
                let t = (centroid(b)[axis] - cb.min[axis]) / extent[axis];
                ((t * BINS as f32) as usize).min(BINS - 1) < s
            };
            partition(items, |(_, b)| t(b))
        }
        None => 0,
    };
    let _ = lb;
    if mid == 0 || mid == items.len() {
        // All centroids coincide: split by power order so both halves carry weight.
        items.sort_by(|a, b| b.1.phi.total_cmp(&a.1.phi));
        return items.len() / 2;
    }
    mid
}

/// The paper's cost of a node: power × orientation measure × surface area.
fn cost_of(b: &LightBounds) -> f32 {
    let theta_o = b.cos_theta_o.clamp(-1.0, 1.0).acos();
    let theta_e = b.cos_theta_e.clamp(-1.0, 1.0).acos();
    let theta_w = (theta_o + theta_e).min(PI);
    let (sin_o, cos_o) = theta_o.sin_cos();
    let m_omega = 2.0 * PI * (1.0 - cos_o)
        + PI / 2.0
            * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o
                + cos_o);
    let area = b.bounds.surface_area().max(1e-12);
    b.phi * m_omega * area
}

/// Moves the items for which `pred` holds to the front; returns their number.
fn partition<T>(items: &mut [T], pred: impl Fn(&T) -> bool) -> usize {
    let mut k = 0;
    for i in 0..items.len() {
        if pred(&items[i]) {
            items.swap(i, k);
            k += 1;
        }
    }
    k
}

/// The light BVH's share of [`LightSampler::bvh`]'s choices; the rest follow power. The
/// tree's importance ignores visibility (a spotlight whose cone a glass sphere shadows still
/// looks best there), so a power floor bounds how badly it can choose; measured on the
/// benchmark scenes, 0.8 gives 10–30% less error than the tree alone in SPPM (and slightly
/// more on veach-mis's path tracing, 0.028 against 0.024 relative MSE at 64 samples).
pub const BVH_WEIGHT: f32 = 0.8;

/// How direct lighting chooses the light it samples.
// One per render: the tree variant's size costs nothing, and keeping its small-set lanes
// inline saves a pointer chase per choice.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum LightSampler {
    /// a fixed distribution (uniform or by power)
    Fixed(Distribution1D),
    /// the light BVH, mixed with the power distribution as a defence against importance
    /// that ignores visibility
    Bvh {
        /// the tree and the power floor, over the groups when there are some (else over the
        /// lights)
        mix: TreeMix,
        /// the pieces of flat emitters chosen together ([`Groups`]); None: every light is
        /// chosen on its own
        groups: Option<Groups>,
    },
}

/// The light BVH mixed with the power distribution (weight `1 − w`), over lights or over
/// [`Groups`] of them (its *units*).
#[derive(Clone, Debug)]
pub struct TreeMix {
    /// the tree
    tree: LightBvh,
    /// the power distribution
    power: Distribution1D,
    /// the tree's weight
    w: f32,
    /// With exactly one unit, the (unit, probability) that every point chooses, found once
    /// by the general walk (see [`LightSampler::bvh`]).
    single: Option<(usize, f32)>,
}

impl TreeMix {
    /// The tree's (or the power floor's) choice of a unit with its probability and the
    /// rest of `u` ([`LightBvh::sample_rest`]).
    #[inline(always)]
    fn choose(&self, p: Vec3, n: Vec3, u: f32) -> Option<(usize, f32, f32)> {
        let (tree, power, w) = (&self.tree, &self.power, self.w);
        if let Some((i, pmf)) = self.single {
            return Some((i, pmf, u));
        }
        if w >= 1.0 {
            return tree.sample_rest(p, n, u);
        }
        // The tree's own choice carries its probability; only the power distribution's
        // choice needs a second walk down the tree.
        let (i, tree_pmf, rest) = if u < w {
            tree.sample_rest(p, n, (u / w).min(ONE_MINUS_EPSILON))?
        } else {
            let (i, _, rest) = power.sample_discrete(((u - w) / (1.0 - w)).min(ONE_MINUS_EPSILON));
            (i, tree.pmf(p, n, i), rest)
        };
        let pmf = w * tree_pmf + (1.0 - w) * power.discrete_pdf(i);
        (pmf > 0.0).then_some((i, pmf, rest))
    }

    /// The probability that [`Self::choose`] returns unit `i`.
    #[inline(always)]
    fn pmf(&self, p: Vec3, n: Vec3, i: usize) -> f32 {
        if let Some((one, pmf)) = self.single {
            return if i == one { pmf } else { 0.0 };
        }
        if self.w >= 1.0 {
            return self.tree.pmf(p, n, i);
        }
        let pp = if i < self.power.count() {
            self.power.discrete_pdf(i)
        } else {
            0.0
        };
        self.w * self.tree.pmf(p, n, i) + (1.0 - self.w) * pp
    }
}

impl LightSampler {
    /// Every light equally likely.
    pub fn uniform(lights: &[Light]) -> LightSampler {
        LightSampler::Fixed(Distribution1D::new(&vec![1.0; lights.len().max(1)]))
    }

    /// Proportional to each light's power (luminance).
    pub fn power(lights: &[Light]) -> LightSampler {
        LightSampler::Fixed(Distribution1D::new(&powers(lights)))
    }

    /// The light BVH over the scene's lights, or over their [`Groups`] where the pieces of a
    /// flat emitter form some.
    pub fn bvh(lights: &[Light], geo: &Geometry) -> LightSampler {
        let groups = Groups::find(lights, geo);
        let bounds: Vec<Option<LightBounds>> = lights.iter().map(|l| l.bounds(geo)).collect();
        let (bounds, powers) = match &groups {
            Some(g) => (g.bounds(&bounds), g.sums(&powers(lights))),
            None => (bounds, powers(lights)),
        };
        let mut mix = TreeMix {
            tree: LightBvh::new(&bounds),
            power: Distribution1D::new(&powers),
            w: BVH_WEIGHT,
            single: None,
        };
        if bounds.len() == 1 {
            // One unit: the tree is a leaf (or the light is unbounded) and the power
            // distribution has one entry, so the walk's answer does not depend on the point
            // or on `u`; it is taken once, from both branches of the mixture, and each
            // sample returns it (a hundred instructions less per sample).
            let at = |u: f32| {
                mix.choose(Vec3::ZERO, Vec3::ZERO, u)
                    .map(|(i, p, _)| (i, p))
            };
            let (a, b) = (at(0.0), at(ONE_MINUS_EPSILON));
            if a.is_some() && a == b {
                mix.single = a;
            }
        }
        LightSampler::Bvh { mix, groups }
    }

    /// Chooses a light for a point `p` with shading normal `n` (zero: any direction):
    /// (light, probability), or None when no light can reach the point.
    #[inline]
    pub fn sample(&self, p: Vec3, n: Vec3, u: f32) -> Option<(usize, f32)> {
        match self {
            LightSampler::Fixed(d) => {
                if d.count() == 0 {
                    return None;
                }
                let (i, pmf, _) = d.sample_discrete(u);
                (pmf > 0.0).then_some((i, pmf))
            }
            LightSampler::Bvh { mix, groups: None } => {
                mix.choose(p, n, u).map(|(i, pmf, _)| (i, pmf))
            }
            LightSampler::Bvh {
                mix,
                groups: Some(groups),
            } => {
                let (g, pmf, rest) = mix.choose(p, n, u)?;
                let (light, share) = groups.member(g, rest);
                Some((light, pmf * share))
            }
        }
    }

    /// The probability that [`Self::sample`] at (`p`, `n`) returns `light`.
    #[inline]
    pub fn pmf(&self, p: Vec3, n: Vec3, light: usize) -> f32 {
        match self {
            LightSampler::Fixed(d) => {
                if light < d.count() {
                    d.discrete_pdf(light)
                } else {
                    0.0
                }
            }
            LightSampler::Bvh { mix, groups: None } => mix.pmf(p, n, light),
            LightSampler::Bvh {
                mix,
                groups: Some(groups),
            } => match groups.of(light) {
                Some((g, share)) => mix.pmf(p, n, g) * share,
                None => 0.0,
            },
        }
    }
}

/// Every light's power (luminance, at least 0).
fn powers(lights: &[Light]) -> Vec<f32> {
    lights
        .iter()
        .map(|l| l.power().luminance().max(0.0))
        .collect()
}

#[cfg(test)]
mod tests;
