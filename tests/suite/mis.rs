//! Direct lighting's three estimators must agree: for every material and every kind of light,
//! the path tracer with light sampling only, with BSDF sampling only and with both combined
//! by multiple importance sampling converges to the same image. A wrong light pdf, a wrong
//! light-selection probability in the MIS weights, or a BSDF whose sampling density differs
//! from its `pdf` shows up here as a difference far beyond the noise.
//!
//! Each scene is a small sphere of the material over a grey floor, lit by the light under
//! test, rendered at 16 × 16 pixels with maxdepth 2 (so BSDF-found emission is weighted at
//! the first and the second vertex). The test accumulates every pixel's mean and variance
//! itself, compares the three images on a 4 × 4 grid of blocks and over the whole image
//! (per channel), and fails when a difference exceeds 5 standard errors (about 1 in 1.7
//! million per comparison; a few thousand comparisons run in all).
//!
//! Delta lights (point, spot, distant, goniometric, projection) cannot be found by BSDF
//! sampling; their scenes add a sphere light, and BSDF sampling of the whole scene plus
//! light sampling of the delta light alone must equal MIS of the whole scene.

use caustica::integrators::direct::DirectStrategy;
use caustica::integrators::path::{self, PathSettings};
use caustica::integrators::IntegratorSettings;
use caustica::sampling::samplers::{IndependentSampler, Sampler};
use caustica::scene::{load_str, Scene};
use caustica::spectrum::Rgb;
use rayon::prelude::*;
use std::path::Path;

pub(crate) const RES: usize = 16;
const BLOCKS: usize = 4;
const Z_MAX: f64 = 5.0;

/// Per-pixel sample mean and variance of the mean, per channel, and the number of samples
/// that carried any light.
pub(crate) struct Stats {
    pub(crate) mean: Vec<[f64; 3]>,
    pub(crate) var_of_mean: Vec<[f64; 3]>,
    hits: Vec<u32>,
}

fn scene(text: &str, dir: &Path) -> Scene {
    load_str(text, "mis-test.pbrt", dir).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

pub(crate) fn render(s: &Scene, strategy: DirectStrategy, spp: u32, seed: u64) -> Stats {
    let mut settings = match &s.integrator {
        IntegratorSettings::Path(p) => p.clone(),
        _ => PathSettings::default(),
    };
    settings.direct = strategy;
    let lights = settings.light_strategy.build(s);
    let px: Vec<(usize, usize)> = (0..RES * RES).map(|i| (i % RES, i / RES)).collect();
    let per_pixel: Vec<([f64; 3], [f64; 3], u32)> = px
        .par_iter()
        .map(|&(x, y)| {
            let mut sampler: Sampler = IndependentSampler::new(spp, seed).into();
            let (mut sum, mut sum2, mut hits) = ([0.0f64; 3], [0.0f64; 3], 0u32);
            for i in 0..spp {
                sampler.start_pixel_sample([x as i32, y as i32], i);
                let u = sampler.get_pixel_2d();
                let p_film = caustica::geometry::vec2(x as f32 + u[0], y as f32 + u[1]);
                let ray = s.camera.generate_ray_main(p_film, [0.5, 0.5]);
                let l = path::li(s, &settings, &lights, ray, &mut sampler, None);
                hits += u32::from(l.max_component() > 0.0);
                for c in 0..3 {
                    let v = l[c] as f64;
                    assert!(v.is_finite(), "non-finite radiance");
                    sum[c] += v;
                    sum2[c] += v * v;
                }
            }
            let n = spp as f64;
            let mean = sum.map(|v| v / n);
            let var = [0, 1, 2].map(|c| ((sum2[c] / n - mean[c] * mean[c]).max(0.0)) / (n - 1.0));
            (mean, var, hits)
        })
        .collect();
    Stats {
        mean: per_pixel.iter().map(|p| p.0).collect(),
        var_of_mean: per_pixel.iter().map(|p| p.1).collect(),
        hits: per_pixel.iter().map(|p| p.2).collect(),
    }
}

/// (mean, variance of that mean) of channel `c` over the pixels `sel` picks.
fn region(s: &Stats, c: usize, sel: &dyn Fn(usize, usize) -> bool) -> (f64, f64) {
    let (mut m, mut v, mut n) = (0.0, 0.0, 0usize);
    for y in 0..RES {
        for x in 0..RES {
            if sel(x, y) {
                m += s.mean[y * RES + x][c];
                v += s.var_of_mean[y * RES + x][c];
                n += 1;
            }
        }
    }
    (m / n as f64, v / (n * n) as f64)
}

/// Samples that carried light in the pixels `sel` picks.
fn region_hits(s: &Stats, sel: &dyn Fn(usize, usize) -> bool) -> u32 {
    (0..RES * RES)
        .filter(|&i| sel(i % RES, i / RES))
        .map(|i| s.hits[i])
        .sum()
}

/// Fewest samples carrying light that a region needs in both images to be compared: below
/// that, a sample variance says nothing (a strategy that finds a faint tail of light a few
/// times, or never, reports a variance near zero).
const MIN_HITS: u32 = 200;

/// Picks the pixels of a region.
type Selector = Box<dyn Fn(usize, usize) -> bool>;

/// Fails when A and B differ by more than [`Z_MAX`] standard errors in any block or channel.
fn assert_agree(name: &str, a: &Stats, b: &Stats, label: &str) {
    let bs = RES / BLOCKS;
    for c in 0..3 {
        let mut regions: Vec<(String, Selector)> = vec![("image".into(), Box::new(|_, _| true))];
        for by in 0..BLOCKS {
            for bx in 0..BLOCKS {
                regions.push((
                    format!("block ({bx}, {by})"),
                    Box::new(move |x, y| x / bs == bx && y / bs == by),
                ));
            }
        }
        let floor = 1e-4 * region(a, c, &|_, _| true).0.abs();
        for (rname, sel) in &regions {
            if region_hits(a, sel.as_ref()).min(region_hits(b, sel.as_ref())) < MIN_HITS {
                continue;
            }
            let (ma, va) = region(a, c, sel.as_ref());
            let (mb, vb) = region(b, c, sel.as_ref());
            let se = (va + vb).sqrt();
            let z = ((ma - mb).abs() - floor).max(0.0) / se.max(1e-12);
            assert!(
                z <= Z_MAX,
                "{name}: {label} differ in {rname}, channel {c}: {ma:.5} vs {mb:.5} (z = {z:.1}, se {se:.2e})"
            );
        }
    }
}

/// The whole image's mean must be known to better than `rel` (else the test could not see
/// a bias of that size).
fn assert_precise(name: &str, s: &Stats, rel: f64) {
    let (m, v) = region(s, 1, &|_, _| true);
    assert!(
        v.sqrt() <= rel * m.abs().max(1e-3),
        "{name}: the estimate is too noisy to test ({m:.4} ± {:.4})",
        v.sqrt()
    );
}

fn scene_text(material: &str, light: &str, spp: u32) -> String {
    format!(
        r#"
LookAt 0 2.2 -4.5  0 0 0  0 1 0
Camera "perspective" "float fov" [ 34 ]
Sampler "random" "integer pixelsamples" [ {spp} ]
PixelFilter "box"
Film "image" "integer xresolution" [ {RES} ] "integer yresolution" [ {RES} ]
Integrator "path" "integer maxdepth" [ 2 ]
WorldBegin
{light}
AttributeBegin
  {material}
  Shape "sphere" "float radius" [ 1 ]
AttributeEnd
AttributeBegin
  Material "matte" "rgb Kd" [ 0.5 0.5 0.5 ]
  Shape "trianglemesh" "point P" [ -4 -1 -4  4 -1 -4  4 -1 4  -4 -1 4 ]
    "integer indices" [ 0 1 2 0 2 3 ]
AttributeEnd
WorldEnd
"#
    )
}

/// Materials of every kind (`materials.rs`), with glossy plastic at α = 0.005 among them.
fn materials() -> Vec<(&'static str, &'static str)> {
    vec![
        ("matte", r#"Material "matte" "rgb Kd" [ 0.7 0.5 0.3 ]"#),
        (
            "oren-nayar",
            r#"Material "matte" "rgb Kd" [ 0.6 0.6 0.6 ] "float sigma" [ 30 ]"#,
        ),
        (
            "plastic a=0.005",
            r#"Material "plastic" "rgb Kd" [ 0.07 0.09 0.13 ] "rgb Ks" [ 1 1 1 ] "float roughness" [ 0.005 ] "bool remaproughness" "false""#,
        ),
        (
            "plastic",
            r#"Material "plastic" "rgb Kd" [ 0.4 0.2 0.2 ] "rgb Ks" [ 0.5 0.5 0.5 ] "float roughness" [ 0.1 ]"#,
        ),
        ("metal", r#"Material "metal" "float roughness" [ 0.05 ]"#),
        (
            "metal anisotropic",
            r#"Material "metal" "float uroughness" [ 0.02 ] "float vroughness" [ 0.3 ] "bool remaproughness" "false""#,
        ),
        (
            "uber",
            r#"Material "uber" "rgb Kd" [ 0.3 0.4 0.3 ] "rgb Ks" [ 0.3 0.3 0.3 ] "rgb Kr" [ 0.2 0.2 0.2 ] "float roughness" [ 0.05 ]"#,
        ),
        (
            "substrate",
            r#"Material "substrate" "rgb Kd" [ 0.5 0.3 0.2 ] "rgb Ks" [ 0.2 0.2 0.2 ] "float uroughness" [ 0.05 ] "float vroughness" [ 0.2 ]"#,
        ),
        (
            "translucent",
            r#"Material "translucent" "rgb Kd" [ 0.4 0.4 0.4 ] "rgb Ks" [ 0.3 0.3 0.3 ] "rgb reflect" [ 0.6 0.6 0.6 ] "rgb transmit" [ 0.4 0.4 0.4 ] "float roughness" [ 0.2 ]"#,
        ),
        (
            "rough glass",
            r#"Material "glass" "float uroughness" [ 0.1 ] "float vroughness" [ 0.1 ] "bool remaproughness" "false""#,
        ),
        ("glass", r#"Material "glass""#),
        ("mirror", r#"Material "mirror""#),
        (
            "mix",
            r#"MakeNamedMaterial "a" "string type" "matte" "rgb Kd" [ 0.8 0.2 0.2 ]
  MakeNamedMaterial "b" "string type" "plastic" "rgb Kd" [ 0.1 0.1 0.1 ] "rgb Ks" [ 0.8 0.8 0.8 ] "float roughness" [ 0.02 ]
  Material "mix" "string namedmaterial1" "a" "string namedmaterial2" "b" "rgb amount" [ 0.3 0.5 0.7 ]"#,
        ),
        (
            "disney",
            r#"Material "disney" "rgb color" [ 0.6 0.4 0.3 ] "float metallic" [ 0.3 ] "float roughness" [ 0.3 ] "float clearcoat" [ 0.5 ] "float sheen" [ 0.3 ]"#,
        ),
        (
            "disney transmissive",
            r#"Material "disney" "rgb color" [ 0.8 0.8 0.8 ] "float spectrans" [ 0.6 ] "float roughness" [ 0.2 ]"#,
        ),
        (
            "hair",
            r#"Material "hair" "rgb sigma_a" [ 0.3 0.5 0.9 ] "float beta_m" [ 0.3 ] "float beta_n" [ 0.4 ]"#,
        ),
    ]
}

fn sphere_light(l: f32) -> String {
    format!(
        r#"AttributeBegin
  Translate 1.6 2.4 -1.2
  AreaLightSource "diffuse" "rgb L" [ {l} {l} {l} ]
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "sphere" "float radius" [ 0.45 ]
AttributeEnd"#
    )
}

/// Lights that BSDF sampling can find.
fn area_lights(dir: &Path) -> Vec<(&'static str, String)> {
    write_env_map(&dir.join("env.pfm"));
    vec![
        ("sphere light", sphere_light(6.0)),
        // pbrt-v3 samples a scaled sphere's cone with the unscaled radius (it warns "Scaling
        // detected"); these must agree with BSDF sampling.
        (
            "scaled sphere light",
            r#"AttributeBegin
  Translate 1.6 2.4 -1.2
  Scale 0.45 0.45 0.45
  AreaLightSource "diffuse" "rgb L" [ 6 6 6 ]
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "sphere" "float radius" [ 1 ]
AttributeEnd"#
                .to_string(),
        ),
        (
            "stretched sphere light",
            r#"AttributeBegin
  Translate -1.4 2.2 -1
  Scale 0.7 0.3 0.5
  AreaLightSource "diffuse" "rgb L" [ 6 6 6 ]
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "sphere" "float radius" [ 1 ]
AttributeEnd"#
                .to_string(),
        ),
        (
            "quad light",
            r#"AttributeBegin
  AreaLightSource "diffuse" "rgb L" [ 4 3 2 ]
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "trianglemesh" "point P" [ -1 2.5 -1  1 2.5 -1  1 2.5 1  -1 2.5 1 ]
    "integer indices" [ 0 2 1 0 3 2 ]
AttributeEnd"#
                .to_string(),
        ),
        (
            "two-sided disk light",
            r#"AttributeBegin
  Translate -1.5 2 -0.5
  Rotate 120 1 0 0
  AreaLightSource "diffuse" "rgb L" [ 3 3 3 ] "bool twosided" "true"
  Material "matte" "rgb Kd" [ 0 0 0 ]
  Shape "disk" "float radius" [ 0.8 ]
AttributeEnd"#
                .to_string(),
        ),
        (
            "infinite light",
            r#"LightSource "infinite" "rgb L" [ 0.6 0.7 0.8 ]"#.to_string(),
        ),
        (
            "environment map",
            r#"LightSource "infinite" "string mapname" "env.pfm""#.to_string(),
        ),
        (
            "two lights",
            format!(
                "{}\nLightSource \"infinite\" \"rgb L\" [ 0.2 0.2 0.2 ]",
                sphere_light(6.0)
            ),
        ),
    ]
}

/// A small lat-long map with a bright patch, as PFM.
fn write_env_map(path: &Path) {
    let (w, h) = (32usize, 16usize);
    let mut pixels = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let v = if (4..7).contains(&y) && (8..13).contains(&x) {
                [12.0, 10.0, 8.0]
            } else {
                [0.2 + 0.02 * x as f32, 0.3, 0.4 + 0.03 * y as f32]
            };
            pixels.push(v);
        }
    }
    let img = caustica::imageio::RgbImage {
        width: w,
        height: h,
        pixels,
    };
    caustica::imageio::write_image(path, &img).unwrap();
}

fn delta_lights() -> Vec<(&'static str, String)> {
    vec![
        (
            "point light",
            r#"LightSource "point" "point from" [ -1.5 2.5 -1 ] "rgb I" [ 6 6 6 ]"#.into(),
        ),
        (
            "spot light",
            r#"LightSource "spot" "point from" [ 0 3 -2 ] "point to" [ 0 0 0 ] "rgb I" [ 20 20 20 ] "float coneangle" [ 25 ] "float conedeltaangle" [ 8 ]"#.into(),
        ),
        (
            "distant light",
            r#"LightSource "distant" "point from" [ -1 3 -1 ] "point to" [ 0 0 0 ] "rgb L" [ 2 2 2 ]"#.into(),
        ),
        (
            "goniometric light",
            r#"AttributeBegin
  Translate -1.5 2.5 -1
  LightSource "goniometric" "rgb I" [ 5 5 5 ]
AttributeEnd"#
                .into(),
        ),
        (
            "projection light",
            r#"AttributeBegin
  Translate 0 3 -0.5
  Rotate 90 1 0 0
  LightSource "projection" "rgb I" [ 20 20 20 ] "float fov" [ 40 ]
AttributeEnd"#
                .into(),
        ),
    ]
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("caustica-mis-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Lobes so sharp that light sampling alone, under broad lights, finds their highlights
/// too rarely for a sample variance to mean anything (a few huge samples per pixel; light
/// seen through two rough refractions is the worst): for these only BSDF sampling is
/// compared with MIS. (Checked by hand: the light-only image of rough glass under the
/// environment map creeps towards MIS's as samples grow, 0.4 of it at 512 per pixel in the
/// worst block, 0.94 at 65,536.)
fn is_sharp(material: &str) -> bool {
    material.contains("0.005")
        || material.contains("anisotropic")
        || material.contains("rough glass")
}

#[test]
fn light_bsdf_and_mis_agree_for_area_lights() {
    let dir = temp_dir("area");
    let mut checked = 0;
    let spp = 512;
    for (mname, mat) in materials() {
        for (lname, light) in area_lights(&dir) {
            let name = format!("{mname} under {lname}");
            let s = scene(&scene_text(mat, &light, spp), &dir);
            let mis = render(&s, DirectStrategy::Mis, spp, 1);
            let bo = render(&s, DirectStrategy::Bsdf, spp, 3);
            assert_precise(&name, &mis, 0.03);
            if !is_sharp(mname) {
                let lo = render(&s, DirectStrategy::Light, spp, 2);
                assert_agree(&name, &mis, &lo, "MIS and light sampling");
            }
            assert_agree(&name, &mis, &bo, "MIS and BSDF sampling");
            checked += 1;
        }
    }
    assert_eq!(checked, materials().len() * area_lights(&dir).len());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn delta_lights_add_to_what_bsdf_sampling_finds() {
    let dir = temp_dir("delta");
    let spp = 256;
    for (mname, mat) in materials() {
        if is_sharp(mname) {
            // Light sampling of the delta light is the only estimator for its part, and it
            // is as heavy-tailed here as above.
            continue;
        }
        for (lname, delta) in delta_lights() {
            let name = format!("{mname} under {lname}");
            let both = format!("{delta}\n{}", sphere_light(6.0));
            let s_both = scene(&scene_text(mat, &both, spp), &dir);
            let s_delta = scene(&scene_text(mat, &delta, spp), &dir);
            let mis = render(&s_both, DirectStrategy::Mis, spp, 1);
            let lo = render(&s_both, DirectStrategy::Light, spp, 2);
            assert_agree(&name, &mis, &lo, "MIS and light sampling");
            // BSDF sampling finds the sphere light only; light sampling of the delta light
            // alone supplies the rest.
            let bo = render(&s_both, DirectStrategy::Bsdf, spp, 3);
            let d = render(&s_delta, DirectStrategy::Light, spp, 4);
            let sum = Stats {
                hits: bo.hits.iter().zip(&d.hits).map(|(a, b)| a + b).collect(),
                mean: bo
                    .mean
                    .iter()
                    .zip(&d.mean)
                    .map(|(a, b)| [a[0] + b[0], a[1] + b[1], a[2] + b[2]])
                    .collect(),
                var_of_mean: bo
                    .var_of_mean
                    .iter()
                    .zip(&d.var_of_mean)
                    .map(|(a, b)| [a[0] + b[0], a[1] + b[1], a[2] + b[2]])
                    .collect(),
            };
            assert_agree(&name, &mis, &sum, "MIS and BSDF sampling + the delta light");
            // The delta light really lights the scene (else the sum would test nothing).
            let (m, _) = region(&d, 1, &|_, _| true);
            assert!(m > 1e-3, "{name}: the delta light adds nothing ({m})");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_path_tracer_default_is_mis_with_the_light_bvh() {
    let d = PathSettings::default();
    assert_eq!(d.direct, DirectStrategy::Mis);
    let dir = temp_dir("default");
    let s = scene(
        &scene_text("Material \"matte\"", &sphere_light(1.0), 4),
        &dir,
    );
    match &s.integrator {
        IntegratorSettings::Path(p) => {
            assert_eq!(p.light_strategy, path::LightStrategy::Bvh);
        }
        _ => panic!("not the path tracer"),
    }
    let _ = std::fs::remove_dir_all(&dir);
    let _ = Rgb::BLACK;
}

/// A coarse UV sphere (8 × 4 facets) with smooth per-vertex normals: its shading normals
/// differ from the facets' geometric normals by up to about 25°.
fn faceted_sphere() -> String {
    let (nt, np) = (4usize, 8usize);
    let (mut p, mut n, mut idx) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..=nt {
        let th = std::f64::consts::PI * i as f64 / nt as f64;
        for j in 0..np {
            let ph = 2.0 * std::f64::consts::PI * j as f64 / np as f64;
            let v = [th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()];
            p.extend(v.iter().map(|c| format!("{c:.6}")));
            n.extend(v.iter().map(|c| format!("{c:.6}")));
        }
    }
    for i in 0..nt {
        for j in 0..np {
            let (a, b) = (i * np + j, i * np + (j + 1) % np);
            let (c, d) = (a + np, b + np);
            idx.extend([a, b, c, b, d, c].iter().map(|k| k.to_string()));
        }
    }
    format!(
        "Shape \"trianglemesh\" \"point P\" [ {} ] \"normal N\" [ {} ] \"integer indices\" [ {} ]",
        p.join(" "),
        n.join(" "),
        idx.join(" ")
    )
}

fn furnace_text(prelude: &str, material: &str, shape: &str, spp: u32) -> String {
    format!(
        r#"
LookAt 0 0 -4  0 0 0  0 1 0
Camera "perspective" "float fov" [ 32 ]
Sampler "random" "integer pixelsamples" [ {spp} ]
PixelFilter "box"
Film "image" "integer xresolution" [ {RES} ] "integer yresolution" [ {RES} ]
Integrator "path" "integer maxdepth" [ 40 ] "float rrthreshold" [ 0 ]
WorldBegin
LightSource "infinite" "rgb L" [ 1 1 1 ]
AttributeBegin
  {prelude}
  {material}
  {shape}
AttributeEnd
WorldEnd
"#
    )
}

/// White (or as white as the model allows) versions of the materials, and whether they are
/// lossless (reflect and transmit everything).
fn white_materials() -> Vec<(&'static str, &'static str, bool)> {
    vec![
        ("matte", r#"Material "matte" "rgb Kd" [ 1 1 1 ]"#, true),
        (
            "oren-nayar",
            r#"Material "matte" "rgb Kd" [ 1 1 1 ] "float sigma" [ 20 ]"#,
            false,
        ),
        (
            "plastic",
            r#"Material "plastic" "rgb Kd" [ 0.5 0.5 0.5 ] "rgb Ks" [ 0.5 0.5 0.5 ] "float roughness" [ 0.05 ]"#,
            false,
        ),
        (
            "plastic a=0.005",
            r#"Material "plastic" "rgb Kd" [ 0.5 0.5 0.5 ] "rgb Ks" [ 0.5 0.5 0.5 ] "float roughness" [ 0.005 ] "bool remaproughness" "false""#,
            false,
        ),
        (
            "metal",
            r#"Material "metal" "float roughness" [ 0.1 ]"#,
            false,
        ),
        ("mirror", r#"Material "mirror" "rgb Kr" [ 1 1 1 ]"#, true),
        ("glass", r#"Material "glass""#, true),
        (
            "rough glass",
            r#"Material "glass" "float uroughness" [ 0.2 ] "float vroughness" [ 0.2 ] "bool remaproughness" "false""#,
            false,
        ),
        (
            "uber",
            r#"Material "uber" "rgb Kd" [ 0.4 0.4 0.4 ] "rgb Ks" [ 0.3 0.3 0.3 ] "rgb Kr" [ 0.2 0.2 0.2 ] "rgb Kt" [ 0 0 0 ] "float roughness" [ 0.1 ]"#,
            false,
        ),
        (
            "substrate",
            r#"Material "substrate" "rgb Kd" [ 1 1 1 ] "rgb Ks" [ 0.04 0.04 0.04 ] "float uroughness" [ 0.1 ] "float vroughness" [ 0.1 ]"#,
            false,
        ),
        (
            "translucent",
            r#"Material "translucent" "rgb Kd" [ 0.5 0.5 0.5 ] "rgb Ks" [ 0.5 0.5 0.5 ] "rgb reflect" [ 0.5 0.5 0.5 ] "rgb transmit" [ 0.5 0.5 0.5 ] "float roughness" [ 0.1 ]"#,
            false,
        ),
        (
            "mix",
            r#"MakeNamedMaterial "a" "string type" "matte" "rgb Kd" [ 1 1 1 ]
  MakeNamedMaterial "b" "string type" "mirror" "rgb Kr" [ 1 1 1 ]
  Material "mix" "string namedmaterial1" "a" "string namedmaterial2" "b" "rgb amount" [ 0.5 0.5 0.5 ]"#,
            true,
        ),
        // pbrt-v3's Disney model reflects more than it receives at colour 1 even on smooth
        // surfaces (its retro-reflection term); 0.8 keeps it below 1.
        (
            "disney",
            r#"Material "disney" "rgb color" [ 0.8 0.8 0.8 ] "float roughness" [ 0.4 ]"#,
            false,
        ),
        (
            "hair",
            r#"Material "hair" "rgb sigma_a" [ 0 0 0 ] "float beta_m" [ 0.3 ] "float beta_n" [ 0.3 ]"#,
            false,
        ),
    ]
}

#[test]
fn white_furnace_with_shading_normals() {
    // In a uniform environment of radiance 1, nothing may come out brighter than 1, lossless
    // materials stay near 1, and the three estimators agree, also where the shading normals
    // (a coarse mesh's smooth normals, or a bump map) disagree with the geometric ones.
    let dir = temp_dir("furnace");
    let spp = 256;
    let shapes = [
        ("faceted sphere", "", faceted_sphere()),
        (
            "bumped sphere",
            r#"Texture "bumps" "float" "wrinkled" "float roughness" [ 0.6 ]
  Texture "b" "float" "scale" "texture tex1" "bumps" "float tex2" [ 0.15 ]"#,
            r#"Shape "sphere" "float radius" [ 1 ]"#.into(),
        ),
    ];
    for (mname, mat, lossless) in white_materials() {
        for (sname, prelude, shape) in &shapes {
            let name = format!("{mname} on a {sname}");
            let mat = if *sname == "bumped sphere" {
                format!("{mat} \"texture bumpmap\" \"b\"")
            } else {
                mat.to_string()
            };
            let s = scene(&furnace_text(prelude, &mat, shape, spp), &dir);
            let mis = render(&s, DirectStrategy::Mis, spp, 1);
            let bo = render(&s, DirectStrategy::Bsdf, spp, 3);
            // Centre 8 × 8 pixels: the object.
            let centre = |x: usize, y: usize| (4..12).contains(&x) && (4..12).contains(&y);
            for c in 0..3 {
                for (label, st) in [("MIS", &mis), ("BSDF sampling", &bo)] {
                    let (m, v) = region(st, c, &centre);
                    assert!(
                        m <= 1.0 + 5.0 * v.sqrt() + 1e-3,
                        "{name}: {label} reflects more than it receives: {m:.4} ± {:.4}",
                        v.sqrt()
                    );
                    // (A bump-mapped dielectric loses energy as pbrt-v3's does: a refraction about
                    // the bumped normal that stays on the geometric surface's near side still
                    // takes the 1/η² radiance scale of entering.)
                    if lossless && *sname != "bumped sphere" {
                        assert!(m >= 0.9, "{name}: {label} loses energy: {m:.4}");
                    }
                }
            }
            assert_agree(&name, &mis, &bo, "MIS and BSDF sampling");
            if !is_sharp(mname) {
                let lo = render(&s, DirectStrategy::Light, spp, 2);
                assert_agree(&name, &mis, &lo, "MIS and light sampling");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
