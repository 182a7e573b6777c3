//! Participating media: scene errors, exact and analytic radiance, and SPPM against the
//! volumetric path tracer (`volpath`) on fog and smoke scenes. No stored pixels: every
//! expectation is computed, and tolerances come from the renders' own noise.

use caustica::filters::FilterSampler;
use caustica::integrators::path::{self, PathSettings};
use caustica::integrators::sppm::{self, RenderOptions};
use caustica::integrators::{make_sampler, IntegratorSettings, SppmSettings};
use caustica::scene::{load_str, Scene};
use caustica::spectrum::Rgb;
use std::path::Path;

fn scene(text: &str) -> Scene {
    load_str(text, "media.pbrt", Path::new(".")).expect("scene loads")
}

fn error_of(text: &str) -> String {
    match load_str(text, "media.pbrt", Path::new(".")) {
        Ok(_) => panic!("the scene should not load"),
        Err(e) => e.to_string(),
    }
}

fn path_image(s: &Scene, spp: u32, settings: &PathSettings) -> Vec<Rgb> {
    let sampler = make_sampler(s, spp, 0);
    let filter = FilterSampler::new(s.filter.clone());
    path::render(
        s,
        settings,
        &sampler,
        &filter,
        &RenderOptions::default(),
        None,
    )
    .unwrap()
    .image
}

fn volpath(s: &Scene, spp: u32, max_depth: u32) -> Vec<Rgb> {
    let settings = PathSettings {
        max_depth,
        volumetric: true,
        ..Default::default()
    };
    path_image(s, spp, &settings)
}

fn plain_path(s: &Scene, spp: u32) -> Vec<Rgb> {
    let settings = match &s.integrator {
        IntegratorSettings::Path(p) => PathSettings {
            volumetric: false,
            ..p.clone()
        },
        _ => PathSettings::default(),
    };
    path_image(s, spp, &settings)
}

fn sppm_image(s: &Scene, iterations: u32, photons: i64, radius: f32, max_depth: u32) -> Vec<Rgb> {
    let set = SppmSettings {
        iterations,
        photons_per_iteration: photons,
        radius,
        max_depth,
        ..Default::default()
    };
    sppm::render(s, &set, &RenderOptions::default(), None, None)
        .unwrap()
        .image
}

const HEADER: &str = r#"MakeNamedMedium "fog" "string type" "homogeneous""#;

#[test]
fn bad_media_are_located_errors() {
    let world = |body: &str| format!("Camera \"perspective\"\nWorldBegin\n{body}\nWorldEnd\n");
    let e = error_of(&world("MediumInterface \"nowhere\" \"\""));
    assert!(
        e.contains("media.pbrt:3:") && e.contains("unknown medium \"nowhere\""),
        "{e}"
    );
    let e = error_of(&world(
        "MakeNamedMedium \"g\" \"string type\" \"heterogeneous\" \"integer nx\" 2 \"integer ny\" 2 \"integer nz\" 2 \"float density\" [1 1 1]",
    ));
    assert!(e.contains("media.pbrt:3:") && e.contains("density"), "{e}");
    let e = error_of(&world(&format!(
        "{HEADER} \"rgb sigma_a\" [-1 0 0] \"rgb sigma_s\" [1 1 1]"
    )));
    assert!(e.contains("media.pbrt:3:") && e.contains("sigma_a"), "{e}");
    let e = error_of(&world(&format!("{HEADER} \"float g\" 1.5")));
    assert!(e.contains("\"g\""), "{e}");
    let e = error_of(&world("MakeNamedMedium \"m\" \"string type\" \"foam\""));
    assert!(e.contains("unknown medium type \"foam\""), "{e}");
    let e = error_of(&world("MakeNamedMedium \"m\" \"rgb sigma_a\" [1 1 1]"));
    assert!(e.contains("no \"string type\""), "{e}");
    let e = error_of("Integrator \"sppm\" \"float volumeradius\" -1\nWorldBegin\nWorldEnd\n");
    assert!(
        e.contains("media.pbrt:1:") && e.contains("volumeradius"),
        "{e}"
    );
    // The volume radius defaults to four times the radius, and the parameter sets it.
    let s = scene("Integrator \"sppm\" \"float radius\" 0.5\nWorldBegin\nWorldEnd\n");
    match &s.integrator {
        IntegratorSettings::Sppm(p) => assert_eq!(p.initial_volume_radius(), 2.0),
        other => panic!("{other:?}"),
    }
    let s = scene("Integrator \"sppm\" \"float volumeradius\" 0.3\nWorldBegin\nWorldEnd\n");
    match &s.integrator {
        IntegratorSettings::Sppm(p) => assert_eq!(p.initial_volume_radius(), 0.3),
        other => panic!("{other:?}"),
    }
}

/// An orthographic view of an emitting wall 5 units away through an absorbing medium
/// (σs = 0): every pixel is exactly the vacuum image times exp(−σa · 5), per channel.
#[test]
fn absorbing_medium_is_exactly_the_transmittance_weighted_image() {
    let text = |medium: bool| {
        let (decl, mi) = if medium {
            (
                format!("{HEADER} \"rgb sigma_a\" [0.1 0.3 0.6] \"rgb sigma_s\" [0 0 0]\n"),
                "MediumInterface \"\" \"fog\"\n",
            )
        } else {
            (String::new(), "")
        };
        format!(
            r#"{decl}{mi}LookAt 0 0 5  0 0 0  0 1 0
Camera "orthographic" "float screenwindow" [-1 1 -1 1]
Film "image" "integer xresolution" [8] "integer yresolution" [8]
Integrator "volpath"
WorldBegin
{mi}AttributeBegin
AreaLightSource "diffuse" "rgb L" [1 2 3] "bool twosided" true
Shape "trianglemesh" "point P" [-5 -5 0 5 -5 0 5 5 0 -5 5 0] "integer indices" [0 1 2 0 2 3]
AttributeEnd
WorldEnd
"#
        )
    };
    let fog = scene(&text(true));
    let vacuum = scene(&text(false));
    let tr = [0.1f32, 0.3, 0.6].map(|a| (-a * 5.0).exp());
    let want = plain_path(&vacuum, 4);
    for (name, got) in [
        ("volpath", volpath(&fog, 4, 5)),
        ("sppm", sppm_image(&fog, 2, 1000, 0.1, 5)),
    ] {
        for (g, w) in got.iter().zip(&want) {
            for c in 0..3 {
                let expect = w[c] * tr[c];
                assert!(
                    (g[c] - expect).abs() <= 1e-5 * expect,
                    "{name}: channel {c}: {} against {expect}",
                    g[c]
                );
            }
        }
    }
}

/// Henyey–Greenstein with the convention of `caustica::media::phase`.
fn hg(cos_theta: f64, g: f64) -> f64 {
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * cos_theta).powf(1.5))
}

/// Single scattering of a point light in an infinite homogeneous medium, seen along the +z
/// axis: L = ∫ e^{−σt s} σs p(θ) I / r² e^{−σt r} ds, by quadrature, against volpath and SPPM
/// with maxdepth 1 (one scattering event).
#[test]
fn single_scattering_in_an_infinite_medium_matches_quadrature() {
    let (sa, ss, g, i) = (0.05f64, 0.2f64, 0.3f64, 10.0f64);
    let text = format!(
        r#"{HEADER} "rgb sigma_a" [{sa} {sa} {sa}] "rgb sigma_s" [{ss} {ss} {ss}] "float g" {g}
MediumInterface "" "fog"
LookAt 0 0 0  0 0 1  0 1 0
Camera "perspective" "float fov" [0.1]
Film "image" "integer xresolution" [8] "integer yresolution" [8]
WorldBegin
MediumInterface "" "fog"
LightSource "point" "point from" [1 0 3] "rgb I" [{i} {i} {i}]
WorldEnd
"#
    );
    let s = scene(&text);
    let st = sa + ss;
    let (n, s_max) = (400_000, 150.0f64);
    let h = s_max / n as f64;
    let mut want = 0.0;
    for k in 0..n {
        let s = (k as f64 + 0.5) * h;
        let to_light = [1.0, 0.0, 3.0 - s];
        let r2 = to_light.iter().map(|v| v * v).sum::<f64>();
        let r = r2.sqrt();
        let cos = to_light[2] / r;
        want += (-st * s).exp() * ss * hg(cos, g) * i / r2 * (-st * r).exp() * h;
    }
    for (name, img) in [
        ("volpath", volpath(&s, 1024, 1)),
        ("sppm", sppm_image(&s, 1024, 100, 0.1, 1)),
    ] {
        let v: Vec<f64> = img.iter().map(|p| p[1] as f64).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let se = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>()
            / (v.len() * (v.len() - 1)) as f64)
            .sqrt();
        assert!(
            (m - want).abs() <= 4.0 * se + 0.01 * want,
            "{name}: {m} ± {se} against {want}"
        );
    }
}

/// Mean of channel `c` over block (bx, by) of an image w wide, and its standard error from
/// the pixels' spread.
fn block(img: &[Rgb], w: usize, b: usize, bx: usize, by: usize, c: usize) -> (f64, f64) {
    let mut v = Vec::new();
    for y in by * b..(by + 1) * b {
        for x in bx * b..(bx + 1) * b {
            v.push(img[y * w + x][c] as f64);
        }
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    (m, (var / v.len() as f64).sqrt())
}

/// SPPM and volpath agree block by block: |a − b| within 4 combined standard errors plus 6%
/// of the mean (SPPM's kernel bias at the final radius; the box's image varies slowly, so
/// the bias is small against it).
fn assert_agree(name: &str, a: &[Rgb], b: &[Rgb], w: usize, bs: usize) {
    let h = a.len() / w;
    for by in 0..h / bs {
        for bx in 0..w / bs {
            for c in 0..3 {
                let (ma, sa) = block(a, w, bs, bx, by, c);
                let (mb, sb) = block(b, w, bs, bx, by, c);
                let tol = 4.0 * (sa * sa + sb * sb).sqrt() + 0.06 * mb.abs().max(ma.abs());
                assert!(
                    (ma - mb).abs() <= tol,
                    "{name}: block ({bx}, {by}) channel {c}: sppm {ma} ± {sa}, volpath {mb} ± {sb}"
                );
            }
        }
    }
}

/// A closed box of diffuse walls with a ceiling light, filled with a medium given by
/// `medium` (its MakeNamedMedium parameters) inside a boundary box, and a glass sphere.
fn fog_box(medium: &str, boundary: &str) -> String {
    format!(
        r#"MakeNamedMedium "fog" {medium}
LookAt 0 1 3.6  0 1 0  0 1 0
Camera "perspective" "float fov" [40]
Film "image" "integer xresolution" [32] "integer yresolution" [32]
WorldBegin
AttributeBegin
Material "matte" "rgb Kd" [0.6 0.6 0.6]
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3  4 5 6 4 6 7  8 9 10 8 10 11  12 13 14 12 14 15  16 17 18 16 18 19]
  "point P" [-1 0 -1  1 0 -1  1 0 1  -1 0 1
             -1 2 -1  -1 2 1  1 2 1  1 2 -1
             -1 0 -1  -1 2 -1  1 2 -1  1 0 -1
             -1 0 -1  -1 0 1  -1 2 1  -1 2 -1
             1 0 -1  1 2 -1  1 2 1  1 0 1]
AttributeEnd
AttributeBegin
AreaLightSource "diffuse" "rgb L" [4 4 4]
Translate 0 1.98 0
Shape "trianglemesh" "integer indices" [0 1 2 0 2 3] "point P" [-0.5 0 -0.5  0.5 0 -0.5  0.5 0 0.5  -0.5 0 0.5]
AttributeEnd
AttributeBegin
Material "glass" "float index" 1.5
Translate 0.3 0.6 0
Shape "sphere" "float radius" 0.3
AttributeEnd
AttributeBegin
Material ""
MediumInterface "fog" ""
{boundary}
AttributeEnd
WorldEnd
"#
    )
}

/// The boundary of the fog: a sphere of radius 0.92 in the middle of the room (its
/// normals point out, so that rays entering it take the inside medium).
const FOG_BOUNDARY: &str = r#"Translate 0 1 0
Shape "sphere" "float radius" 0.92"#;

#[test]
#[ignore = "slow in debug builds; run with --release --include-ignored"]
fn sppm_matches_volpath_in_a_homogeneous_fog_box() {
    let s = scene(&fog_box(
        r#""string type" "homogeneous" "rgb sigma_a" [0.1 0.15 0.2] "rgb sigma_s" [1.8 1.5 1.2] "float g" 0.4"#,
        FOG_BOUNDARY,
    ));
    let a = sppm_image(&s, 128, 40_000, 0.08, 6);
    let b = volpath(&s, 1024, 6);
    assert_agree("fog box", &a, &b, 32, 8);
}

#[test]
#[ignore = "slow in debug builds; run with --release --include-ignored"]
fn sppm_matches_volpath_in_a_heterogeneous_smoke_box() {
    // A 4×4×4 density grid over the boundary box (medium space = world space here), with
    // an empty corner and a dense core.
    let mut d = Vec::new();
    for z in 0..4 {
        for y in 0..4 {
            for x in 0..4 {
                let v = if x + y + z <= 1 {
                    0.0
                } else {
                    ((x * 7 + y * 3 + z * 5) % 6) as f32 * 0.4
                };
                d.push(format!("{v}"));
            }
        }
    }
    let medium = format!(
        r#""string type" "heterogeneous" "rgb sigma_a" [0.1 0.1 0.1] "rgb sigma_s" [1.6 1.4 1.2] "float g" 0.2 "integer nx" 4 "integer ny" 4 "integer nz" 4 "point p0" [-0.92 0.08 -0.92] "point p1" [0.92 1.92 0.92] "float density" [{}]"#,
        d.join(" ")
    );
    let s = scene(&fog_box(&medium, FOG_BOUNDARY));
    let a = sppm_image(&s, 128, 40_000, 0.08, 6);
    let b = volpath(&s, 1024, 6);
    assert_agree("smoke box", &a, &b, 32, 8);
}

/// A slab of scattering medium (thickness 2, chromatic σt) between an orthographic camera
/// inside it and an emitting wall, with maxdepth 0 (no scattered light counted): the
/// unscattered radiance is exactly Le · exp(−σt · 2), which the free-flight sampler's pass
/// weights must reproduce in expectation (within 4 standard errors).
#[test]
fn slab_transmittance_by_free_flight_sampling() {
    let text = format!(
        r#"{HEADER} "rgb sigma_a" [0.1 0.2 0.05] "rgb sigma_s" [0.3 0.5 0.9]
MediumInterface "" "fog"
LookAt 0 0 2  0 0 0  0 1 0
Camera "orthographic" "float screenwindow" [-1 1 -1 1]
Film "image" "integer xresolution" [16] "integer yresolution" [16]
WorldBegin
AttributeBegin
AreaLightSource "diffuse" "rgb L" [1 1 1] "bool twosided" true
Shape "trianglemesh" "point P" [-5 -5 0 5 -5 0 5 5 0 -5 5 0] "integer indices" [0 1 2 0 2 3]
AttributeEnd
WorldEnd
"#
    );
    let s = scene(&text);
    let img = volpath(&s, 64, 0);
    for (c, st) in [0.4f64, 0.7, 0.95].into_iter().enumerate() {
        let want = (-st * 2.0).exp();
        let v: Vec<f64> = img.iter().map(|p| p[c] as f64).collect();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let se = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>()
            / (v.len() * (v.len() - 1)) as f64)
            .sqrt();
        assert!(
            (m - want).abs() <= 4.0 * se + 1e-4,
            "channel {c}: {m} ± {se} against {want}"
        );
    }
}

/// The corpus's volume-caustic scene (fog in a sphere, a spot light through a glass ball):
/// SPPM and volpath agree on the upper half of the image. The lower half holds the
/// volumetric caustic below the glass ball, light from a point-like spot focused by a specular
/// surface, which no unidirectional path tracer can find (pbrt-v3's volpath shows only the
/// shadow there): that part is SPPM's alone.
#[test]
#[ignore = "slow in debug builds; run with --release --include-ignored"]
fn sppm_matches_volpath_on_the_corpus_volume_caustic_scene() {
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus/volume-caustic/caustic.pbrt");
    if !file.exists() {
        eprintln!("skipped: ../shared/corpus is not here");
        return;
    }
    let s = caustica::scene::load_file_at_resolution(&file, [32, 32]).unwrap();
    let a = sppm_image(&s, 64, 100_000, 0.1, 5);
    let b = volpath(&s, 1024, 5);
    let top = 32 * 16;
    assert_agree("volume-caustic (upper half)", &a[..top], &b[..top], 32, 8);
}
