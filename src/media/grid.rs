//! pbrt-v3's `"heterogeneous"` medium: σa and σs scaled by a trilinearly interpolated
//! density grid.
//!
//! Scene syntax: `MakeNamedMedium "smoke" "string type" "heterogeneous" "integer nx" 64
//! "integer ny" 64 "integer nz" 64 "float density" [ ... ] "point p0" [0 0 0]
//! "point p1" [1 1 1] "rgb sigma_a" [..] "rgb sigma_s" [..] "float scale" 1 "float g" 0`.
//! The builder multiplies σa and σs by `scale` and passes the current transformation matrix
//! of the declaration as the medium-to-world transform (its inverse is stored here).
//!
//! **Density.** Values are stored x fastest: `density[(z · ny + y) · nx + x]`. A medium-space
//! point p is mapped to `u = (p − p0) / (p1 − p0)` in [0, 1]³; voxel (x, y, z) sits at the
//! cell centre `((x + ½)/nx, (y + ½)/ny, (z + ½)/nz)`, so the lookup interpolates trilinearly
//! at `s = u · n − ½` between the voxels `floor(s)` and `floor(s) + 1`, a voxel outside the grid
//! counting as 0 (pbrt-v3's convention: the density fades toward 0 over the outer half voxel).
//! Outside the box the density is 0 (pbrt-v3 clips rays to the box, to the same effect).
//!
//! **Transport.** A coarse *majorant grid* (at most 16 cells per axis) stores, per cell, the
//! largest density the lookup can return in the region it covers (the voxels under it plus
//! one more on each side, since interpolation reaches the next voxel, plus one for rounding).
//! A 3-D DDA walks the ray through it; in each cell the scalar majorant is
//! `μ = max_c σt,c · maxdensity(cell)` and tentative collisions are exponential with rate μ,
//! so empty cells (μ = 0) cost nothing. `sample` uses spectral tracking (Kutz, Habel, Li and
//! Novák, "Spectral and Decomposition Tracking for Rendering Heterogeneous Volumes",
//! SIGGRAPH 2017): at each tentative collision an event — scatter, null or absorb — is chosen
//! with probability proportional to the throughput-weighted averages `avg(w · σs(x))`,
//! `avg(w · σn(x))`, `avg(w · σa(x))`, with `σn = μ − σt(x)`, and the Rgb throughput is
//! multiplied by `σ_event(x) / (μ · P_event)`. `tr` uses ratio tracking (Novák, Selle and
//! Jarosz 2014), `T_c *= 1 − σt,c(x)/μ` per channel, with Russian roulette once every channel
//! of T is below 0.1. Both are unbiased for any σt colour; pbrt-v3 instead tracks the first
//! channel of σt only (correct for grey σt alone) with one global majorant.

use super::{validate_coefficients, MediumSample};
use crate::geometry::{vec3, Ray, Transform, Vec3};
use crate::sampling::Rng;
use crate::spectrum::Rgb;

/// Largest majorant-grid resolution per axis.
const MAJORANT_RES: usize = 16;
/// Ratio tracking plays Russian roulette once every channel of T is below this.
const RR_THRESHOLD: f32 = 0.1;

#[cfg(test)]
thread_local! {
    /// Density lookups made by the transport functions on this thread (tests only).
    pub(crate) static LOOKUPS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// A density grid over the medium-space box p0..p1 (see the module header).
#[derive(Clone, Debug, PartialEq)]
pub struct DensityGrid {
    /// voxels along x
    pub nx: usize,
    /// voxels along y
    pub ny: usize,
    /// voxels along z
    pub nz: usize,
    /// `nx · ny · nz` densities, x fastest
    pub values: Vec<f32>,
    /// the box's lower corner (medium space)
    pub p0: Vec3,
    /// the box's upper corner (medium space)
    pub p1: Vec3,
}

impl DensityGrid {
    /// Checks the grid as a scene gives it: every resolution at least 1, `nx · ny · nz`
    /// values, all finite and non-negative, and `p0 < p1` on every axis. The message uses
    /// pbrt-v3's parameter names.
    pub fn validate(&self) -> Result<(), String> {
        let (nx, ny, nz) = (self.nx, self.ny, self.nz);
        if nx == 0 || ny == 0 || nz == 0 {
            return Err(format!(
                "\"nx\", \"ny\" and \"nz\" must be at least 1, found {nx}, {ny}, {nz}"
            ));
        }
        let want = nx.checked_mul(ny).and_then(|v| v.checked_mul(nz));
        if want != Some(self.values.len()) {
            return Err(format!(
                "\"density\" has {} values but nx·ny·nz = {nx}·{ny}·{nz} needs {}",
                self.values.len(),
                want.map_or("more than can be stored".to_string(), |v| v.to_string())
            ));
        }
        if let Some((i, v)) = self
            .values
            .iter()
            .enumerate()
            .find(|(_, v)| !(**v >= 0.0 && v.is_finite()))
        {
            return Err(format!(
                "\"density\" value {i} is {v}: densities must be finite and non-negative"
            ));
        }
        self.validate_box()
    }

    fn validate_box(&self) -> Result<(), String> {
        let (a, b) = (self.p0, self.p1);
        let ordered = (0..3).all(|i| a[i] < b[i]) && a.is_finite() && b.is_finite();
        if !ordered {
            return Err(format!(
                "\"p0\" must be below \"p1\" on every axis (both finite), found p0 = ({}, {}, {}) \
                 and p1 = ({}, {}, {})",
                a.x, a.y, a.z, b.x, b.y, b.z
            ));
        }
        Ok(())
    }

    /// The voxel value, 0 outside the grid.
    #[inline]
    fn voxel(&self, x: i64, y: i64, z: i64) -> f32 {
        let (nx, ny, nz) = (self.nx as i64, self.ny as i64, self.nz as i64);
        if x < 0 || y < 0 || z < 0 || x >= nx || y >= ny || z >= nz {
            return 0.0;
        }
        self.values[((z * ny + y) * nx + x) as usize]
    }

    /// Trilinearly interpolated density at `u` in grid space ([0, 1]³ over p0..p1); 0 outside
    /// the box.
    #[inline]
    pub fn lookup(&self, u: Vec3) -> f32 {
        if !(u.x >= 0.0 && u.x <= 1.0 && u.y >= 0.0 && u.y <= 1.0 && u.z >= 0.0 && u.z <= 1.0) {
            return 0.0;
        }
        let s = vec3(
            u.x * self.nx as f32 - 0.5,
            u.y * self.ny as f32 - 0.5,
            u.z * self.nz as f32 - 0.5,
        );
        let f = vec3(s.x.floor(), s.y.floor(), s.z.floor());
        let (i, j, k) = (f.x as i64, f.y as i64, f.z as i64);
        let w = s - f;
        let lerp = |t: f32, a: f32, b: f32| a + t * (b - a);
        let row = |y: i64, z: i64| lerp(w.x, self.voxel(i, y, z), self.voxel(i + 1, y, z));
        let slab = |z: i64| lerp(w.y, row(j, z), row(j + 1, z));
        lerp(w.z, slab(k), slab(k + 1))
    }
}

/// Per coarse cell, the largest density the lookup returns in the cell's region.
#[derive(Clone, Debug)]
struct MajorantGrid {
    res: [usize; 3],
    max: Vec<f32>,
}

/// The voxels (inclusive) whose values the lookup may read for coordinates in coarse cell
/// `i` of `res`, on an axis of `n` voxels: widened by one for rounding, clamped to the grid.
fn voxel_range(i: usize, res: usize, n: usize) -> (usize, usize) {
    let lo = (i as f64 * n as f64 / res as f64 - 0.5).floor() as i64 - 1;
    let hi = ((i + 1) as f64 * n as f64 / res as f64 - 0.5).floor() as i64 + 2;
    (lo.max(0) as usize, hi.min(n as i64 - 1) as usize)
}

impl MajorantGrid {
    fn build(grid: &DensityGrid, res: [usize; 3]) -> MajorantGrid {
        let n = [grid.nx, grid.ny, grid.nz];
        let ranges: Vec<Vec<(usize, usize)>> = (0..3)
            .map(|a| (0..res[a]).map(|i| voxel_range(i, res[a], n[a])).collect())
            .collect();
        let mut max = vec![0.0f32; res[0] * res[1] * res[2]];
        for k in 0..res[2] {
            for j in 0..res[1] {
                for i in 0..res[0] {
                    let r = [ranges[0][i], ranges[1][j], ranges[2][k]];
                    max[(k * res[1] + j) * res[0] + i] = Self::max_in(grid, r);
                }
            }
        }
        MajorantGrid { res, max }
    }

    fn max_in(grid: &DensityGrid, r: [(usize, usize); 3]) -> f32 {
        let mut m = 0.0f32;
        for z in r[2].0..=r[2].1 {
            for y in r[1].0..=r[1].1 {
                let row = (z * grid.ny + y) * grid.nx;
                for v in &grid.values[row + r[0].0..=row + r[0].1] {
                    m = m.max(*v);
                }
            }
        }
        m
    }
}

/// A 3-D DDA over the majorant grid: yields `(t_a, t_b, cell)` for each cell the grid-space
/// ray `o + d t` crosses within `[t0, t1)`.
struct Dda {
    cell: [i64; 3],
    step: [i64; 3],
    next: [f32; 3],
    delta: [f32; 3],
    res: [i64; 3],
    t: f32,
    t_end: f32,
}

impl Dda {
    fn new(o: Vec3, d: Vec3, (t0, t1): (f32, f32), res: [usize; 3]) -> Dda {
        let p = o + d * t0;
        let mut dda = Dda {
            cell: [0; 3],
            step: [0; 3],
            next: [f32::INFINITY; 3],
            delta: [f32::INFINITY; 3],
            res: res.map(|r| r as i64),
            t: t0,
            t_end: t1,
        };
        for a in 0..3 {
            let r = res[a] as f32;
            let c = ((p[a] * r).floor() as i64).clamp(0, dda.res[a] - 1);
            dda.cell[a] = c;
            if d[a] > 0.0 {
                dda.step[a] = 1;
                dda.next[a] = t0 + ((c + 1) as f32 / r - p[a]) / d[a];
                dda.delta[a] = 1.0 / (r * d[a]);
            } else if d[a] < 0.0 {
                dda.step[a] = -1;
                dda.next[a] = t0 + (c as f32 / r - p[a]) / d[a];
                dda.delta[a] = -1.0 / (r * d[a]);
            }
        }
        dda
    }
}

impl Iterator for Dda {
    type Item = (f32, f32, usize);

    #[inline]
    fn next(&mut self) -> Option<(f32, f32, usize)> {
        if !(self.t < self.t_end) {
            return None;
        }
        let [cx, cy, cz] = self.cell;
        let index = ((cz * self.res[1] + cy) * self.res[0] + cx) as usize;
        let a = if self.next[0] <= self.next[1] && self.next[0] <= self.next[2] {
            0
        } else if self.next[1] <= self.next[2] {
            1
        } else {
            2
        };
        let t_a = self.t;
        let t_b = self.next[a].min(self.t_end).max(t_a);
        self.t = t_b;
        self.cell[a] += self.step[a];
        self.next[a] += self.delta[a];
        if self.cell[a] < 0 || self.cell[a] >= self.res[a] {
            self.t = self.t_end;
        }
        Some((t_a, t_b, index))
    }
}

/// The parameter range of `o + d t`, `0 ≤ t < t_end`, inside the unit cube.
fn clip_to_unit_cube(o: Vec3, d: Vec3, t_end: f32) -> Option<(f32, f32)> {
    let (mut t0, mut t1) = (0.0f32, t_end);
    for a in 0..3 {
        if d[a] == 0.0 {
            if !(o[a] >= 0.0 && o[a] <= 1.0) {
                return None;
            }
            continue;
        }
        let (ta, tb) = (-o[a] / d[a], (1.0 - o[a]) / d[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    (t0 < t1).then_some((t0, t1))
}

/// A ray in grid space with its world length per unit of `t`.
#[derive(Clone, Copy)]
struct GridRay {
    o: Vec3,
    d: Vec3,
    len: f32,
}

/// A medium whose coefficients are σa and σs times a density grid (see the module header).
#[derive(Clone, Debug)]
pub struct GridMedium {
    sigma_a: Rgb,
    sigma_s: Rgb,
    sigma_t: Rgb,
    max_sigma_t: f32,
    g: f32,
    world_to_medium: Transform,
    inv_diag: Vec3,
    grid: DensityGrid,
    majorant: MajorantGrid,
}

impl GridMedium {
    /// A grid medium with σa and σs (per world unit, `scale` already applied) at density 1,
    /// HG asymmetry `g`, the density `grid`, and the transform from world to medium space (the
    /// inverse of the declaration's CTM). Fails with the message of
    /// [`super::validate_coefficients`] or [`DensityGrid::validate`].
    pub fn new(
        sigma_a: Rgb,
        sigma_s: Rgb,
        g: f32,
        grid: DensityGrid,
        world_to_medium: Transform,
    ) -> Result<GridMedium, String> {
        validate_coefficients(sigma_a, sigma_s, g)?;
        grid.validate()?;
        let res = [grid.nx, grid.ny, grid.nz].map(|n| n.min(MAJORANT_RES));
        let diag = grid.p1 - grid.p0;
        let sigma_t = sigma_a + sigma_s;
        Ok(GridMedium {
            sigma_a,
            sigma_s,
            sigma_t,
            max_sigma_t: sigma_t.max_component(),
            g,
            world_to_medium,
            inv_diag: vec3(1.0 / diag.x, 1.0 / diag.y, 1.0 / diag.z),
            majorant: MajorantGrid::build(&grid, res),
            grid,
        })
    }

    /// The same medium with a majorant grid of `res` cells per axis (each at least 1).
    pub fn with_majorant_resolution(mut self, res: [usize; 3]) -> GridMedium {
        self.majorant = MajorantGrid::build(&self.grid, res.map(|r| r.max(1)));
        self
    }

    /// The HG asymmetry.
    pub fn g(&self) -> f32 {
        self.g
    }

    /// σa at density 1.
    pub fn sigma_a(&self) -> Rgb {
        self.sigma_a
    }

    /// σs at density 1.
    pub fn sigma_s(&self) -> Rgb {
        self.sigma_s
    }

    /// Re-checks the parameters (see [`GridMedium::new`]).
    pub fn validate(&self) -> Result<(), String> {
        validate_coefficients(self.sigma_a, self.sigma_s, self.g)?;
        self.grid.validate()
    }

    /// The density at a world-space point.
    pub fn density_at(&self, p: Vec3) -> f32 {
        self.grid
            .lookup(self.to_grid(self.world_to_medium.point(p)))
    }

    #[inline]
    fn to_grid(&self, p_medium: Vec3) -> Vec3 {
        (p_medium - self.grid.p0).mul_elem(self.inv_diag)
    }

    #[inline]
    fn grid_ray(&self, ray: &Ray) -> GridRay {
        GridRay {
            o: self.to_grid(self.world_to_medium.point(ray.o)),
            d: self.world_to_medium.vector(ray.d).mul_elem(self.inv_diag),
            len: ray.d.length(),
        }
    }

    #[inline]
    fn density(&self, u: Vec3) -> f32 {
        #[cfg(test)]
        LOOKUPS.with(|c| c.set(c.get() + 1));
        self.grid.lookup(u)
    }

    /// Calls `visit(t, density, μ, rng)` at every tentative collision along `ray(t)`,
    /// `0 ≤ t < t_end`, μ being the local majorant per world unit, until `visit` returns
    /// false. Returns whether the walk reached the end of the segment.
    #[inline]
    fn track(
        &self,
        ray: &Ray,
        t_end: f32,
        rng: &mut Rng,
        mut visit: impl FnMut(f32, f32, f32, &mut Rng) -> bool,
    ) -> bool {
        let gr = self.grid_ray(ray);
        let Some(range) = clip_to_unit_cube(gr.o, gr.d, t_end) else {
            return true;
        };
        for (t_a, t_b, cell) in Dda::new(gr.o, gr.d, range, self.majorant.res) {
            let mu = self.max_sigma_t * self.majorant.max[cell];
            if !(mu > 0.0) {
                continue;
            }
            let rate = mu * gr.len;
            let mut t = t_a;
            loop {
                t -= (1.0 - rng.uniform()).ln() / rate;
                if !(t < t_b) {
                    break;
                }
                if !visit(t, self.density(gr.o + gr.d * t), mu, rng) {
                    return false;
                }
            }
        }
        true
    }

    /// Transmittance over `ray(t)`, `0 ≤ t < t_end`: an unbiased ratio-tracking estimate.
    pub fn tr(&self, ray: &Ray, t_end: f32, rng: &mut Rng) -> Rgb {
        let mut tr = Rgb::WHITE;
        let reached = self.track(ray, t_end, rng, |_, density, mu, rng| {
            tr = (Rgb::WHITE - self.sigma_t * (density / mu)).map(|v| v.max(0.0)) * tr;
            let m = tr.max_component();
            if m < RR_THRESHOLD {
                // Survive with probability m; the survivor's weight is divided by m.
                if !(rng.uniform() < m) {
                    return false;
                }
                tr /= m;
            }
            true
        });
        if reached {
            tr
        } else {
            Rgb::BLACK
        }
    }

    /// Free-flight sample over `ray(t)`, `0 ≤ t < t_end`, by spectral tracking (see the module
    /// header and [`MediumSample`]).
    pub fn sample(&self, ray: &Ray, t_end: f32, rng: &mut Rng) -> MediumSample {
        let mut w = Rgb::WHITE;
        let mut event = None;
        let reached = self.track(ray, t_end, rng, |t, density, mu, rng| {
            let (e, f) = self.collide(w, density, mu, rng.uniform());
            w *= f;
            match e {
                Collision::Null => true,
                Collision::Scatter => {
                    event = Some(t);
                    false
                }
                Collision::Absorb => false,
            }
        });
        match event {
            _ if reached => MediumSample::Pass { weight: w },
            Some(t) => MediumSample::Scatter {
                t,
                p: ray.at(t),
                weight: w,
            },
            None => MediumSample::Absorbed,
        }
    }

    /// Chooses the event at a tentative collision with throughput `w` (probabilities ∝ the
    /// w-weighted channel averages of σs, σn, σa) and returns it with the factor
    /// `σ_event(x) / (μ · P_event)` that multiplies `w`.
    #[inline]
    fn collide(&self, w: Rgb, density: f32, mu: f32, u: f32) -> (Collision, Rgb) {
        let ss = self.sigma_s * density;
        let sa = self.sigma_a * density;
        let sn = (Rgb::splat(mu) - self.sigma_t * density).map(|v| v.max(0.0));
        let (ps, pn, pa) = ((w * ss).average(), (w * sn).average(), (w * sa).average());
        let total = ps + pn + pa;
        if !(total > 0.0) {
            return (Collision::Absorb, Rgb::BLACK);
        }
        let u = u * total;
        if u < ps {
            (Collision::Scatter, ss * (total / (mu * ps)))
        } else if u < ps + pn {
            (Collision::Null, sn * (total / (mu * pn)))
        } else {
            (Collision::Absorb, Rgb::BLACK)
        }
    }
}

/// The kind of a tentative collision.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Collision {
    Scatter,
    Null,
    Absorb,
}

#[cfg(test)]
mod tests;
