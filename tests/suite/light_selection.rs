//! How SPPM chooses lights: the light BVH for direct light at visible points, and photons by
//! a distribution that adapts to where each light's photons were useful. Choices change only
//! noise: the images agree with power selection, one-light scenes are unchanged bit for bit,
//! and the adaptation is the same for any number of threads.

use caustica::integrators::path::LightStrategy;
use caustica::integrators::sppm::{self, RenderOptions, RenderReport};
use caustica::integrators::{IntegratorSettings, SppmSettings};
use caustica::scene::{load_file_at_resolution, Scene};
use std::path::Path;

fn scene(name: &str, res: [usize; 2]) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    load_file_at_resolution(&p, res).unwrap()
}

fn settings(s: &Scene, iterations: u32, photons: i64) -> SppmSettings {
    let IntegratorSettings::Sppm(mut set) = s.integrator.clone() else {
        panic!("not sppm")
    };
    set.iterations = iterations;
    set.photons_per_iteration = photons;
    set
}

fn render(s: &Scene, set: &SppmSettings) -> RenderReport {
    sppm::render(s, set, &RenderOptions::default(), None, None).unwrap()
}

fn bits(r: &RenderReport) -> Vec<u32> {
    r.image
        .iter()
        .flat_map(|c| c.to_array().map(f32::to_bits))
        .collect()
}

#[test]
fn one_light_images_do_not_depend_on_the_selection() {
    // The cardioid scene has a single spotlight.
    let s = scene("cardioid.pbrt", [48, 48]);
    let mut a = settings(&s, 3, 20_000);
    let base = render(&s, &a);
    a.adaptive_lights = false;
    assert!(
        bits(&render(&s, &a)) == bits(&base),
        "adaptive photons changed a one-light image"
    );
    a.light_strategy = LightStrategy::Power;
    assert!(
        bits(&render(&s, &a)) == bits(&base),
        "the light BVH changed a one-light image"
    );
    assert_eq!(base.lights.len(), 1);
    assert_eq!(base.lights[0].probability, 1.0);
    assert_eq!(base.lights[0].shot, 60_000);
}

fn block_means(r: &RenderReport, n: usize) -> Vec<f64> {
    let (w, h) = (r.width, r.height);
    let mut out = Vec::new();
    for by in 0..n {
        for bx in 0..n {
            let mut s = 0.0;
            let mut k = 0;
            for y in by * h / n..(by + 1) * h / n {
                for x in bx * w / n..(bx + 1) * w / n {
                    s += r.image[y * w + x].luminance() as f64;
                    k += 1;
                }
            }
            out.push(s / k as f64);
        }
    }
    out
}

#[test]
fn adaptive_selection_converges_to_the_same_image() {
    // The mixed scene (a distant, a spot and an area light): power selection sends most
    // photons from the distant light, the adaptive one moves them; both estimate the same
    // image, so their block means agree within the noise of 48 iterations.
    let s = scene("mixed-lights.pbrt", [80, 60]);
    let mut set = settings(&s, 48, 40_000);
    set.radius = 0.08;
    let adaptive = render(&s, &set);
    set.adaptive_lights = false;
    set.light_strategy = LightStrategy::Power;
    let power = render(&s, &set);
    let (a, p) = (block_means(&adaptive, 4), block_means(&power, 4));
    let mean: f64 = p.iter().sum::<f64>() / p.len() as f64;
    for (i, (x, y)) in a.iter().zip(&p).enumerate() {
        assert!(
            (x - y).abs() <= 0.06 * y.max(0.25 * mean),
            "block {i}: adaptive {x:.4}, power {y:.4}"
        );
    }
    let (sa, sp): (f64, f64) = (a.iter().sum(), p.iter().sum());
    assert!((sa - sp).abs() <= 0.02 * sp, "image means {sa} vs {sp}");
    // The adaptation moved the distribution, and its report adds up.
    let probs: Vec<f64> = adaptive.lights.iter().map(|l| l.probability).collect();
    let total: f64 = probs.iter().sum();
    assert!((total - 1.0).abs() < 1e-5, "{probs:?}");
    let first: Vec<f64> = power.lights.iter().map(|l| l.probability).collect();
    assert!(
        probs.iter().zip(&first).any(|(a, b)| (a - b).abs() > 0.05),
        "no adaptation: {probs:?} vs {first:?}"
    );
    // Every photon is tallied once (a light that fails to emit one, rarely, does not count).
    let shot: u64 = adaptive.lights.iter().map(|l| l.shot).sum();
    assert!(shot <= 48 * 40_000 && shot > 48 * 39_900, "{shot}");
    for l in &adaptive.lights {
        assert!(l.reached <= l.shot && l.probability > 0.0, "{l:?}");
    }
}

#[test]
fn adaptation_is_the_same_for_any_number_of_threads() {
    let s = scene("many-lights.pbrt", [64, 48]);
    let set = settings(&s, 4, 30_000);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| render(&s, &set));
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap()
        .install(|| render(&s, &set));
    assert!(
        bits(&one) == bits(&three),
        "images differ between 1 and 3 threads"
    );
    assert_eq!(one.lights, three.lights);
}

#[test]
fn lights_whose_photons_are_never_seen_keep_only_the_floor() {
    // A second spotlight that points away from everything the camera sees: its photons are
    // never useful, so after the first iteration it keeps only its share of the floor (half
    // of its power share), while the useful light takes the rest.
    let text = r#"
LookAt 0 3 5  0 0 0  0 1 0
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ 40 ] "integer yresolution" [ 30 ]
Integrator "sppm" "integer numiterations" [ 6 ] "integer photonsperiteration" [ 20000 ]
  "float radius" [ 0.1 ]
WorldBegin
LightSource "spot" "point from" [ 0 3 0 ] "point to" [ 0 0 0 ] "rgb I" [ 20 20 20 ]
LightSource "spot" "point from" [ 0 3 0 ] "point to" [ 0 10 0 ] "rgb I" [ 20 20 20 ]
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
Shape "trianglemesh" "point P" [ -3 0 -3  -3 0 3  3 0 3  3 0 -3 ] "integer indices" [ 0 1 2 0 2 3 ]
Shape "trianglemesh" "point P" [ -3 0 -3  3 0 -3  3 3 -3  -3 3 -3 ] "integer indices" [ 0 1 2 0 2 3 ]
WorldEnd
"#;
    let s = caustica::scene::load_str(text, "away.pbrt", Path::new(".")).unwrap();
    let set = settings(&s, 6, 20_000);
    let r = render(&s, &set);
    assert_eq!(r.lights[1].reached, 0);
    assert!(r.lights[0].reached > 0);
    assert!(
        (r.lights[1].probability - 0.5 * 0.5).abs() < 1e-3,
        "{:?}",
        r.lights
    );
    assert!(
        (r.lights[0].probability - (0.5 + 0.25)).abs() < 1e-3,
        "{:?}",
        r.lights
    );
}
