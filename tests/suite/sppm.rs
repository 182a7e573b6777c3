//! SPPM against independent estimates: analytic furnace and caustic scenes, determinism,
//! image writes and error cases. No stored pixels: every expectation is computed.

use caustica::integrators::sppm::{self, DepositMode, RenderOptions, RenderReport};
use caustica::integrators::{IntegratorSettings, SppmSettings};
use caustica::scene::{load_str, Scene};
use caustica::spectrum::Rgb;
use std::path::Path;

fn scene(text: &str) -> Scene {
    load_str(text, "test.pbrt", Path::new(".")).expect("scene loads")
}

fn settings(s: &Scene) -> SppmSettings {
    match s.integrator.clone() {
        IntegratorSettings::Sppm(s) => s,
        other => panic!("expected sppm, got {other:?}"),
    }
}

fn render(s: &Scene, set: &SppmSettings, deposit: DepositMode) -> RenderReport {
    let opts = RenderOptions {
        deposit,
        ..Default::default()
    };
    sppm::render(s, set, &opts, None, None).expect("renders")
}

/// Mean of a channel and its standard error from the spread of block means (blocks larger
/// than the gather radius footprint are nearly independent).
fn mean_and_se(img: &[Rgb], w: usize, h: usize, block: usize, c: usize) -> (f64, f64) {
    let mut means = Vec::new();
    for by in (0..h).step_by(block) {
        for bx in (0..w).step_by(block) {
            let mut s = 0.0;
            let mut n = 0;
            for y in by..(by + block).min(h) {
                for x in bx..(bx + block).min(w) {
                    s += img[y * w + x][c] as f64;
                    n += 1;
                }
            }
            means.push(s / n as f64);
        }
    }
    let m = means.iter().sum::<f64>() / means.len() as f64;
    let var = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (means.len() - 1) as f64;
    (m, (var / means.len() as f64).sqrt())
}

fn rmse_vs(img: &[Rgb], want: impl Fn(usize) -> f64, c: usize) -> f64 {
    let s: f64 = img
        .iter()
        .enumerate()
        .map(|(i, p)| (p[c] as f64 - want(i)).powi(2))
        .sum();
    (s / img.len() as f64).sqrt()
}

fn furnace_scene(a: f32, intensity: f32, max_depth: u32, iterations: u32) -> String {
    format!(
        r#"
LookAt 0 0 0  0 0 1  0 1 0
Camera "perspective" "float fov" [ 70 ]
Film "image" "integer xresolution" [ 48 ] "integer yresolution" [ 48 ]
Integrator "sppm" "integer numiterations" [ {iterations} ] "integer maxdepth" [ {max_depth} ]
    "integer photonsperiteration" [ 20000 ] "float radius" [ 0.08 ]
WorldBegin
LightSource "point" "rgb I" [ {intensity} {intensity} {intensity} ]
Material "matte" "rgb Kd" [ {a} {a} {a} ]
Shape "sphere" "float radius" [ 2 ]
WorldEnd
"#
    )
}

#[test]
fn furnace_matches_the_analytic_radiance_and_converges() {
    // Inside a closed diffuse sphere (radius R, albedo a) with an isotropic point light of
    // intensity I at its centre, the irradiance of every bounce is uniform: E_0 = I/R² and
    // E_{k+1} = a E_k. The camera pass counts the direct term at the visible point, photons
    // deposit from their second hit, up to depth maxdepth − 1, so
    // L = (a/π)(I/R²) Σ_{k=0}^{maxdepth−1} a^k.
    let (a, i, r) = (0.5f64, 8.0f64, 2.0f64);
    for max_depth in [1u32, 3, 5] {
        let expected = a / std::f64::consts::PI * i / (r * r)
            * (0..max_depth).map(|k| a.powi(k as i32)).sum::<f64>();
        let mut errors = Vec::new();
        for iterations in [4u32, 32] {
            let s = scene(&furnace_scene(a as f32, i as f32, max_depth, iterations));
            let rep = render(&s, &settings(&s), DepositMode::Gather);
            let (m, se) = mean_and_se(&rep.image, rep.width, rep.height, 8, 1);
            assert!(
                (m - expected).abs() <= 4.0 * se + 0.005 * expected,
                "maxdepth {max_depth}, {iterations} iterations: mean {m} ± {se}, expected {expected}"
            );
            errors.push(rmse_vs(&rep.image, |_| expected, 1));
        }
        if max_depth > 1 {
            assert!(
                errors[1] < 0.7 * errors[0],
                "maxdepth {max_depth}: per-pixel error did not fall with iterations: {errors:?}"
            );
        } else {
            // Direct lighting only: exact up to float rounding at every iteration count.
            assert!(errors[1] < 1e-4 * expected, "{errors:?}");
        }
    }
}

#[test]
fn gather_and_atomic_deposits_agree_and_gather_is_thread_independent() {
    let s = scene(&furnace_scene(0.6, 5.0, 4, 3));
    let set = settings(&s);
    let g = render(&s, &set, DepositMode::Gather);
    let at = render(&s, &set, DepositMode::Atomic);
    for (p, q) in g.image.iter().zip(&at.image) {
        for c in 0..3 {
            assert!(
                (p[c] - q[c]).abs() <= 1e-4 * p[c].abs().max(1e-3),
                "{p:?} vs {q:?}"
            );
        }
    }
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let a = one.install(|| render(&s, &set, DepositMode::Gather));
    let b = three.install(|| render(&s, &set, DepositMode::Gather));
    assert!(
        a.image == b.image,
        "gather images differ between 1 and 3 threads"
    );
    assert!(a.image == g.image);
}

/// A point light above a horizontal mirror, a diffuse receiver facing down above the light,
/// and a black blocker just above the light so that the receiver sees the light only
/// through the mirror.
fn caustic_scene(iterations: u32) -> String {
    format!(
        r#"
LookAt 3 0 1.0  3 0 3  1 0 0
Camera "perspective" "float fov" [ 30 ]
Film "image" "integer xresolution" [ 40 ] "integer yresolution" [ 40 ]
Integrator "sppm" "integer numiterations" [ {iterations} ] "integer maxdepth" [ 2 ]
    "integer photonsperiteration" [ 100000 ] "float radius" [ 0.03 ]
WorldBegin
LightSource "point" "point from" [ 0 0 1 ] "rgb I" [ 10 10 10 ]
AttributeBegin
  Material "mirror" "rgb Kr" [ 0.8 0.8 0.8 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
    "point P" [ -6 -6 0  6 -6 0  6 6 0  -6 6 0 ]
AttributeEnd
AttributeBegin
  Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
  Shape "trianglemesh" "integer indices" [ 0 2 1 0 3 2 ]
    "point P" [ -8 -8 3  8 -8 3  8 8 3  -8 8 3 ]
AttributeEnd
AttributeBegin
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Translate 0 0 1.01
  Shape "disk" "float radius" [ 1 ]
AttributeEnd
WorldEnd
"#
    )
}

#[test]
fn mirror_caustic_matches_the_image_light() {
    // Light reaching the receiver (z = 3, facing down) comes from the image light of
    // intensity Kr·I at (0, 0, −1): E = Kr I cos θ / d², L = (Kd/π) E. The camera looks up
    // at the receiver around x = 3, outside the blocker's shadow (radius 2 for the image
    // light) and where the direct light is blocked.
    let (kd, kr, i) = (0.5f64, 0.8f64, 10.0f64);
    let expected_at = |x: f64, y: f64| {
        let dz = 3.0 + 1.0;
        let d2 = x * x + y * y + dz * dz;
        let cos = dz / d2.sqrt();
        kd / std::f64::consts::PI * kr * i * cos / d2
    };
    let s = scene(&caustic_scene(24));
    let rep = render(&s, &settings(&s), DepositMode::Gather);
    let (w, h) = (rep.width, rep.height);
    // Where each pixel centre's camera ray meets the receiver plane.
    let want: Vec<f64> = (0..w * h)
        .map(|k| {
            let (px, py) = ((k % w) as f32 + 0.5, (k / w) as f32 + 0.5);
            let r = s
                .camera
                .generate_ray(caustica::geometry::vec2(px, py), [0.5, 0.5])
                .ray;
            let t = (3.0 - r.o.z) / r.d.z;
            let p = r.at(t);
            expected_at(p.x as f64, p.y as f64)
        })
        .collect();
    let img_mean: f64 = rep.image.iter().map(|p| p.g as f64).sum::<f64>() / rep.image.len() as f64;
    let want_mean: f64 = want.iter().sum::<f64>() / want.len() as f64;
    let (_, se) = mean_and_se(&rep.image, w, h, 8, 1);
    assert!(
        (img_mean - want_mean).abs() <= 4.0 * se + 0.02 * want_mean,
        "caustic radiance {img_mean} ± {se}, image-light prediction {want_mean}"
    );
}

#[test]
fn images_are_written_at_the_frequency_and_at_the_end() {
    let dir = std::env::temp_dir().join(format!("caustica-writes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("img.pfm");
    let s = scene(&furnace_scene(0.5, 4.0, 2, 5));
    let mut set = settings(&s);
    set.write_frequency = 2;
    let opts = RenderOptions {
        outputs: vec![out.clone()],
        ..Default::default()
    };
    let rep = sppm::render(&s, &set, &opts, None, None).unwrap();
    assert_eq!(rep.writes, 3, "writes after iterations 2, 4 and 5");
    let img = caustica::imageio::read_image(&out).unwrap().image;
    assert_eq!((img.width, img.height), (48, 48));
    // The file holds the final image.
    for (p, q) in img.pixels.iter().zip(&rep.image) {
        assert_eq!(*p, q.to_array());
    }
    // No temporary files are left beside it.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn scenes_without_light_power_are_errors() {
    let dark = r#"
Camera "perspective"
Film "image" "integer xresolution" [ 8 ] "integer yresolution" [ 8 ]
WorldBegin
Shape "sphere"
WorldEnd
"#;
    let s = scene(dark);
    let err = sppm::render(&s, &settings(&s), &RenderOptions::default(), None, None).unwrap_err();
    assert!(err.to_string().contains("no lights"), "{err}");
    let zero = r#"
Camera "perspective"
Film "image" "integer xresolution" [ 8 ] "integer yresolution" [ 8 ]
WorldBegin
LightSource "point" "rgb I" [ 0 0 0 ]
Shape "sphere"
WorldEnd
"#;
    let s = scene(zero);
    let err = sppm::render(&s, &settings(&s), &RenderOptions::default(), None, None).unwrap_err();
    assert!(err.to_string().contains("zero power"), "{err}");
}

#[test]
fn integrator_parameters_and_alias() {
    let s = scene(
        r#"
Integrator "sppm" "integer iterations" [ 7 ] "integer numiterations" [ 3 ] "integer maxdepth" [ 9 ]
   "integer photonsperiteration" [ 1234 ] "integer imagewritefrequency" [ 5 ] "float radius" [ 0.25 ]
WorldBegin
LightSource "point"
WorldEnd
"#,
    );
    let set = settings(&s);
    // pbrt-v3 prefers "iterations" when both are given.
    assert_eq!(
        set,
        SppmSettings {
            iterations: 7,
            max_depth: 9,
            photons_per_iteration: 1234,
            write_frequency: 5,
            radius: 0.25,
            ..SppmSettings::default()
        }
    );
    let d = scene("WorldBegin\nLightSource \"point\"\nWorldEnd\n");
    assert_eq!(settings(&d), SppmSettings::default());
}

fn global(mut set: SppmSettings) -> SppmSettings {
    set.radius_schedule = caustica::integrators::RadiusSchedule::Global;
    set
}

#[test]
fn the_global_schedule_converges_to_the_furnace_and_the_caustic() {
    // Knaus and Zwicker's schedule: every iteration an independent estimate at a radius
    // shrinking as i^(−1/3); the mean of the iterations must reach the same analytic values
    // as the per-pixel schedule (see the two tests above), and the error must fall.
    let (a, i, r) = (0.5f64, 8.0f64, 2.0f64);
    let max_depth = 3u32;
    let expected = a / std::f64::consts::PI * i / (r * r)
        * (0..max_depth).map(|k| a.powi(k as i32)).sum::<f64>();
    let mut errors = Vec::new();
    for iterations in [4u32, 32] {
        let s = scene(&furnace_scene(a as f32, i as f32, max_depth, iterations));
        let rep = render(&s, &global(settings(&s)), DepositMode::Gather);
        let (m, se) = mean_and_se(&rep.image, rep.width, rep.height, 8, 1);
        assert!(
            (m - expected).abs() <= 4.0 * se + 0.005 * expected,
            "{iterations} iterations: mean {m} ± {se}, expected {expected}"
        );
        errors.push(rmse_vs(&rep.image, |_| expected, 1));
    }
    assert!(errors[1] < 0.7 * errors[0], "{errors:?}");
    let (kd, kr, li) = (0.5f64, 0.8f64, 10.0f64);
    let s = scene(&caustic_scene(24));
    let rep = render(&s, &global(settings(&s)), DepositMode::Gather);
    let (w, h) = (rep.width, rep.height);
    let want: Vec<f64> = (0..w * h)
        .map(|k| {
            let (px, py) = ((k % w) as f32 + 0.5, (k / w) as f32 + 0.5);
            let ray = s
                .camera
                .generate_ray(caustica::geometry::vec2(px, py), [0.5, 0.5])
                .ray;
            let p = ray.at((3.0 - ray.o.z) / ray.d.z);
            let d2 = (p.x * p.x + p.y * p.y) as f64 + 16.0;
            kd / std::f64::consts::PI * kr * li * (4.0 / d2.sqrt()) / d2
        })
        .collect();
    let img_mean = rep.image.iter().map(|p| p.g as f64).sum::<f64>() / rep.image.len() as f64;
    let want_mean = want.iter().sum::<f64>() / want.len() as f64;
    let (_, se) = mean_and_se(&rep.image, w, h, 8, 1);
    assert!(
        (img_mean - want_mean).abs() <= 4.0 * se + 0.02 * want_mean,
        "caustic {img_mean} ± {se}, image light {want_mean}"
    );
}

/// Glossy surfaces lit by every kind of light, seen by a camera that nothing else sees: the
/// floor's two halves (rough metal, and an uber of glossy and specular reflection) lie in
/// one plane and the lights are black, so no camera path finds a visible point, the photons
/// add nothing and SPPM's image is its camera pass alone: emission plus direct lighting at
/// the first vertex, which goes on (maxdepth 2) and so takes the BSDF half of its MIS from
/// the continuation. That is the path tracer's maxdepth-1 image.
fn glossy_direct_scene(max_depth: u32) -> String {
    let res = crate::mis::RES;
    format!(
        r#"
LookAt 0 1.2 3   0 0 0   0 1 0
Camera "perspective" "float fov" [ 50 ]
Film "image" "integer xresolution" [ {res} ] "integer yresolution" [ {res} ]
Integrator "sppm" "integer maxdepth" [ {max_depth} ] "integer numiterations" [ 512 ]
    "integer photonsperiteration" [ 100 ] "float radius" [ 0.05 ]
WorldBegin
AttributeBegin
  LightSource "infinite" "rgb L" [ 0.05 0.06 0.08 ]
AttributeEnd
LightSource "point" "point from" [ 1 1.5 0.5 ] "rgb I" [ 0.6 0.5 0.4 ]
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 8 7 5 ]
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
    "point P" [ -0.9 0.6 -0.8  -0.4 0.6 -0.8  -0.4 1.0 -0.9  -0.9 1.0 -0.9 ]
AttributeEnd
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 3 5 9 ]
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Translate 0.6 0.5 -0.6
  Shape "sphere" "float radius" [ 0.15 ]
AttributeEnd
Material "metal" "float roughness" [ 0.05 ] "bool remaproughness" [ "false" ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -2 0 -2  0 0 -2  0 0 2  -2 0 2 ]
Material "uber" "rgb Kd" [ 0 0 0 ] "rgb Ks" [ 0.7 0.6 0.5 ] "rgb Kr" [ 0.1 0.1 0.1 ]
    "float roughness" [ 0.2 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ 0 0 -2  2 0 -2  2 0 2  0 0 2 ]
WorldEnd
"#
    )
}

#[test]
fn camera_pass_direct_lighting_on_glossy_paths_matches_the_path_tracer() {
    use caustica::integrators::direct::DirectStrategy;
    let res = crate::mis::RES;
    // SPPM's estimate: the mean of two independently seeded renders, whose difference gives
    // each pixel's variance.
    let sppm_scene = scene(&glossy_direct_scene(2));
    let runs: Vec<RenderReport> = [1u64, 2]
        .iter()
        .map(|&seed| {
            let mut set = settings(&sppm_scene);
            set.seed = seed;
            let rep = render(&sppm_scene, &set, DepositMode::Gather);
            assert_eq!(
                rep.visible_points, 0,
                "the scene must leave the photons out"
            );
            rep
        })
        .collect();
    // The reference: the path tracer with light sampling only (no BSDF sampling, no MIS).
    let path_text = glossy_direct_scene(2).replace(
        r#"Integrator "sppm" "integer maxdepth" [ 2 ]"#,
        r#"Integrator "path" "integer maxdepth" [ 1 ]"#,
    );
    let reference = crate::mis::render(&scene(&path_text), DirectStrategy::Light, 4096, 11);
    let blocks = 4;
    let bs = res / blocks;
    let mut worst = 0.0f64;
    for c in 0..3 {
        for b in 0..=blocks * blocks {
            // Block b < 16 of the 4 × 4 grid, and the whole image last.
            let inside = |x: usize, y: usize| {
                b == blocks * blocks || (x / bs, y / bs) == (b % blocks, b / blocks)
            };
            let (mut s, mut s_var, mut r, mut r_var, mut n) = (0.0, 0.0, 0.0, 0.0, 0usize);
            for y in 0..res {
                for x in 0..res {
                    if !inside(x, y) {
                        continue;
                    }
                    let i = y * res + x;
                    let (a, d) = (runs[0].image[i][c] as f64, runs[1].image[i][c] as f64);
                    s += (a + d) / 2.0;
                    s_var += (a - d).powi(2) / 4.0;
                    r += reference.mean[i][c];
                    r_var += reference.var_of_mean[i][c];
                    n += 1;
                }
            }
            let n = n as f64;
            let (s, r) = (s / n, r / n);
            let se = ((s_var + r_var) / (n * n)).sqrt();
            let z = (s - r).abs() / (se + 1e-4 * r);
            worst = worst.max(z);
            assert!(
                z < 5.0,
                "channel {c}, block {b}: SPPM {s} vs path tracer {r} (standard error {se})"
            );
        }
    }
    eprintln!("largest difference: {worst:.2} standard errors");
}
