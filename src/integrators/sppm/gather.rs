//! The photon deposit of §4.3, computed by gathering instead of scattering.
//!
//! The reference design (see [`super::photon_pass`] with [`super::grid::VisiblePointGrid`])
//! inserts every visible point into every cell its box p ± r overlaps, and each photon hit
//! adds β·f to every visible point in its cell's bucket that lies within r, with atomics.
//!
//! Here the photon hits of a batch are recorded, binned by their cell's bucket (counting
//! sort), and each visible point then visits the cells its box overlaps and sums the photons
//! of those cells that lie within its radius. The set of (photon, visible point) pairs is
//! exactly the reference one: a photon within r of a visible point lies in its box, and the
//! cell map is monotone, so the photon's cell is one of the box's cells; hash collisions add
//! nothing because the distance test rejects them. The sums need no atomics, each pixel's
//! photons are added in a fixed order (so images are bit-identical for any thread count), and
//! a purely diffuse visible point evaluates its BSDF once per pixel instead of per photon.
//!
//! Since the distance test decides, the buckets need not be §4.2's: the bins have a
//! power-of-two size (at least the grid's hash size) and a multiplicative hash of §4.2's cell
//! hash, so finding a bucket costs a multiply and a shift instead of a 64-bit division.

use super::grid::GridShape;
use super::photon_pass::PhotonStats;
use super::VisiblePoint;
use crate::bsdf::{BsdfRef, Lobe, OutgoingBsdf, TransportMode, ALL};
use crate::geometry::{Vec3, INV_PI};
use crate::spectrum::Rgb;
use rayon::prelude::*;

/// The coarser bins of the gather have cells of 2^GATHER_COARSENING §4.2's cells per axis.
/// §4.2's cells are about the largest radius wide, so a visible point's box p ± r covers two
/// or three of them per axis (about 19 in all), and where photons are sparse most of them are
/// empty: probing them is then most of the gather. Cells twice as wide cover one or two per
/// axis, for the photons of a larger volume; where photons are dense that costs more than the
/// probes save. [`PhotonBins::build_best`] chooses per batch. Either way the same photons
/// pass the distance test (the cell map is monotone); only the order in which a pixel's
/// photons are summed changes with the choice.
pub const GATHER_COARSENING: u32 = 1;

/// Every how many visible points [`coarse_is_cheaper`] samples.
pub const COST_SAMPLE: usize = 37;

/// True when gathering from bins coarsened by `shift` is estimated cheaper than from `bins`
/// (counted on `fine`). Over every [`COST_SAMPLE`]th visible point: the cells its box covers
/// in either grid, and the hits of its occupied fine buckets, taken for the coarse grid as
/// spread evenly over the larger volume its coarse cells cover, each weighed by what the
/// gather's loops spend on it (instructions, measured).
fn coarse_is_cheaper(
    fine: &GridShape,
    shift: u32,
    bins: &PhotonBins,
    vps: &[VisiblePoint],
    radii: &[f32],
) -> bool {
    const PROBE: f64 = 12.0;
    const CHECK: f64 = 8.0;
    let (mut cost_fine, mut cost_coarse) = (0.0, 0.0);
    for (vp, &r) in vps.iter().zip(radii).step_by(COST_SAMPLE) {
        if vp.beta.is_black() {
            continue;
        }
        let (lo, hi) = fine.cell_range(vp.p, r);
        let (mut probes, mut checks) = (0u32, 0u32);
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    probes += 1;
                    if let Some(b) = bins.occupied_bucket(cell_hash([x, y, z])) {
                        checks += bins.bucket_len(b);
                    }
                }
            }
        }
        let blocks: i32 = (0..3)
            .map(|i| (hi[i] >> shift) - (lo[i] >> shift) + 1)
            .product();
        let volume = f64::from(blocks) * f64::from(1u32 << (3 * shift)) / f64::from(probes);
        cost_fine += PROBE * f64::from(probes) + CHECK * f64::from(checks);
        cost_coarse += PROBE * f64::from(blocks) + CHECK * f64::from(checks) * volume;
    }
    cost_coarse < cost_fine
}

/// A photon arriving at a surface (from its second hit on).
#[derive(Clone, Copy, Debug, Default)]
pub struct PhotonHit {
    /// position
    pub p: Vec3,
    /// direction towards where the photon came from (−ray.d)
    pub wi: Vec3,
    /// photon weight β
    pub beta: Rgb,
    /// grid cell
    pub cell: [i32; 3],
}

/// A photon hit as the photon pass records it, before binning: its cell is found again from
/// `p` when it is binned (the same cell; 36 bytes instead of 48 while two copies of the
/// hits exist).
#[derive(Clone, Copy, Debug, Default)]
pub struct StagedHit {
    /// position
    pub p: Vec3,
    /// direction towards where the photon came from (−ray.d)
    pub wi: Vec3,
    /// photon weight β
    pub beta: Rgb,
}

/// Photon hits binned by bucket. Buffers are reused between batches.
#[derive(Debug, Default)]
pub struct PhotonBins {
    offsets: Vec<u32>,
    hits: Vec<PhotonHit>,
    cursor: Vec<u32>,
    /// one bit per bucket: set when it holds a hit (a small table that stays in cache, so
    /// that the many empty buckets a visible point's box covers cost no offset lookups)
    occupied: Vec<u64>,
    /// 64 − log2(number of buckets)
    shift: u32,
}

/// §4.2's cell hash before the reduction to a table size.
#[inline(always)]
fn cell_hash(cell: [i32; 3]) -> u64 {
    let x = (cell[0] as i64 as u64).wrapping_mul(73856093);
    let y = (cell[1] as i64 as u64).wrapping_mul(19349663);
    let z = (cell[2] as i64 as u64).wrapping_mul(83492791);
    x ^ y ^ z
}

/// Bucket of a cell hash among `2^(64 - shift)`: Fibonacci hashing (the high bits of the
/// product depend on every bit of the hash).
#[inline(always)]
fn bucket_of(hash: u64, shift: u32) -> usize {
    (hash.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> shift) as usize
}

impl PhotonBins {
    /// Bin hits (given as per-chunk vectors, in photon order) by bucket. Returns the number
    /// of hits.
    pub fn build<'h, C>(&mut self, shape: &GridShape, chunks: C) -> usize
    where
        C: Iterator<Item = &'h [StagedHit]> + Clone,
    {
        self.count(shape, chunks.clone());
        self.scatter(shape, chunks)
    }

    /// Bins the hits on `fine` or on `fine.coarsened(shift)`, whichever is estimated cheaper
    /// to gather from for these visible points ([`coarse_is_cheaper`]), and returns that
    /// shape. The choice depends on this batch alone, so a resumed render or a shard makes
    /// the same one.
    pub fn build_best<'h, C>(
        &mut self,
        fine: &GridShape,
        shift: u32,
        vps: &[VisiblePoint],
        radii: &[f32],
        chunks: C,
    ) -> GridShape
    where
        C: Iterator<Item = &'h [StagedHit]> + Clone,
    {
        self.count(fine, chunks.clone());
        let shape = if coarse_is_cheaper(fine, shift, self, vps, radii) {
            let coarse = fine.coarsened(shift);
            self.count(&coarse, chunks.clone());
            coarse
        } else {
            *fine
        };
        self.scatter(&shape, chunks);
        shape
    }

    /// The counting half of [`Self::build`]: bucket sizes, offsets and occupancy.
    fn count<'h, C>(&mut self, shape: &GridShape, chunks: C)
    where
        C: Iterator<Item = &'h [StagedHit]>,
    {
        let n = shape.hash_size.max(2).next_power_of_two();
        self.shift = 64 - n.trailing_zeros();
        self.offsets.clear();
        self.offsets.resize(n + 1, 0);
        for c in chunks {
            for h in c {
                let b = self.bucket_index(shape.cell(h.p));
                self.offsets[b + 1] += 1;
            }
        }
        self.occupied.clear();
        self.occupied.resize(n.div_ceil(64), 0);
        for i in 0..n {
            if self.offsets[i + 1] != 0 {
                self.occupied[i / 64] |= 1 << (i % 64);
            }
            self.offsets[i + 1] += self.offsets[i];
        }
    }

    /// The second half of [`Self::build`] (after [`Self::count`] on the same shape): the hits
    /// in bucket order. Returns their number.
    fn scatter<'h, C>(&mut self, shape: &GridShape, chunks: C) -> usize
    where
        C: Iterator<Item = &'h [StagedHit]>,
    {
        let n = self.offsets.len() - 1;
        let total = self.offsets[n] as usize;
        self.hits.clear();
        self.hits.resize(total, PhotonHit::default());
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.offsets[..n]);
        for c in chunks {
            for h in c {
                let cell = shape.cell(h.p);
                let b = self.bucket_index(cell);
                let slot = self.cursor[b] as usize;
                self.cursor[b] += 1;
                self.hits[slot] = PhotonHit {
                    p: h.p,
                    wi: h.wi,
                    beta: h.beta,
                    cell,
                };
            }
        }
        total
    }

    /// The bucket index of a cell.
    #[inline(always)]
    pub fn bucket_index(&self, cell: [i32; 3]) -> usize {
        bucket_of(cell_hash(cell), self.shift)
    }

    /// The hits binned with a cell's bucket (hits of other cells included).
    #[inline(always)]
    pub fn bucket(&self, cell: [i32; 3]) -> &[PhotonHit] {
        self.bucket_of_hash(cell_hash(cell))
    }

    /// [`Self::bucket`] for a cell's hash.
    #[inline(always)]
    pub fn bucket_of_hash(&self, hash: u64) -> &[PhotonHit] {
        match self.occupied_bucket(hash) {
            Some(b) => self.bucket_at(b),
            None => &[],
        }
    }

    /// The bucket of a cell's hash if it holds a hit.
    #[inline(always)]
    fn occupied_bucket(&self, hash: u64) -> Option<usize> {
        let b = bucket_of(hash, self.shift);
        let word = self.occupied.get(b / 64).copied().unwrap_or(0);
        (word >> (b % 64) & 1 != 0).then_some(b)
    }

    /// The hits of bucket `b`.
    #[inline(always)]
    fn bucket_at(&self, b: usize) -> &[PhotonHit] {
        &self.hits[self.offsets[b] as usize..self.offsets[b + 1] as usize]
    }

    /// How many hits bucket `b` holds (known once they are counted, before they are placed).
    #[inline(always)]
    fn bucket_len(&self, b: usize) -> u32 {
        self.offsets[b + 1] - self.offsets[b]
    }
}

/// The grid cells that some visible point's search box covers (one bit per bucket of the
/// cell hash, so a hash collision can mark a cell that no box covers: a slight
/// overestimate, only used to judge where photons are useful).
#[derive(Debug, Default)]
pub struct CoveredCells {
    bits: Vec<u64>,
    shift: u32,
}

impl CoveredCells {
    /// Marks the cells of every visible point's box p ± r.
    pub fn build(&mut self, shape: &GridShape, vps: &[VisiblePoint], radii: &[f32]) {
        let n = shape.hash_size.max(2).next_power_of_two();
        self.shift = 64 - n.trailing_zeros();
        self.bits.clear();
        self.bits.resize(n.div_ceil(64), 0);
        // Neighbouring pixels' boxes often cover the very same cells: a box equal to the
        // last one marked marks nothing new.
        let mut last = None;
        for (vp, &r) in vps.iter().zip(radii) {
            if vp.beta.is_black() {
                continue;
            }
            let (lo, hi) = shape.cell_range(vp.p, r);
            if last == Some((lo, hi)) {
                continue;
            }
            last = Some((lo, hi));
            for z in lo[2]..hi[2] + 1 {
                for y in lo[1]..hi[1] + 1 {
                    for x in lo[0]..hi[0] + 1 {
                        let b = bucket_of(cell_hash([x, y, z]), self.shift);
                        self.bits[b / 64] |= 1 << (b % 64);
                    }
                }
            }
        }
    }

    /// True when some visible point's box may cover `cell`.
    #[inline(always)]
    pub fn contains(&self, cell: [i32; 3]) -> bool {
        if self.bits.is_empty() {
            return false;
        }
        let b = bucket_of(cell_hash(cell), self.shift);
        self.bits[b / 64] & (1 << (b % 64)) != 0
    }
}

/// The sum of the reflectances when every lobe is Lambertian (the common case, whose BSDF
/// is the same for all photon directions on the reflecting side).
#[inline]
pub fn lambertian_only(lobes: &[Lobe]) -> Option<Rgb> {
    let mut r = Rgb::BLACK;
    for l in lobes {
        match l {
            Lobe::Lambertian { r: lr } => r += *lr,
            _ => return None,
        }
    }
    Some(r)
}

/// Gather this batch's photons for one visible point: returns (Σ β·f, count) and adds to
/// `stats.checks`, `stats.deposits` and `stats.cells`.
///
/// Most of the cells a box covers hold no photon (a few thousand photon hits against hundreds
/// of thousands of visible points), so the walk over them is a tight loop over occupancy bits,
/// and what only a deposit needs (the BSDF, the Lambertian shortcut) is set up at the first
/// occupied cell.
#[inline]
pub fn gather(
    shape: &GridShape,
    bins: &PhotonBins,
    vp: &VisiblePoint,
    lobes: &[Lobe],
    radius: f32,
    stats: &mut PhotonStats,
) -> (Rgb, u32) {
    let (lo, hi) = shape.cell_range(vp.p, radius);
    stats.cells += (0..3).map(|i| (hi[i] - lo[i] + 1) as u64).product::<u64>();
    let mut deposit: Option<Deposit> = None;
    // The hash of §4.2 is an xor of per-axis products: hoist each axis's part out of the
    // loops over the box's cells.
    let mut z = lo[2];
    while z <= hi[2] {
        let hz = (z as i64 as u64).wrapping_mul(83492791);
        let mut y = lo[1];
        while y <= hi[1] {
            let hyz = hz ^ (y as i64 as u64).wrapping_mul(19349663);
            let mut x = lo[0];
            while x <= hi[0] {
                let b = bins.occupied_bucket(hyz ^ (x as i64 as u64).wrapping_mul(73856093));
                if let Some(b) = b {
                    let d = deposit.get_or_insert_with(|| Deposit::new(vp, lobes, radius));
                    let hits = bins.bucket_at(b);
                    stats.checks += hits.len() as u64;
                    d.add(hits, [x, y, z]);
                }
                x += 1;
            }
            y += 1;
        }
        z += 1;
    }
    match deposit {
        Some(d) => {
            stats.deposits += d.m as u64;
            d.finish()
        }
        None => (Rgb::BLACK, 0),
    }
}

/// One visible point's sums over the photons of its cells (see [`gather`]).
struct Deposit<'a> {
    vp: &'a VisiblePoint,
    r2: f32,
    ng: Vec3,
    wo_ng: f32,
    bsdf: PhotonBsdf<'a>,
    phi: Rgb,
    sum_beta_reflect: Rgb,
    m: u32,
}

/// How a visible point's BSDF weighs its photons.
enum PhotonBsdf<'a> {
    /// Lambertian lobes only, of summed reflectance r: f = r/π for every photon on the
    /// reflecting side, so the photons' β are summed and multiplied once.
    Diffuse(Rgb),
    /// Any other BSDF, with what depends on ωo found once.
    Outgoing(OutgoingBsdf<'a>),
    /// More lobes than [`OutgoingBsdf`] takes (no BSDF has that many).
    General(BsdfRef<'a>),
}

impl<'a> Deposit<'a> {
    fn new(vp: &'a VisiblePoint, lobes: &'a [Lobe], radius: f32) -> Deposit<'a> {
        let ng = vp.geo.ng;
        let full = BsdfRef {
            geo: &vp.geo,
            lobes,
            mode: TransportMode::Radiance,
        };
        let bsdf = match lambertian_only(lobes) {
            Some(r) => PhotonBsdf::Diffuse(r),
            None => match full.outgoing(vp.wo, ALL) {
                Some(o) => PhotonBsdf::Outgoing(o),
                None => PhotonBsdf::General(full),
            },
        };
        Deposit {
            vp,
            r2: radius * radius,
            ng,
            wo_ng: vp.wo.dot(ng),
            bsdf,
            phi: Rgb::BLACK,
            sum_beta_reflect: Rgb::BLACK,
            m: 0,
        }
    }

    /// Adds the photons of `hits` (a bucket) that lie in `cell` and within the radius (one
    /// loop per kind of BSDF, so that the diffuse one stays a plain sum).
    #[inline]
    fn add(&mut self, hits: &[PhotonHit], cell: [i32; 3]) {
        let (p, r2) = (self.vp.p, self.r2);
        let outside = move |h: &&PhotonHit| h.cell != cell || h.p.distance_squared(p) > r2;
        let near = hits.iter().filter(move |h| !outside(h));
        let mut m = 0;
        match &self.bsdf {
            PhotonBsdf::Diffuse(_) => {
                // Lambertian lobes reflect only: f = Σr/π when ωi and ωo are on the same
                // side of the geometric normal (and ωo is not grazing).
                let mut sum = self.sum_beta_reflect;
                for h in near {
                    m += 1;
                    if h.wi.dot(self.ng) * self.wo_ng > 0.0 {
                        sum += h.beta;
                    }
                }
                self.sum_beta_reflect = sum;
            }
            PhotonBsdf::Outgoing(o) => {
                let mut phi = self.phi;
                for h in near {
                    m += 1;
                    phi += h.beta * o.f(h.wi);
                }
                self.phi = phi;
            }
            PhotonBsdf::General(b) => {
                let mut phi = self.phi;
                for h in near {
                    m += 1;
                    phi += h.beta * b.f(self.vp.wo, h.wi, ALL);
                }
                self.phi = phi;
            }
        }
        self.m += m;
    }

    fn finish(self) -> (Rgb, u32) {
        let mut phi = self.phi;
        if let PhotonBsdf::Diffuse(r) = self.bsdf {
            if self.vp.wo.dot(self.vp.geo.frame.z) != 0.0 {
                phi += self.sum_beta_reflect * (r * INV_PI);
            }
        }
        (phi, self.m)
    }
}

/// Gather a batch for all pixels, adding into the per-pixel accumulators.
pub fn gather_all(
    shape: &GridShape,
    bins: &PhotonBins,
    vps: &[VisiblePoint],
    tiles: &[super::camera_pass::TileScratch],
    radii: &[f32],
    acc: &mut [(Rgb, u32)],
) -> PhotonStats {
    acc.par_iter_mut()
        .enumerate()
        .with_min_len(1024)
        .fold(PhotonStats::default, |mut stats, (i, a)| {
            let vp = &vps[i];
            if !vp.beta.is_black() {
                let (phi, m) = gather(shape, bins, vp, vp.lobes(tiles), radii[i], &mut stats);
                a.0 += phi;
                a.1 += m;
            }
            stats
        })
        .reduce(PhotonStats::default, PhotonStats::merge)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::{Bsdf, TransportMode};
    use crate::geometry::vec3;
    use crate::sampling::{uniform_sample_sphere, Rng};

    #[test]
    fn gather_finds_exactly_the_photons_within_radius() {
        let mut rng = Rng::new(5);
        let n_vp = 500;
        let n = vec3(0.0, 0.0, 1.0);
        let lobes_diffuse = [Lobe::Lambertian { r: Rgb::splat(0.7) }];
        let lobes_glossy = [Lobe::MicrofacetReflection {
            r: Rgb::WHITE,
            distrib: crate::bsdf::TrowbridgeReitz::new(0.3, 0.3),
            fresnel: crate::bsdf::Fresnel::NoOp,
        }];
        let frame = Bsdf::new(n, vec3(1.0, 0.0, 0.0), n, TransportMode::Radiance).geo;
        let vps: Vec<(VisiblePoint, f32)> = (0..n_vp)
            .map(|i| {
                let vp = VisiblePoint {
                    p: vec3(rng.uniform(), rng.uniform(), rng.uniform() * 0.2),
                    wo: vec3(0.1, 0.2, 1.0).normalize(),
                    beta: Rgb::WHITE,
                    geo: frame,
                    lobe_start: 0,
                    lobe_count: 1,
                    tile: (i % 2) as u32,
                    footprint: 0.0,
                    ld: Rgb::BLACK,
                };
                (vp, 0.02 + 0.06 * rng.uniform())
            })
            .collect();
        let shape = GridShape::new(n_vp, &|i: usize| Some((vps[i].0.p, vps[i].1))).unwrap();
        let hits: Vec<PhotonHit> = (0..20000)
            .map(|_| {
                let p = vec3(
                    rng.uniform() * 1.1 - 0.05,
                    rng.uniform() * 1.1 - 0.05,
                    rng.uniform() * 0.3 - 0.05,
                );
                PhotonHit {
                    p,
                    wi: uniform_sample_sphere(rng.uniform2()),
                    beta: Rgb::splat(rng.uniform()),
                    cell: shape.to_grid(p).0,
                }
            })
            .filter(|h| shape.to_grid(h.p).1)
            .collect();
        let mut bins = PhotonBins::default();
        // Split into uneven chunks as the photon pass does.
        let staged: Vec<StagedHit> = hits
            .iter()
            .map(|h| StagedHit {
                p: h.p,
                wi: h.wi,
                beta: h.beta,
            })
            .collect();
        let chunks = [staged[..777].to_vec(), staged[777..].to_vec()];
        // §4.2's cells, and blocks of 2³ and 4³ of them (what `build_best` may choose).
        for shape in [shape, shape.coarsened(1), shape.coarsened(2)] {
            bins.build(&shape, chunks.iter().map(Vec::as_slice));
            check_gather(&shape, &bins, &vps, &hits, &lobes_diffuse, &lobes_glossy);
        }
        // `build_best` bins on one of the two and says which.
        let radii: Vec<f32> = vps.iter().map(|v| v.1).collect();
        let points: Vec<VisiblePoint> = vps.iter().map(|v| v.0).collect();
        let chosen = bins.build_best(&shape, 1, &points, &radii, chunks.iter().map(Vec::as_slice));
        // 20,000 photons here are dense (tens per cell): the fine cells win. A hundred are
        // sparse: the coarse ones win, and gather the same.
        assert_eq!(chosen.shift, 0);
        check_gather(&chosen, &bins, &vps, &hits, &lobes_diffuse, &lobes_glossy);
        let few = [staged[..100].to_vec()];
        let chosen = bins.build_best(&shape, 1, &points, &radii, few.iter().map(Vec::as_slice));
        assert_eq!(chosen.shift, 1);
        let few_hits: Vec<PhotonHit> = hits[..100].to_vec();
        check_gather(
            &chosen,
            &bins,
            &vps,
            &few_hits,
            &lobes_diffuse,
            &lobes_glossy,
        );
    }

    fn check_gather(
        shape: &GridShape,
        bins: &PhotonBins,
        vps: &[(VisiblePoint, f32)],
        hits: &[PhotonHit],
        lobes_diffuse: &[Lobe],
        lobes_glossy: &[Lobe],
    ) {
        for (vp, r) in vps {
            let lobes: &[Lobe] = if vp.tile == 0 {
                lobes_diffuse
            } else {
                lobes_glossy
            };
            let mut st = PhotonStats::default();
            let (phi, m) = gather(shape, bins, vp, lobes, *r, &mut st);
            let bsdf = BsdfRef {
                geo: &vp.geo,
                lobes,
                mode: TransportMode::Radiance,
            };
            let mut want_phi = Rgb::BLACK;
            let mut want_m = 0;
            for h in hits {
                if h.p.distance_squared(vp.p) <= r * r {
                    want_m += 1;
                    want_phi += h.beta * bsdf.f(vp.wo, h.wi, ALL);
                }
            }
            assert_eq!(m, want_m);
            assert!(
                (phi.g - want_phi.g).abs() <= 1e-4 * want_phi.g.max(1e-3),
                "{phi:?} vs {want_phi:?}"
            );
        }
    }

    #[test]
    fn covered_cells_hold_every_cell_of_every_box() {
        // Every cell a visible point's box covers is marked; cells far from all boxes mostly
        // are not (a hash collision may mark one).
        let mut rng = Rng::new(9);
        let n = vec3(0.0, 0.0, 1.0);
        let frame = Bsdf::new(n, vec3(1.0, 0.0, 0.0), n, TransportMode::Radiance).geo;
        let vps: Vec<VisiblePoint> = (0..300)
            .map(|i| VisiblePoint {
                // Black points (no visible point) in a far corner must not mark their cells.
                p: if i % 10 == 0 {
                    vec3(0.95, 0.95, 0.95)
                } else {
                    vec3(rng.uniform() * 0.5, rng.uniform() * 0.5, rng.uniform())
                },
                wo: n,
                beta: if i % 10 == 0 { Rgb::BLACK } else { Rgb::WHITE },
                geo: frame,
                lobe_start: 0,
                lobe_count: 0,
                tile: 0,
                footprint: 0.0,
                ld: Rgb::BLACK,
            })
            .collect();
        let radii: Vec<f32> = (0..vps.len())
            .map(|_| 0.01 + 0.03 * rng.uniform())
            .collect();
        let mut all = vps.clone();
        all.push(VisiblePoint {
            p: Vec3::splat(1.0),
            ..vps[1]
        });
        // A hash table far larger than the covered cells (the grid sizes it by the pixel count).
        let shape = GridShape::new(1 << 17, &|i: usize| all.get(i).map(|v| (v.p, 0.04))).unwrap();
        let mut covered = CoveredCells::default();
        assert!(!covered.contains([0, 0, 0]));
        covered.build(&shape, &vps, &radii);
        let mut marked = std::collections::HashSet::new();
        for (vp, &r) in vps.iter().zip(&radii).filter(|(v, _)| !v.beta.is_black()) {
            let (lo, hi) = shape.cell_range(vp.p, r);
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        assert!(covered.contains([x, y, z]), "{x} {y} {z}");
                        marked.insert([x, y, z]);
                    }
                }
            }
        }
        let res = shape.to_grid(Vec3::splat(1.0)).0;
        let (mut far, mut false_marks) = (0, 0);
        for z in 0..=res[2] {
            for y in 0..=res[1] {
                for x in 0..=res[0] {
                    if !marked.contains(&[x, y, z]) {
                        far += 1;
                        false_marks += usize::from(covered.contains([x, y, z]));
                    }
                }
            }
        }
        assert!(far > 1000, "{far}");
        assert!(false_marks * 4 < far, "{false_marks} of {far}");
    }
}
