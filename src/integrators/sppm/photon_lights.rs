//! Which light each photon leaves from: a distribution that puts photons where they are used.
//!
//! The first iteration chooses lights by pbrt-v3's power ([`Light::selection_power`]). After
//! each photon pass, every light's photons are tallied: how much flux they carried when they
//! left (Σ β₀), and how much of it arrived where visible points are (Σ β over the hits in
//! grid cells that some visible point's search box covers) — so f = useful / emitted is the
//! share of the light's flux that lands where it can be seen, independent of how often the
//! light was chosen. The useful flux of a light is then its exact power times f, and the next
//! iteration chooses lights by an even mixture of that and the power distribution (a floor: a
//! light with power is never left out, and a light whose photons have not yet been seen keeps
//! being tried). Tallies accumulate over all iterations so far.
//!
//! Each photon's weight divides by the probability actually used for it, so every iteration
//! stays an unbiased estimate and SPPM's convergence is untouched; the tallies are summed in
//! photon order, so the distribution (and the image) is the same for any number of threads.

use crate::lights::Light;
use crate::sampling::Distribution1D;

/// Weight of the tallied useful flux in the mixture (the rest is the power distribution):
/// on the benchmark scenes 0.5 did better than 0.75 everywhere (a light whose photons are
/// useful by flux, a spotlight's caustic, is not always the one whose photons the image
/// lacks most).
const USEFUL_WEIGHT: f64 = 0.5;

/// Per-light tallies of some photons (one work chunk, or the whole render).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LightTally {
    /// photons that left each light
    pub shot: Vec<u64>,
    /// of those, photons that arrived at least once where a visible point could see them
    pub reached: Vec<u64>,
    /// Σ luminance of the photons' weights as they left
    pub emitted: Vec<f64>,
    /// Σ luminance of the photons' weights at the hits where visible points could see them
    pub useful: Vec<f64>,
}

impl LightTally {
    /// Zero tallies for `n` lights.
    pub fn new(n: usize) -> LightTally {
        LightTally {
            shot: vec![0; n],
            reached: vec![0; n],
            emitted: vec![0.0; n],
            useful: vec![0.0; n],
        }
    }

    /// Zero tallies again (the same lights; nothing is allocated).
    pub fn reset(&mut self) {
        self.shot.fill(0);
        self.reached.fill(0);
        self.emitted.fill(0.0);
        self.useful.fill(0.0);
    }

    /// Adds another tally (in a fixed order, so that sums do not depend on threads).
    pub fn add(&mut self, o: &LightTally) {
        for (a, b) in self.shot.iter_mut().zip(&o.shot) {
            *a += b;
        }
        for (a, b) in self.reached.iter_mut().zip(&o.reached) {
            *a += b;
        }
        for (a, b) in self.emitted.iter_mut().zip(&o.emitted) {
            *a += b;
        }
        for (a, b) in self.useful.iter_mut().zip(&o.useful) {
            *a += b;
        }
    }
}

/// The photons' light choice over a render.
#[derive(Clone, Debug)]
pub struct PhotonLights {
    /// pbrt-v3's power of each light (luminance; 0 for lights that cannot emit)
    selection: Vec<f64>,
    /// the exact emitted power of each light (luminance)
    exact: Vec<f64>,
    /// adapt to the tallies (`adaptivelights`)
    adaptive: bool,
    /// everything tallied so far
    pub total: LightTally,
    /// the distribution of the coming iteration
    distr: Distribution1D,
    /// its probabilities
    probabilities: Vec<f64>,
    /// the weights of the next distribution, and those scaled to sum to 1 (kept, so that
    /// following the tallies allocates nothing)
    weights: Vec<f64>,
    scaled: Vec<f32>,
}

fn finite_nonneg(v: f32) -> f64 {
    if v.is_finite() && v > 0.0 {
        v as f64
    } else {
        0.0
    }
}

impl PhotonLights {
    /// The first iteration's distribution (by pbrt-v3's power).
    pub fn new(lights: &[Light], adaptive: bool) -> PhotonLights {
        let selection: Vec<f64> = lights
            .iter()
            .map(|l| finite_nonneg(l.selection_power().luminance()))
            .collect();
        let exact: Vec<f64> = lights
            .iter()
            .map(|l| finite_nonneg(l.power().luminance()))
            .collect();
        let mut p = PhotonLights {
            total: LightTally::new(lights.len()),
            distr: Distribution1D::new(&[1.0]),
            probabilities: Vec::new(),
            weights: Vec::new(),
            scaled: Vec::new(),
            selection,
            exact,
            adaptive,
        };
        p.weights.clone_from(&p.selection);
        p.set();
        p
    }

    /// The distribution of `self.weights`.
    fn set(&mut self) {
        let sum: f64 = self.weights.iter().sum();
        self.scaled.clear();
        self.scaled
            .extend(self.weights.iter().map(|&v| (v / sum) as f32));
        self.distr.rebuild(&self.scaled);
        self.probabilities.clear();
        for i in 0..self.scaled.len() {
            self.probabilities.push(self.distr.discrete_pdf(i) as f64);
        }
    }

    /// True when the distribution follows the tallies.
    pub fn adapts(&self) -> bool {
        self.adaptive && self.exact.len() > 1
    }

    /// The distribution to choose photons' lights from this iteration.
    pub fn distribution(&self) -> &Distribution1D {
        &self.distr
    }

    /// The current selection probabilities.
    pub fn probabilities(&self) -> &[f64] {
        &self.probabilities
    }

    /// Adds an iteration's tallies and prepares the next iteration's distribution.
    pub fn update(&mut self, iteration: &LightTally) {
        self.total.add(iteration);
        self.follow_tallies();
    }

    /// The state of a checkpoint: everything tallied so far (the distribution follows).
    pub fn restore(&mut self, total: LightTally) {
        self.total = total;
        self.weights.clone_from(&self.selection);
        self.set();
        self.follow_tallies();
    }

    /// The distribution of the tallies so far (unchanged while they say nothing).
    fn follow_tallies(&mut self) {
        if !self.adapts() {
            return;
        }
        let sel_sum: f64 = self.selection.iter().sum();
        let useful = |l: usize| {
            let e = self.total.emitted[l];
            if e > 0.0 {
                self.exact[l] * self.total.useful[l] / e
            } else {
                0.0
            }
        };
        let useful_sum: f64 = (0..self.exact.len()).map(useful).sum();
        if !(useful_sum > 0.0 && useful_sum.is_finite() && sel_sum > 0.0) {
            return;
        }
        let mut weights = std::mem::take(&mut self.weights);
        weights.clear();
        weights.extend((0..self.exact.len()).map(|l| {
            USEFUL_WEIGHT * useful(l) / useful_sum
                + (1.0 - USEFUL_WEIGHT) * self.selection[l] / sel_sum
        }));
        self.weights = weights;
        self.set();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec3;
    use crate::spectrum::Rgb;

    fn two_points() -> Vec<Light> {
        vec![
            Light::Point {
                p: vec3(0.0, 0.0, 0.0),
                i: Rgb::splat(1.0),
            },
            Light::Point {
                p: vec3(5.0, 0.0, 0.0),
                i: Rgb::splat(3.0),
            },
        ]
    }

    #[test]
    fn starts_from_power_and_moves_towards_useful_flux() {
        let lights = two_points();
        let mut p = PhotonLights::new(&lights, true);
        assert!((p.probabilities()[0] - 0.25).abs() < 1e-6);
        // Light 0's photons are all useful, light 1's never.
        let mut t = LightTally::new(2);
        t.shot = vec![100, 300];
        t.reached = vec![100, 0];
        t.emitted = vec![4.0 * 100.0, 4.0 * 300.0];
        t.useful = vec![4.0 * 100.0, 0.0];
        p.update(&t);
        // 1/2 · 1 + 1/2 · 1/4 for light 0, the floor 1/2 · 3/4 for light 1.
        assert!((p.probabilities()[0] - (0.5 + 0.125)).abs() < 1e-6);
        assert!((p.probabilities()[1] - 0.375).abs() < 1e-6);
        let s: f64 = p.probabilities().iter().sum();
        assert!((s - 1.0).abs() < 1e-6);
    }

    #[test]
    fn off_means_power_throughout() {
        let lights = two_points();
        let mut p = PhotonLights::new(&lights, false);
        let mut t = LightTally::new(2);
        t.emitted = vec![1.0, 1.0];
        t.useful = vec![1.0, 0.0];
        p.update(&t);
        assert!((p.probabilities()[0] - 0.25).abs() < 1e-6);
        assert_eq!(p.total.useful, vec![1.0, 0.0]);
    }

    #[test]
    fn zero_power_lights_are_never_chosen() {
        let mut lights = two_points();
        lights.push(Light::Point {
            p: Vec3::ZERO,
            i: Rgb::BLACK,
        });
        let mut p = PhotonLights::new(&lights, true);
        assert_eq!(p.probabilities()[2], 0.0);
        let mut t = LightTally::new(3);
        t.emitted = vec![1.0, 1.0, 0.0];
        t.useful = vec![1.0, 1.0, 0.0];
        p.update(&t);
        assert_eq!(p.probabilities()[2], 0.0);
    }

    use crate::geometry::Vec3;
}
