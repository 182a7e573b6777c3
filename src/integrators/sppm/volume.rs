//! SPPM in participating media, as `docs/media-sppm.md` derives it: camera paths that
//! scatter in a medium leave a *volume* visible point there (its throughput already holds
//! σs), photons record their medium scattering events of depth ≥ 1 with flux β⁺/σs, and each
//! pixel keeps a second set of statistics (r, N, τ) for its volume visible points, updated
//! with the 3-D rule r³ ← r³ (N + γM)/(N + M) and estimated as τ / (N_p (4/3) π r³).
//!
//! The events of a batch of photons are hashed into cells twice the largest volume radius
//! wide, so that every visible point's ball overlaps at most eight cells, and each volume
//! visible point gathers the events of its cells (no atomics; the sums follow the events'
//! order, so images do not depend on the thread count). `docs/media-sppm.md` §5 describes one
//! grid for both kinds of visible point; two structures give the same results and keep the
//! surface code unchanged.

use super::update::{PixelStats, GAMMA};
use crate::geometry::{Vec3, PI};
use crate::media::HenyeyGreenstein;
use crate::spectrum::Rgb;
use rayon::prelude::*;

/// A pixel's volume visible point of the current iteration (black β: none).
#[derive(Clone, Copy, Debug, Default)]
pub struct VolumePoint {
    /// position
    pub p: Vec3,
    /// direction towards the camera
    pub wo: Vec3,
    /// camera-path throughput, σs(p) included
    pub beta: Rgb,
    /// the medium's Henyey–Greenstein asymmetry
    pub g: f32,
}

/// A photon's scattering event in a medium.
#[derive(Clone, Copy, Debug)]
pub struct VolumePhoton {
    /// position
    pub p: Vec3,
    /// the direction the photon came from (pointing away from `p`)
    pub wi: Vec3,
    /// the photon's weight after the event divided by σs(p) (docs/media-sppm.md §3)
    pub phi: Rgb,
}

/// The volume half of the per-pixel state (tile order, like the surface state).
#[derive(Debug, Default)]
pub struct VolumeState {
    /// this iteration's volume visible points
    pub points: Vec<VolumePoint>,
    /// the persistent statistics (r, N, τ) of each pixel's volume estimate
    pub stats: Vec<PixelStats>,
    /// this iteration's (Φ, M) per pixel
    pub accum: Vec<(Rgb, u32)>,
    /// the events of the batch being gathered, by cell (rebuilt in place for every batch, so
    /// that iterations allocate nothing)
    table: EventTable,
}

impl VolumeState {
    /// The state of `n` pixels with initial radius `r0`; an error if it cannot be allocated.
    pub fn new(n: usize, r0: f32) -> Result<VolumeState, String> {
        let what = "the volume visible points of the film's pixels";
        let stats = PixelStats {
            radius: r0,
            ..Default::default()
        };
        Ok(VolumeState {
            points: crate::memory::try_filled(n, VolumePoint::default(), what)?,
            stats: crate::memory::try_filled(n, stats, what)?,
            accum: crate::memory::try_filled(n, (Rgb::BLACK, 0), what)?,
            table: EventTable::default(),
        })
    }

    /// Bytes per pixel, for the memory check.
    pub const BYTES_PER_PIXEL: usize = std::mem::size_of::<VolumePoint>()
        + std::mem::size_of::<PixelStats>()
        + std::mem::size_of::<(Rgb, u32)>();

    /// Adds the events within each volume visible point's radius to its (Φ, M); returns the
    /// number of (checks, deposits). The events are those of `chunks` batches, `events(c)`
    /// the c-th, taken in order (as one list; they are read where they are).
    pub fn gather<'e, F>(&mut self, chunks: usize, events: F) -> (u64, u64)
    where
        F: Fn(usize) -> &'e [VolumePhoton] + Sync,
    {
        let max_r = self
            .points
            .iter()
            .zip(&self.stats)
            .filter(|(v, _)| !v.beta.is_black())
            .map(|(_, s)| s.radius)
            .fold(0.0f32, f32::max);
        let none = (0..chunks).all(|c| events(c).is_empty());
        if none || !(max_r > 0.0) || !max_r.is_finite() {
            return (0, 0);
        }
        self.table.rebuild(chunks, &events, 2.0 * max_r);
        let table = &self.table;
        self.points
            .par_iter()
            .zip(self.stats.par_iter())
            .zip(self.accum.par_iter_mut())
            .with_min_len(1024)
            .map(|((v, s), acc)| {
                if v.beta.is_black() {
                    return (0, 0);
                }
                let (phi, m, checks) = table.gather(&events, v, s.radius);
                acc.0 += phi;
                acc.1 += m;
                (checks, m as u64)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1))
    }

    /// Frees the event table (after the last photon pass).
    pub fn release_table(&mut self) {
        self.table = EventTable::default();
    }

    /// §4 of docs/media-sppm.md: the 3-D radius and flux update of every pixel with volume
    /// photons this iteration; clears the iteration's points. Returns the number of pixels
    /// whose sums were not finite (their statistics are kept, the sample dropped).
    pub fn update(&mut self) -> u64 {
        self.stats
            .par_iter_mut()
            .zip(self.points.par_iter_mut())
            .zip(self.accum.par_iter_mut())
            .with_min_len(4096)
            .map(|((s, v), acc)| {
                let (phi, m) = *acc;
                let mut bad = 0;
                if m > 0 {
                    let next = update_volume(*s, phi, m, v.beta);
                    if next.tau.is_finite() {
                        *s = next;
                    } else {
                        bad = 1;
                    }
                }
                *acc = (Rgb::BLACK, 0);
                v.beta = Rgb::BLACK;
                bad
            })
            .sum()
    }

    /// Number of volume visible points this iteration.
    pub fn count(&self) -> u64 {
        self.points.iter().filter(|v| !v.beta.is_black()).count() as u64
    }
}

/// One iteration's update of a volume estimate: N ← N + γM, r ← r ((N + γM)/(N + M))^⅓,
/// τ ← (τ + βΦ) (r_new / r)³.
#[inline]
pub fn update_volume(s: PixelStats, phi: Rgb, m: u32, beta: Rgb) -> PixelStats {
    if m == 0 {
        return s;
    }
    let m = m as f32;
    let n_new = s.n + GAMMA * m;
    let ratio = n_new / (s.n + m);
    let r_new = s.radius * ratio.cbrt();
    PixelStats {
        radius: r_new,
        n: n_new,
        tau: (s.tau + beta * phi) * ratio,
    }
}

/// A volume estimate after `photons` photons in all: τ / (N_p (4/3) π r³).
#[inline]
pub fn estimate_volume(s: &PixelStats, photons: f64) -> Rgb {
    let r = s.radius as f64;
    let denom = (photons * 4.0 / 3.0 * PI as f64 * r * r * r) as f32;
    if denom > 0.0 && denom.is_finite() {
        s.tau / denom
    } else {
        Rgb::BLACK
    }
}

/// The events of a batch hashed by cell: `order` lists the events, as (chunk, index), bucket
/// by bucket, `start[b]..start[b + 1]` those of bucket b.
#[derive(Debug, Default)]
struct EventTable {
    cell: f32,
    start: Vec<u32>,
    order: Vec<(u32, u32)>,
    /// scratch of [`Self::rebuild`]: every event's bucket, in event order
    buckets: Vec<u32>,
    /// scratch of [`Self::rebuild`]: the next free place of every bucket
    fill: Vec<u32>,
}

impl EventTable {
    fn cell_of(&self, p: Vec3) -> [i32; 3] {
        let f = |x: f32| (x / self.cell).floor().clamp(-1e9, 1e9) as i32;
        [f(p.x), f(p.y), f(p.z)]
    }

    fn bucket(&self, c: [i32; 3]) -> usize {
        let h = (c[0] as u32 as u64).wrapping_mul(73_856_093)
            ^ (c[1] as u32 as u64).wrapping_mul(19_349_663)
            ^ (c[2] as u32 as u64).wrapping_mul(83_492_791);
        // The bucket count is a power of two: `h % n` as a mask instead of a division.
        (h & (self.start.len() as u64 - 2)) as usize
    }

    /// The table of the events of `chunks` batches with cells `cell` wide, in the memory of
    /// the previous table.
    fn rebuild<'e>(
        &mut self,
        chunks: usize,
        events: &impl Fn(usize) -> &'e [VolumePhoton],
        cell: f32,
    ) {
        let total: usize = (0..chunks).map(|c| events(c).len()).sum();
        let n_buckets = total.next_power_of_two();
        self.cell = cell;
        self.start.clear();
        self.start.resize(n_buckets + 1, 0);
        self.buckets.clear();
        for c in 0..chunks {
            for e in events(c) {
                let b = self.bucket(self.cell_of(e.p));
                self.buckets.push(b as u32);
            }
        }
        for &b in &self.buckets {
            self.start[b as usize + 1] += 1;
        }
        for b in 0..n_buckets {
            self.start[b + 1] += self.start[b];
        }
        self.fill.clear();
        self.fill.extend_from_slice(&self.start);
        self.order.clear();
        self.order.resize(total, (0, 0));
        let mut k = 0;
        for c in 0..chunks {
            for i in 0..events(c).len() {
                let b = self.buckets[k] as usize;
                k += 1;
                self.order[self.fill[b] as usize] = (c as u32, i as u32);
                self.fill[b] += 1;
            }
        }
    }

    /// (Σ Φ p(ωo, ωi), count, checks) of the events within `r` of the visible point.
    fn gather<'e>(
        &self,
        events: &impl Fn(usize) -> &'e [VolumePhoton],
        v: &VolumePoint,
        r: f32,
    ) -> (Rgb, u32, u64) {
        let phase = HenyeyGreenstein::new(v.g);
        let lo = self.cell_of(v.p - Vec3::splat(r));
        let hi = self.cell_of(v.p + Vec3::splat(r));
        let (mut phi, mut m, mut checks) = (Rgb::BLACK, 0u32, 0u64);
        let r2 = r * r;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let c = [x, y, z];
                    let b = self.bucket(c);
                    for &(ch, i) in &self.order[self.start[b] as usize..self.start[b + 1] as usize]
                    {
                        let e = &events(ch as usize)[i as usize];
                        checks += 1;
                        // Buckets are shared by colliding cells: count an event in its own
                        // cell only.
                        if e.p.distance_squared(v.p) > r2 || self.cell_of(e.p) != c {
                            continue;
                        }
                        phi += e.phi * phase.p(v.wo, e.wi);
                        m += 1;
                    }
                }
            }
        }
        (phi, m, checks)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec3;
    use crate::sampling::{uniform_sample_sphere, Rng};

    #[test]
    fn update_keeps_the_photon_density_per_volume() {
        // A constant density of ρ events per unit volume per iteration, each of flux Φ:
        // the estimate must converge to ρ Φ p (with isotropic p = 1/4π) while r shrinks.
        let rho = 2000.0f32;
        let flux = 0.01f32;
        let mut s = PixelStats {
            radius: 0.5,
            ..Default::default()
        };
        let mut prev = s.radius;
        for it in 1..=40u64 {
            let vol = 4.0 / 3.0 * PI * s.radius.powi(3);
            let m = (rho * vol).round() as u32;
            s = update_volume(s, Rgb::splat(flux * m as f32), m, Rgb::WHITE);
            assert!(s.radius < prev);
            prev = s.radius;
            let l = estimate_volume(&s, it as f64);
            assert!(
                (l.r - rho * flux).abs() / (rho * flux) < 0.05,
                "it {it}: {}",
                l.r
            );
        }
    }

    #[test]
    fn gather_finds_exactly_the_events_within_the_radius() {
        let mut rng = Rng::new(3);
        let events: Vec<VolumePhoton> = (0..20_000)
            .map(|_| VolumePhoton {
                p: vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 4.0 - Vec3::splat(2.0),
                wi: uniform_sample_sphere(rng.uniform2()),
                phi: Rgb::WHITE,
            })
            .collect();
        let mut st = VolumeState::new(50, 0.0).unwrap();
        for i in 0..50 {
            st.points[i] = VolumePoint {
                p: vec3(rng.uniform(), rng.uniform(), rng.uniform()) * 3.0 - Vec3::splat(1.5),
                wo: uniform_sample_sphere(rng.uniform2()),
                beta: Rgb::WHITE,
                g: 0.4,
            };
            st.stats[i].radius = 0.05 + 0.3 * rng.uniform();
        }
        st.points[7].beta = Rgb::BLACK;
        // In three batches, one of them empty; the table is built twice, the second time in
        // the memory of the first, after a gather of a different batch.
        let batches: [&[VolumePhoton]; 3] = [&events[..7000], &[], &events[7000..]];
        st.gather(1, |_| &events[..100]);
        st.accum.fill((Rgb::BLACK, 0));
        st.gather(3, |c| batches[c]);
        for i in 0..50 {
            let v = &st.points[i];
            let r = st.stats[i].radius;
            let (mut phi, mut m) = (0.0f32, 0u32);
            if !v.beta.is_black() {
                for e in events.iter().filter(|e| e.p.distance_squared(v.p) <= r * r) {
                    phi += HenyeyGreenstein::new(v.g).p(v.wo, e.wi);
                    m += 1;
                }
            }
            assert_eq!(st.accum[i].1, m, "point {i}");
            assert!((st.accum[i].0.r - phi).abs() <= 1e-4 * phi.max(1.0));
        }
    }
}
