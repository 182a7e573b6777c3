//! §4.2 of SPPM.md: the hashed grid of visible points.
//!
//! Bounds, resolution, hash and "insert into every overlapped cell" are as specified; the
//! storage is a counting-sorted compact array instead of linked lists (the query result is
//! the same): each bucket's entries are contiguous, and each entry carries the visible
//! point's position and r² so the photon pass tests distance without touching pixel data.

use crate::geometry::{Bounds3, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, Ordering};

/// One visible point in a bucket.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C)]
pub struct GridEntry {
    /// visible point position
    pub p: Vec3,
    /// its radius squared
    pub r2: f32,
    /// its pixel index
    pub pixel: u32,
}

/// The grid's geometry: bounds, resolution and hash size (§4.2).
#[derive(Clone, Copy, Debug, Default)]
pub struct GridShape {
    /// bounds of all visible-point boxes
    pub bounds: Bounds3,
    /// cells per axis
    pub res: [i32; 3],
    /// number of hash buckets
    pub hash_size: usize,
    /// cells are blocks of 2^shift × 2^shift × 2^shift of §4.2's (0: §4.2's; see
    /// [`Self::coarsened`])
    pub shift: u32,
}

impl GridShape {
    /// Bounds of the boxes p ± r of the given points, and the resolution from the largest r.
    /// `None` when no pixel has a visible point.
    pub fn new<F>(n_pixels: usize, points: &F) -> Option<GridShape>
    where
        F: Fn(usize) -> Option<(Vec3, f32)> + Sync,
    {
        let (bounds, max_r) = (0..n_pixels)
            .into_par_iter()
            .with_min_len(4096)
            .fold(
                || (Bounds3::EMPTY, 0.0f32),
                |(b, m), i| match points(i) {
                    Some((p, r)) => (
                        b.union_point(p - Vec3::splat(r))
                            .union_point(p + Vec3::splat(r)),
                        m.max(r),
                    ),
                    None => (b, m),
                },
            )
            .reduce(
                || (Bounds3::EMPTY, 0.0f32),
                |a, b| (a.0.union(b.0), a.1.max(b.1)),
            );
        Self::from_bounds(n_pixels, bounds, max_r)
    }

    /// A shape that contains no point (for an iteration without surface visible points).
    pub fn empty() -> GridShape {
        GridShape {
            bounds: Bounds3::EMPTY,
            res: [1; 3],
            hash_size: 1,
            shift: 0,
        }
    }

    /// The shape for visible-point boxes with union `bounds` and largest radius `max_r`
    /// (computed by the caller, e.g. while the visible points were made).
    pub fn from_bounds(n_pixels: usize, bounds: Bounds3, max_r: f32) -> Option<GridShape> {
        if bounds.is_empty() || !(max_r > 0.0) {
            return None;
        }
        let diag = bounds.diagonal();
        let max_diag = diag.max_component();
        let base = (max_diag / max_r) as i64;
        let mut res = [1i32; 3];
        for (i, r) in res.iter_mut().enumerate() {
            *r = ((base as f64 * diag[i] as f64 / max_diag as f64) as i64).clamp(1, 1 << 30) as i32;
        }
        Some(GridShape {
            bounds,
            res,
            hash_size: n_pixels.max(1),
            shift: 0,
        })
    }

    /// The same grid with cells of 2^shift × 2^shift × 2^shift of this one's: a point's cell
    /// is its cell here with each coordinate shifted right, so the cell map stays monotone
    /// (a box's cells are the blocks of its cells here).
    pub fn coarsened(&self, shift: u32) -> GridShape {
        GridShape {
            shift: self.shift + shift,
            ..*self
        }
    }

    /// §4.2's cell of a point (whatever [`Self::shift`]), clamped into the grid; the flag
    /// says whether it was inside.
    #[inline(always)]
    pub fn to_grid(&self, p: Vec3) -> ([i32; 3], bool) {
        let o = self.bounds.offset(p);
        let mut out = [0i32; 3];
        let mut inside = true;
        for i in 0..3 {
            let v = (self.res[i] as f32 * o[i]) as i32;
            // `as` saturates and maps NaN to 0; `o >= 0` rejects points below the bounds.
            inside &= v >= 0 && v < self.res[i] && o[i] >= 0.0;
            out[i] = v.clamp(0, self.res[i] - 1);
        }
        (out, inside)
    }

    /// The cell of a point in this grid's cells (§4.2's cell from [`Self::to_grid`], as a
    /// block of [`Self::coarsened`] ones).
    #[inline(always)]
    pub fn cell(&self, p: Vec3) -> [i32; 3] {
        self.to_grid(p).0.map(|c| c >> self.shift)
    }

    /// The range of cells overlapped by the box p ± r.
    #[inline(always)]
    pub fn cell_range(&self, p: Vec3, r: f32) -> ([i32; 3], [i32; 3]) {
        (self.cell(p - Vec3::splat(r)), self.cell(p + Vec3::splat(r)))
    }
}

/// Calls `f` once for every distinct bucket of the cells of the box p ± r. A box covering
/// two cells that hash to the same bucket is inserted once: pbrt-v3 inserts it twice, and a
/// photon in that bucket is then counted twice (a bias that shows only on small images,
/// whose hash tables are small).
#[inline]
fn for_each_bucket(shape: &GridShape, p: Vec3, r: f32, mut f: impl FnMut(usize)) {
    let (lo, hi) = shape.cell_range(p, r);
    let mut seen = [usize::MAX; 64];
    let mut n_seen = 0;
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                let h = hash([x, y, z], shape.hash_size);
                if seen[..n_seen].contains(&h) {
                    continue;
                }
                if n_seen < seen.len() {
                    seen[n_seen] = h;
                    n_seen += 1;
                } else if seen.contains(&h) {
                    continue;
                }
                f(h);
            }
        }
    }
}

/// The reference grid: every visible point inserted into the bucket of every cell its box
/// overlaps. Buffers are kept between iterations and reused.
#[derive(Debug, Default)]
pub struct VisiblePointGrid {
    /// geometry
    pub shape: GridShape,
    /// bucket start offsets (hash_size + 1)
    offsets: Vec<u32>,
    /// entries ordered by bucket
    entries: Vec<GridEntry>,
    counts: Vec<AtomicU32>,
    /// the next free entry of each bucket while filling
    cursor: Vec<u32>,
}

/// The spatial hash of §4.2 (unsigned 64-bit arithmetic).
#[inline(always)]
pub fn hash(p: [i32; 3], hash_size: usize) -> usize {
    let x = (p[0] as i64 as u64).wrapping_mul(73856093);
    let y = (p[1] as i64 as u64).wrapping_mul(19349663);
    let z = (p[2] as i64 as u64).wrapping_mul(83492791);
    ((x ^ y ^ z) % hash_size as u64) as usize
}

impl VisiblePointGrid {
    /// Rebuild for the given visible points: `points(i)` gives pixel i's (p, r) when it has a
    /// visible point with non-black β.
    pub fn build<F>(&mut self, n_pixels: usize, points: F)
    where
        F: Fn(usize) -> Option<(Vec3, f32)> + Sync,
    {
        let Some(shape) = GridShape::new(n_pixels, &points) else {
            self.shape = GridShape {
                bounds: Bounds3::EMPTY,
                res: [1, 1, 1],
                hash_size: n_pixels.max(1),
                shift: 0,
            };
            self.offsets.clear();
            self.offsets.resize(self.shape.hash_size + 1, 0);
            self.entries.clear();
            return;
        };
        self.shape = shape;
        let hash_size = shape.hash_size;
        // Count entries per bucket.
        if self.counts.len() != hash_size {
            self.counts = (0..hash_size).map(|_| AtomicU32::new(0)).collect();
        } else {
            self.counts
                .par_iter()
                .with_min_len(4096)
                .for_each(|c| c.store(0, Ordering::Relaxed));
        }
        let counts = &self.counts;
        (0..n_pixels)
            .into_par_iter()
            .with_min_len(4096)
            .for_each(|i| {
                if let Some((p, r)) = points(i) {
                    for_each_bucket(&shape, p, r, |h| {
                        counts[h].fetch_add(1, Ordering::Relaxed);
                    });
                }
            });
        // Prefix sums.
        self.offsets.clear();
        self.offsets.reserve(hash_size + 1);
        let mut acc = 0u32;
        for c in &self.counts {
            self.offsets.push(acc);
            acc += c.load(Ordering::Relaxed);
        }
        self.offsets.push(acc);
        let total = acc as usize;
        self.entries.clear();
        self.entries.resize(total, GridEntry::default());
        // Fill serially in pixel order (cheap next to the photon pass, and deterministic).
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.offsets[..hash_size]);
        let cursor = &mut self.cursor;
        for i in 0..n_pixels {
            if let Some((p, r)) = points(i) {
                let entries = &mut self.entries;
                for_each_bucket(&shape, p, r, |h| {
                    let slot = cursor[h] as usize;
                    cursor[h] += 1;
                    entries[slot] = GridEntry {
                        p,
                        r2: r * r,
                        pixel: i as u32,
                    };
                });
            }
        }
    }

    /// The entries of the bucket holding `p`'s cell, or an empty slice when `p` is outside
    /// the grid bounds.
    #[inline(always)]
    pub fn bucket(&self, p: Vec3) -> &[GridEntry] {
        if self.entries.is_empty() {
            return &[];
        }
        let (c, inside) = self.shape.to_grid(p);
        if !inside {
            return &[];
        }
        let h = hash(c, self.shape.hash_size);
        &self.entries[self.offsets[h] as usize..self.offsets[h + 1] as usize]
    }

    /// Total entries (visible point × cell insertions).
    pub fn entry_count(&self) -> usize {
        self.entries.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec3;
    use crate::sampling::Rng;

    #[test]
    fn finds_exactly_the_points_within_radius() {
        let mut rng = Rng::new(11);
        let n = 3000;
        let pts: Vec<Option<(Vec3, f32)>> = (0..n)
            .map(|i| {
                if i % 7 == 0 {
                    None
                } else {
                    Some((
                        vec3(rng.uniform(), rng.uniform() * 2.0, rng.uniform() * 0.5),
                        0.01 + 0.05 * rng.uniform(),
                    ))
                }
            })
            .collect();
        let mut g = VisiblePointGrid::default();
        g.build(n, |i| pts[i]);
        for _ in 0..5000 {
            let q = vec3(
                rng.uniform() * 1.2 - 0.1,
                rng.uniform() * 2.2 - 0.1,
                rng.uniform() * 0.7 - 0.1,
            );
            let mut found: Vec<u32> = g
                .bucket(q)
                .iter()
                .filter(|e| e.p.distance_squared(q) <= e.r2)
                .map(|e| e.pixel)
                .collect();
            found.sort();
            found.dedup();
            let mut brute: Vec<u32> = pts
                .iter()
                .enumerate()
                .filter_map(|(i, p)| p.map(|(p, r)| (i, p, r)))
                .filter(|(_, p, r)| p.distance_squared(q) <= r * r)
                .map(|(i, _, _)| i as u32)
                .collect();
            brute.sort();
            assert_eq!(found, brute, "query {q:?}");
        }
    }

    #[test]
    fn empty_and_rebuild() {
        let mut g = VisiblePointGrid::default();
        g.build(10, |_| None);
        assert!(g.bucket(Vec3::ZERO).is_empty());
        g.build(10, |i| Some((vec3(i as f32, 0.0, 0.0), 0.5)));
        assert!(g.bucket(vec3(3.0, 0.0, 0.0)).iter().any(|e| e.pixel == 3));
        g.build(4, |_| None);
        assert_eq!(g.entry_count(), 0);
    }

    #[test]
    fn hash_matches_spec_arithmetic() {
        let h = hash([1, 2, 3], 1000);
        let want = ((73856093u64) ^ (2 * 19349663u64) ^ (3 * 83492791u64)) % 1000;
        assert_eq!(h as u64, want);
        // Negative coordinates never occur (clamped), but must not panic.
        let _ = hash([-1, -5, 7], 17);
    }
}
