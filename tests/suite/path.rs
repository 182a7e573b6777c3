//! The path tracer against analytic values, and SPPM against the path tracer.

use caustica::filters::FilterSampler;
use caustica::integrators::path::{self, PathSettings};
use caustica::integrators::sppm::{self, RenderOptions, RenderReport};
use caustica::integrators::{make_sampler, IntegratorSettings, SppmSettings};
use caustica::scene::{load_str, Scene};
use caustica::spectrum::Rgb;
use std::path::Path;

fn scene(text: &str) -> Scene {
    load_str(text, "test.pbrt", Path::new(".")).expect("scene loads")
}

fn render_path(s: &Scene, spp: u32) -> RenderReport {
    let settings = match &s.integrator {
        IntegratorSettings::Path(p) => p.clone(),
        _ => PathSettings::default(),
    };
    let sampler = make_sampler(s, spp, 0);
    let filter = FilterSampler::new(s.filter.clone());
    path::render(
        s,
        &settings,
        &sampler,
        &filter,
        &RenderOptions::default(),
        None,
    )
    .unwrap()
}

fn channel_mean(img: &[Rgb], c: usize) -> f64 {
    img.iter().map(|p| p[c] as f64).sum::<f64>() / img.len() as f64
}

fn mean_and_se(img: &[Rgb], c: usize) -> (f64, f64) {
    let n = img.len() as f64;
    let m = channel_mean(img, c);
    let var = img.iter().map(|p| (p[c] as f64 - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

#[test]
fn path_furnace_matches_the_analytic_radiance() {
    // Inside a closed diffuse sphere with a point light at its centre every bounce's
    // irradiance is uniform: L = (a/π)(I/R²) Σ_{k<maxdepth} a^k.
    let (a, i, r) = (0.5f64, 8.0f64, 2.0f64);
    for max_depth in [1u32, 2, 5] {
        let text = format!(
            r#"
LookAt 0 0 0  0 0 1  0 1 0
Camera "perspective" "float fov" [ 70 ]
Sampler "random" "integer pixelsamples" [ 16 ]
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ]
Integrator "path" "integer maxdepth" [ {max_depth} ] "string lightsamplestrategy" "power"
WorldBegin
LightSource "point" "rgb I" [ {i} {i} {i} ]
Material "matte" "rgb Kd" [ {a} {a} {a} ]
Shape "sphere" "float radius" [ {r} ]
WorldEnd
"#
        );
        let s = scene(&text);
        let rep = render_path(&s, 16);
        let expected = a / std::f64::consts::PI * i / (r * r)
            * (0..max_depth).map(|k| a.powi(k as i32)).sum::<f64>();
        let (m, se) = mean_and_se(&rep.image, 0);
        assert!(
            (m - expected).abs() <= 4.0 * se + 1e-4 * expected,
            "maxdepth {max_depth}: {m} ± {se}, expected {expected}"
        );
    }
}

#[test]
fn diffuse_plane_under_a_point_light() {
    // L = (Kd/π) I cos θ / d², per pixel, for the point on the plane each pixel sees.
    let (kd, i, h) = (0.6f64, 5.0f64, 2.0f64);
    let text = format!(
        r#"
LookAt 0 -3 4  0 0 0  0 0 1
Camera "perspective" "float fov" [ 45 ]
Sampler "stratified" "integer xsamples" [ 4 ] "integer ysamples" [ 4 ]
Film "image" "integer xresolution" [ 40 ] "integer yresolution" [ 40 ]
Integrator "path" "integer maxdepth" [ 1 ]
WorldBegin
LightSource "point" "point from" [ 0.5 0 {h} ] "rgb I" [ {i} {i} {i} ]
Material "matte" "rgb Kd" [ {kd} {kd} {kd} ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -10 -10 0  10 -10 0  10 10 0  -10 10 0 ]
WorldEnd
"#
    );
    let s = scene(&text);
    let rep = render_path(&s, 16);
    let mut max_rel = 0.0f64;
    let mut sum_rel = 0.0f64;
    for (k, px) in rep.image.iter().enumerate() {
        let (x, y) = ((k % rep.width) as f32 + 0.5, (k / rep.width) as f32 + 0.5);
        // The box filter (radius 0.5) averages L over the pixel: so does the expectation.
        let n = 8;
        let mut want = 0.0;
        for sy in 0..n {
            for sx in 0..n {
                let (ox, oy) = (
                    (sx as f32 + 0.5) / n as f32 - 0.5,
                    (sy as f32 + 0.5) / n as f32 - 0.5,
                );
                let ray = s
                    .camera
                    .generate_ray(caustica::geometry::vec2(x + ox, y + oy), [0.5, 0.5])
                    .ray;
                let t = -ray.o.z / ray.d.z;
                let p = ray.at(t);
                let d = caustica::geometry::vec3(0.5, 0.0, h as f32) - p;
                let d2 = d.length_squared() as f64;
                let cos = d.z as f64 / d2.sqrt();
                want += kd / std::f64::consts::PI * i * cos / d2 / (n * n) as f64;
            }
        }
        let rel = (px.r as f64 - want).abs() / want;
        max_rel = max_rel.max(rel);
        sum_rel += rel;
    }
    // 16 stratified samples per pixel leave a little noise where L changes fast.
    let mean_rel = sum_rel / rep.image.len() as f64;
    assert!(max_rel < 0.02, "largest per-pixel relative error {max_rel}");
    assert!(mean_rel < 0.002, "mean per-pixel relative error {mean_rel}");
}

fn cornell(extra: &str) -> String {
    format!(
        r#"
LookAt 0 1 3.6  0 1 0  0 1 0
Camera "perspective" "float fov" [ 40 ]
Film "image" "integer xresolution" [ 32 ] "integer yresolution" [ 32 ]
{extra}
WorldBegin
AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 12 10 8 ]
  Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
    "point P" [ -0.3 1.98 -0.3  0.3 1.98 -0.3  0.3 1.98 0.3  -0.3 1.98 0.3 ]
AttributeEnd
Material "matte" "rgb Kd" [ 0.7 0.7 0.7 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3  4 5 6 4 6 7  8 9 10 8 10 11 ]
  "point P" [ -1 0 -1  -1 0 1  1 0 1  1 0 -1
              -1 2 -1  1 2 -1  1 2 1  -1 2 1
              -1 0 -1  1 0 -1  1 2 -1  -1 2 -1 ]
Material "matte" "rgb Kd" [ 0.6 0.1 0.1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ 1 0 -1  1 0 1  1 2 1  1 2 -1 ]
Material "matte" "rgb Kd" [ 0.1 0.5 0.1 ]
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ] "point P" [ -1 0 -1  -1 2 -1  -1 2 1  -1 0 1 ]
Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
AttributeBegin
  Translate 0.3 0.4 0.1
  Shape "sphere" "float radius" [ 0.4 ]
AttributeEnd
WorldEnd
"#
    )
}

#[test]
fn sppm_agrees_with_the_path_tracer_on_a_diffuse_cornell_box() {
    let reference = {
        let s = scene(&cornell(
            "Integrator \"path\" \"integer maxdepth\" [ 5 ]\nSampler \"sobol\" \"integer pixelsamples\" [ 512 ]",
        ));
        render_path(&s, 512).image
    };
    let s = scene(&cornell("Integrator \"sppm\" \"integer maxdepth\" [ 5 ]"));
    let mut rmse = Vec::new();
    for iterations in [8u32, 64] {
        let settings = SppmSettings {
            iterations,
            max_depth: 5,
            photons_per_iteration: 50_000,
            radius: 0.05,
            ..Default::default()
        };
        let rep = sppm::render(&s, &settings, &RenderOptions::default(), None, None).unwrap();
        for c in 0..3 {
            let (a, b) = (channel_mean(&rep.image, c), channel_mean(&reference, c));
            assert!(
                (a - b).abs() <= 0.02 * b,
                "{iterations} iterations, channel {c}: SPPM mean {a}, path tracer {b}"
            );
        }
        let e: f64 = rep
            .image
            .iter()
            .zip(&reference)
            .map(|(p, q)| (p.g as f64 - q.g as f64).powi(2))
            .sum::<f64>()
            / reference.len() as f64;
        rmse.push(e.sqrt());
    }
    assert!(
        rmse[1] < 0.8 * rmse[0],
        "per-pixel error did not fall: {rmse:?}"
    );
}

#[test]
fn path_tracer_images_do_not_depend_on_the_thread_count() {
    let s = scene(&cornell(
        "Integrator \"path\" \"integer maxdepth\" [ 4 ]\nSampler \"halton\" \"integer pixelsamples\" [ 4 ]",
    ));
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let a = one.install(|| render_path(&s, 4));
    let b = three.install(|| render_path(&s, 4));
    assert!(a.image == b.image);
}

/// A 24×24 path-traced scene seen from `eye` (towards the origin) under a point light, with
/// `world` after the light: the frame of the tests below that compare two builds of a scene.
fn small_lit_scene(eye: &str, world: &str) -> String {
    format!(
        r#"LookAt {eye}  0 0 0  0 1 0
Camera "perspective" "float fov" [30]
Film "image" "integer xresolution" [24] "integer yresolution" [24]
Integrator "path" "integer maxdepth" [4]
WorldBegin
LightSource "point" "point from" [2 3 4] "rgb I" [20 20 20]
{world}"#
    )
}

/// Triangle hits leave their normal derivatives zero where nothing reads them
/// (`Geometry::skip_normal_derivatives`): the builder decides so only where no material has
/// a bump map (the only reader), and the image is the same bit for bit as with them.
#[test]
fn meshes_skip_normal_derivatives_only_where_no_bump_map_reads_them() {
    let world = |material: &str| {
        small_lit_scene(
            "0 0.5 5",
            &format!(
                r#"Texture "bumps" "float" "checkerboard" "float uscale" [8] "float vscale" [8]
  "float tex1" [0] "float tex2" [0.02]
{material}
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3]
  "point P" [-3 -1 -3  3 -1 -3  3 -1 3  -3 -1 3]
  "normal N" [-0.3 1 -0.3  0.3 1 -0.3  0.3 1 0.3  -0.3 1 0.3]
  "float uv" [0 0 1 0 1 1 0 1]
AttributeBegin
Material "plastic" "rgb Kd" [0.2 0.3 0.6]
Shape "trianglemesh" "integer indices" [0 1 2]
  "point P" [-1 -0.5 0  1 -0.5 0  0 1.2 0.3]
  "normal N" [-0.5 0 1  0.5 0 1  0 0.5 1]
AttributeEnd
"#
            ),
        )
    };
    let constant = scene(&world(r#"Material "matte" "rgb Kd" [0.5 0.5 0.5]"#));
    assert!(constant.geometry.skip_normal_derivatives);
    let bumpy = scene(&world(
        r#"Material "matte" "rgb Kd" [0.5 0.5 0.5] "texture bumpmap" "bumps""#,
    ));
    assert!(!bumpy.geometry.skip_normal_derivatives);
    let mut full = scene(&world(r#"Material "matte" "rgb Kd" [0.5 0.5 0.5]"#));
    full.geometry.skip_normal_derivatives = false;
    let (a, b) = (render_path(&constant, 4), render_path(&full, 4));
    assert!(a.image.iter().any(|p| p.luminance() > 0.0));
    assert!(
        a.image == b.image,
        "skipping the normal derivatives changed the image"
    );
}

/// Spheres whose (u, v) nothing reads skip computing it (`Quadric::lean`): the builder
/// marks them only where every material's lobes are fixed, and the image is the same bit for bit as with the full interactions.
#[test]
fn lean_spheres_render_the_same_image_and_only_where_nothing_reads_uv() {
    let world = |sphere_material: &str| {
        small_lit_scene(
            "0 0 5",
            &format!(
                r#"Texture "checks" "spectrum" "checkerboard" "float uscale" [8] "float vscale" [8]
Material "matte" "rgb Kd" [0.5 0.5 0.5]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3]
  "point P" [-3 -1 -3  3 -1 -3  3 -1 3  -3 -1 3]
{sphere_material}
Shape "sphere" "float radius" [0.8]
AttributeBegin
Translate 1.2 0.2 -0.5
Material "glass"
Shape "sphere" "float radius" [0.5]
AttributeEnd
"#
            ),
        )
    };
    let constant = scene(&world(r#"Material "plastic" "rgb Kd" [0.2 0.3 0.6]"#));
    assert!(constant.geometry.quadrics.iter().all(|q| q.lean));
    let textured = scene(&world(r#"Material "matte" "texture Kd" "checks""#));
    assert!(textured.geometry.quadrics.iter().all(|q| !q.lean));
    let mut full = scene(&world(r#"Material "plastic" "rgb Kd" [0.2 0.3 0.6]"#));
    for q in &mut full.geometry.quadrics {
        q.lean = false;
    }
    let (a, b) = (render_path(&constant, 4), render_path(&full, 4));
    assert!(a.image.iter().any(|p| p.luminance() > 0.0));
    assert!(a.image == b.image, "the lean spheres changed the image");
}
