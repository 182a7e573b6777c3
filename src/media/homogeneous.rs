//! pbrt-v3's `"homogeneous"` medium: constant σa, σs (per world unit) and HG asymmetry `g`.
//!
//! Scene syntax (the builder applies `scale` and `preset` before building this):
//! `MakeNamedMedium "fog" "string type" "homogeneous" "rgb sigma_a" [..] "rgb sigma_s" [..]
//! "float scale" 1 "float g" 0`.
//!
//! Free-flight sampling with a chromatic σt: a channel c is chosen uniformly and the distance
//! s drawn from `σt,c · exp(−σt,c s)`; the pdf actually used is the one-sample-MIS mixture over
//! the channels (Veach's balance heuristic), `pdf(s) = avg_c σt,c Tr_c(s)` for an event and
//! `P(pass) = avg_c Tr_c(L)` for reaching the end at distance L. Dividing by these rather than
//! by the chosen channel's own pdf keeps every channel unbiased, and a channel with σt = 0
//! simply never produces an event.

use super::{validate_coefficients, MediumSample};
use crate::geometry::Ray;
use crate::sampling::Rng;
use crate::spectrum::Rgb;

/// A medium with constant coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct Homogeneous {
    /// absorption coefficient σa, per world unit
    pub sigma_a: Rgb,
    /// scattering coefficient σs, per world unit
    pub sigma_s: Rgb,
    /// Henyey–Greenstein asymmetry
    pub g: f32,
}

/// `exp(−σ · s)` per channel, exactly 1 where σ = 0 (also for s = ∞).
#[inline]
fn attenuation(sigma: Rgb, s: f32) -> Rgb {
    sigma.map(|v| if v == 0.0 { 1.0 } else { (-v * s).exp() })
}

impl Homogeneous {
    /// The extinction coefficient σt = σa + σs.
    #[inline]
    pub fn sigma_t(&self) -> Rgb {
        self.sigma_a + self.sigma_s
    }

    /// Checks the coefficients (see [`super::validate_coefficients`]).
    pub fn validate(&self) -> Result<(), String> {
        validate_coefficients(self.sigma_a, self.sigma_s, self.g)
    }

    /// Transmittance `exp(−σt · |d| · t_end)` over `ray(t)`, `0 ≤ t < t_end` (`t_end` may be
    /// infinite).
    #[inline]
    pub fn tr(&self, ray: &Ray, t_end: f32) -> Rgb {
        attenuation(self.sigma_t(), ray.d.length() * t_end)
    }

    /// Free-flight sample over `ray(t)`, `0 ≤ t < t_end` (see the module header and
    /// [`MediumSample`]). Uses two random numbers (none for a pure absorber, σs = 0,
    /// whose pass weight is the exact transmittance).
    pub fn sample(&self, ray: &Ray, t_end: f32, rng: &mut Rng) -> MediumSample {
        // A pure absorber never scatters: the exact transmittance, no random numbers.
        if self.sigma_s.is_black() {
            return MediumSample::Pass {
                weight: self.tr(ray, t_end),
            };
        }
        let sigma_t = self.sigma_t();
        let channel = ((rng.uniform() * 3.0) as usize).min(2);
        let u = rng.uniform();
        let len = ray.d.length();
        let sc = sigma_t[channel];
        // Distance in world units; 1 − u > 0, so it is finite whenever σt,c > 0.
        let s = if sc > 0.0 {
            -(1.0 - u).ln() / sc
        } else {
            f32::INFINITY
        };
        let s_end = len * t_end;
        if s < s_end {
            let tr = attenuation(sigma_t, s);
            let pdf = (sigma_t * tr).average();
            let t = s / len;
            MediumSample::Scatter {
                t,
                p: ray.at(t),
                weight: safe_scale(tr * self.sigma_s, pdf),
            }
        } else {
            let tr = attenuation(sigma_t, s_end);
            MediumSample::Pass {
                weight: safe_scale(tr, tr.average()),
            }
        }
    }
}

/// `v / pdf`, black when the pdf is 0 (an event of probability zero).
#[inline]
fn safe_scale(v: Rgb, pdf: f32) -> Rgb {
    if pdf > 0.0 {
        v / pdf
    } else {
        Rgb::BLACK
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::geometry::vec3;
    use crate::spectrum::rgb;

    /// Mean and standard error of the mean, per channel, of `n` draws of `f`.
    pub(crate) fn mean_and_error(n: usize, mut f: impl FnMut() -> Rgb) -> ([f64; 3], [f64; 3]) {
        let (mut s, mut s2) = ([0.0f64; 3], [0.0f64; 3]);
        for _ in 0..n {
            let v = f();
            for c in 0..3 {
                s[c] += v[c] as f64;
                s2[c] += (v[c] as f64).powi(2);
            }
        }
        let mean = s.map(|v| v / n as f64);
        let mut err = [0.0; 3];
        for c in 0..3 {
            err[c] = ((s2[c] / n as f64 - mean[c] * mean[c]).max(0.0) / n as f64).sqrt();
        }
        (mean, err)
    }

    /// Asserts each channel's mean is within 5 standard errors (plus `abs`) of `expected`.
    pub(crate) fn assert_close(what: &str, est: ([f64; 3], [f64; 3]), expected: [f64; 3]) {
        let (mean, err) = est;
        for c in 0..3 {
            let tol = 5.0 * err[c] + 1e-4;
            assert!(
                (mean[c] - expected[c]).abs() <= tol,
                "{what}, channel {c}: estimate {} ± {} but expected {}",
                mean[c],
                err[c],
                expected[c]
            );
        }
    }

    /// Expected transmittance and total scatter weight for a slab of world length `l`.
    pub(crate) fn slab_expectations(sa: Rgb, ss: Rgb, l: f64) -> ([f64; 3], [f64; 3]) {
        let (mut tr, mut sc) = ([0.0; 3], [0.0; 3]);
        for c in 0..3 {
            let st = (sa[c] + ss[c]) as f64;
            tr[c] = (-st * l).exp();
            sc[c] = if st > 0.0 {
                ss[c] as f64 / st * (1.0 - tr[c])
            } else {
                0.0
            };
        }
        (tr, sc)
    }

    fn chromatic() -> Homogeneous {
        Homogeneous {
            sigma_a: rgb(0.2, 0.05, 0.0),
            sigma_s: rgb(0.3, 1.2, 2.5),
            g: 0.0,
        }
    }

    /// A ray with a non-unit direction whose segment 0..t_end is `l` world units long.
    fn slab_ray(l: f32) -> (Ray, f32) {
        let d = vec3(1.0, -2.0, 2.0); // |d| = 3
        (Ray::new(vec3(1.0, 1.0, 1.0), d, f32::INFINITY), l / 3.0)
    }

    #[test]
    fn tr_is_beer_lambert_in_world_distance() {
        let m = chromatic();
        let (ray, t_end) = slab_ray(1.5);
        let tr = m.tr(&ray, t_end);
        let st = m.sigma_t();
        for c in 0..3 {
            let want = (-st[c] * 1.5).exp();
            assert!((tr[c] - want).abs() < 1e-5, "{tr:?}");
        }
        let clear = Homogeneous {
            sigma_a: rgb(0.0, 1.0, 0.0),
            sigma_s: rgb(0.0, 0.0, 1.0),
            g: 0.0,
        };
        assert_eq!(clear.tr(&ray, f32::INFINITY), rgb(1.0, 0.0, 0.0));
    }

    fn check_slab(m: &Homogeneous, l: f32, seed: u64) {
        let (ray, t_end) = slab_ray(l);
        let (want_tr, want_sc) = slab_expectations(m.sigma_a, m.sigma_s, l as f64);
        let n = 200_000;
        let mut rng = Rng::new(seed);
        let pass = mean_and_error(n, || match m.sample(&ray, t_end, &mut rng) {
            MediumSample::Pass { weight } => weight,
            _ => Rgb::BLACK,
        });
        assert_close("transmittance", pass, want_tr);
        let mut rng = Rng::new(seed + 1);
        let scatter = mean_and_error(n, || match m.sample(&ray, t_end, &mut rng) {
            MediumSample::Scatter { t, p, weight } => {
                assert!(t >= 0.0 && t < t_end && weight.is_finite());
                assert!(p.distance(ray.at(t)) < 1e-5);
                weight
            }
            _ => Rgb::BLACK,
        });
        assert_close("scatter weight", scatter, want_sc);
    }

    #[test]
    fn free_flight_sampling_is_unbiased_per_channel() {
        check_slab(&chromatic(), 1.3, 20);
    }

    #[test]
    fn zero_extinction_channel_and_pure_absorber_work() {
        let m = Homogeneous {
            sigma_a: rgb(0.0, 0.5, 0.0),
            sigma_s: rgb(0.0, 0.5, 3.0),
            g: 0.0,
        };
        check_slab(&m, 0.8, 30);
        let absorber = Homogeneous {
            sigma_a: rgb(0.4, 1.0, 2.0),
            sigma_s: Rgb::BLACK,
            g: 0.0,
        };
        check_slab(&absorber, 1.1, 40);
        let vacuum = Homogeneous {
            sigma_a: Rgb::BLACK,
            sigma_s: Rgb::BLACK,
            g: 0.0,
        };
        let (ray, _) = slab_ray(1.0);
        let mut rng = Rng::new(1);
        for _ in 0..100 {
            let s = vacuum.sample(&ray, f32::INFINITY, &mut rng);
            assert_eq!(s, MediumSample::Pass { weight: Rgb::WHITE });
        }
    }

    #[test]
    fn scatter_distances_follow_the_attenuated_density() {
        // E[weight · 1{s in [a, b)}] = σs/σt (e^{−σt a} − e^{−σt b}) for each bin.
        let m = chromatic();
        let l = 2.0f32;
        let (ray, t_end) = slab_ray(l);
        let bins = 4;
        let st = m.sigma_t();
        for k in 0..bins {
            let (a, b) = (k as f64 * 0.5, (k + 1) as f64 * 0.5);
            let mut rng = Rng::new(50 + k as u64);
            let est = mean_and_error(100_000, || match m.sample(&ray, t_end, &mut rng) {
                MediumSample::Scatter { t, weight, .. } => {
                    let s = (t * 3.0) as f64;
                    if s >= a && s < b {
                        weight
                    } else {
                        Rgb::BLACK
                    }
                }
                _ => Rgb::BLACK,
            });
            let want = [0, 1, 2].map(|c| {
                let st = st[c] as f64;
                m.sigma_s[c] as f64 / st * ((-st * a).exp() - (-st * b).exp())
            });
            assert_close(&format!("bin {k}"), est, want);
        }
    }
}
