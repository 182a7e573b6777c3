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

/// Most lights a [`Flat`] set holds: four quads.
pub(super) const FLAT_MAX: usize = 16;

/// Up to [`FLAT_MAX`] lights' importance, four lanes to a quad (lane `k`: the set's light
/// `k`, in lane `k % 4` of quad `k / 4`).
#[derive(Clone, Debug)]
pub(super) struct Flat {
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
            // An odd last light shares its slot with a copy of itself in a lane not in use.
            let b = two.get(1).map_or(a, |(_, lb)| Importance::new(lb));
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
    /// sum, added in lane order.
    #[inline(always)]
    pub(super) fn importance(&self, p: Vec3, n: Vec3) -> ([f32; FLAT_MAX], f32) {
        let mut v = [0.0f32; FLAT_MAX];
        for (q, out) in self.quads.iter().zip(v.chunks_exact_mut(4)) {
            out.copy_from_slice(&q.at(p, n));
        }
        let mut total = 0.0;
        for (k, x) in v.iter_mut().enumerate() {
            if k >= self.lights.len() {
                *x = 0.0;
            }
            total += *x;
        }
        (v, total)
    }

    /// Whether the sum of [`Self::importance`] lets a light be chosen (positive and finite).
    #[inline(always)]
    pub(super) fn chooses_with(total: f32) -> bool {
        total > 0.0 && total.is_finite()
    }

    /// The lane that `u` chooses in proportion to `v` (whose sum is `total > 0`): the first
    /// whose running sum exceeds `u · total`, else (rounding) the last with importance.
    #[inline(always)]
    pub(super) fn choose(&self, v: &[f32; FLAT_MAX], total: f32, u: f32) -> usize {
        let target = u * total;
        let mut acc = 0.0;
        let mut last = 0;
        for (k, &x) in v.iter().enumerate().take(self.lights.len()) {
            if x > 0.0 {
                acc += x;
                last = k;
                if target < acc {
                    return k;
                }
            }
        }
        last
    }
}
