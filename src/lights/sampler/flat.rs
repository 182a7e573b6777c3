//! Few bounded lights, chosen by each light's own importance. A light BVH over a handful of
//! lights walks two to four levels, each step a ratio of two conservative bounds of whole
//! groups of lights (a node's bound is at least the sum of its lights'); at most
//! [`FLAT_MAX`] lights have their own [`LightBounds`] evaluated at once instead, in SIMD
//! lanes (four to a [`Quad`], each lane the scalar `Importance::at` bit for bit), and one is
//! chosen in proportion: the distribution the tree approximates. Measured on coffee (six
//! lights), the path tracer's relative MSE at 16 samples was 1.6 % lower (four seeds, each
//! one lower) for the same time.

use super::quad::Quad;
use super::{Importance, LightBounds};
use crate::geometry::Vec3;
use crate::sampling::ONE_MINUS_EPSILON;
use wide::f32x4;

/// Most lights a [`Flat`] set holds: four quads.
pub(super) const FLAT_MAX: usize = 16;

/// Up to [`FLAT_MAX`] lights' importance, four lanes to a quad (lane `k`: the set's light
/// `k`, in lane `k % 4` of quad `k / 4`).
#[derive(Clone, Debug)]
pub(super) struct Flat {
    /// the lanes past the set's lights have no power (their importance is zero)
    quads: Vec<Quad>,
    /// the light of every lane in use
    lights: Vec<u32>,
}

impl Flat {
    /// The set of `items` (light, bounds): one to [`FLAT_MAX`] of them.
    pub(super) fn new(items: &[(u32, LightBounds)]) -> Flat {
        debug_assert!(!items.is_empty() && items.len() <= FLAT_MAX);
        let mut quads = vec![Quad::default(); items.len().div_ceil(4)];
        for (pair, two) in items.chunks(2).enumerate() {
            let a = Importance::new(&two[0].1);
            // An odd last light shares its slot with a copy of itself without power: that
            // lane's importance is exactly zero, as is that of the default quad's lanes.
            let b = two
                .get(1)
                .map_or(Importance { phi: 0.0, ..a }, |(_, lb)| Importance::new(lb));
            quads[pair / 2].set(pair % 2, &a, &b);
        }
        Flat {
            quads,
            lights: items.iter().map(|&(l, _)| l).collect(),
        }
    }

    /// Number of lights.
    pub(super) fn len(&self) -> usize {
        self.lights.len()
    }

    /// The light of lane `k`.
    pub(super) fn light(&self, k: usize) -> u32 {
        self.lights[k]
    }

    /// Every lane's importance at `p` with normal `n` (zero past [`Self::len`]) and their
    /// sum: the quads added lane by lane, then the four lanes as (0 + 1) + (2 + 3) — a chain
    /// of `quads + 1` additions instead of one per lane ([`Self::choose`] adds in lane order,
    /// and where its running sum ends a rounding short of this one it takes the last lane
    /// with importance).
    #[inline(always)]
    pub(super) fn importance(&self, p: Vec3, n: Vec3) -> ([f32; FLAT_MAX], f32) {
        let mut v = [0.0f32; FLAT_MAX];
        let mut acc = f32x4::splat(0.0);
        for (q, out) in self.quads.iter().zip(v.chunks_exact_mut(4)) {
            let x = q.lanes_at(p, n);
            acc += x;
            out.copy_from_slice(&x.to_array());
        }
        let a = acc.to_array();
        (v, (a[0] + a[1]) + (a[2] + a[3]))
    }

    /// Whether the sum of [`Self::importance`] lets a light be chosen (positive and finite).
    #[inline(always)]
    pub(super) fn chooses_with(total: f32) -> bool {
        total > 0.0 && total.is_finite()
    }

    /// The lane that `u` chooses in proportion to `v` (whose sum is `total > 0`): the first
    /// whose running sum exceeds `u · total`, else (rounding) the last with importance; and
    /// where `u` fell inside that lane's share, rescaled to `[0, 1)` (for a choice after it).
    #[inline(always)]
    pub(super) fn choose(&self, v: &[f32; FLAT_MAX], total: f32, u: f32) -> (usize, f32) {
        let target = u * total;
        let mut acc = 0.0;
        let mut last = 0;
        for (k, &x) in v.iter().enumerate().take(self.lights.len()) {
            if x > 0.0 {
                let before = acc;
                acc += x;
                last = k;
                if target < acc {
                    return (k, ((target - before) / x).clamp(0.0, ONE_MINUS_EPSILON));
                }
            }
        }
        (last, ONE_MINUS_EPSILON)
    }
}
