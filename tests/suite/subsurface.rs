//! Subsurface scattering in the path tracer against its analytic value: a large flat slab of
//! a translucent material, seen and lit along its normal, sends back
//! L = (1 − F₀) · ρeff · (1 − F₀) / (c π) · E — the light that crosses the boundary (Fresnel
//! F₀ at normal incidence), the medium's effective albedo ρeff (the integral of the radial
//! profile over the plane), and the exit's directional term Sw = (1 − Fr) / (c π) — whatever
//! the mean free path, as long as the slab is wide compared with it. For `kdsubsurface` ρeff
//! is Kd by construction; for `subsurface` it is the table's effective albedo of σs / σt.
//! This checks the probe rays, their density over the three axes and the channel choice,
//! and the throughput bookkeeping of the path tracer, against the profile's own integral.

use caustica::bssrdf::{fresnel_moment1, BssrdfTable};
use caustica::filters::FilterSampler;
use caustica::integrators::path;
use caustica::integrators::sppm::RenderOptions;
use caustica::integrators::{make_sampler, IntegratorSettings};
use caustica::scene::{load_str, Scene};
use std::path::Path;

const ETA: f32 = 1.33;

fn scene(material: &str) -> Scene {
    let text = format!(
        r#"
LookAt 0 0 5  0 0 0  0 1 0
Camera "orthographic" "float screenwindow" [ -0.5 0.5 -0.5 0.5 ]
Sampler "halton" "integer pixelsamples" [ 1024 ]
PixelFilter "box"
Film "image" "integer xresolution" [ 8 ] "integer yresolution" [ 8 ]
Integrator "path" "integer maxdepth" [ 1 ]
WorldBegin
LightSource "distant" "point from" [ 0 0 1 ] "point to" [ 0 0 0 ] "rgb L" [ 2 2 2 ]
{material}
Shape "trianglemesh" "point P" [ -20 -20 0  20 -20 0  20 20 0  -20 20 0 ]
  "integer indices" [ 0 1 2 0 2 3 ]
WorldEnd
"#
    );
    load_str(&text, "slab.pbrt", Path::new(".")).unwrap_or_else(|e| panic!("{e}"))
}

fn mean_green(s: &Scene) -> (f64, f64) {
    let IntegratorSettings::Path(settings) = &s.integrator else {
        panic!("not the path tracer")
    };
    let sampler = make_sampler(s, 1024, 0);
    let filter = FilterSampler::new(s.filter.clone());
    let rep = path::render(
        s,
        settings,
        &sampler,
        &filter,
        &RenderOptions::default(),
        None,
    )
    .unwrap();
    let v: Vec<f64> = rep.image.iter().map(|p| p[1] as f64).collect();
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    (m, (var / v.len() as f64).sqrt())
}

fn expected(rho_eff: f64) -> f64 {
    let f0 = ((ETA as f64 - 1.0) / (ETA as f64 + 1.0)).powi(2);
    let c = 1.0 - 2.0 * fresnel_moment1(1.0 / ETA) as f64;
    (1.0 - f0) * rho_eff * (1.0 - f0) / (c * std::f64::consts::PI) * 2.0
}

#[test]
fn a_translucent_slab_returns_its_effective_albedo() {
    for (kd, mfp) in [(0.7f64, 0.02f64), (0.3, 0.05), (0.9, 0.01)] {
        let s = scene(&format!(
            r#"Material "kdsubsurface" "rgb Kd" [ {kd} {kd} {kd} ] "rgb mfp" [ {mfp} {mfp} {mfp} ] "float eta" [ {ETA} ]"#
        ));
        let (m, se) = mean_green(&s);
        let want = expected(kd);
        assert!(
            (m - want).abs() <= 4.0 * se + 0.02 * want,
            "kdsubsurface Kd {kd}, mfp {mfp}: {m:.4} ± {se:.4}, expected {want:.4}"
        );
    }
    // By coefficients: ρeff from the profile table.
    let table = BssrdfTable::new(0.0, ETA);
    for (sa, ss) in [(0.5f64, 20.0f64), (5.0, 30.0)] {
        let s = scene(&format!(
            r#"Material "subsurface" "rgb sigma_a" [ {sa} {sa} {sa} ] "rgb sigma_s" [ {ss} {ss} {ss} ] "float eta" [ {ETA} ]"#
        ));
        let (m, se) = mean_green(&s);
        let want = expected(table.effective_albedo((ss / (sa + ss)) as f32) as f64);
        assert!(
            (m - want).abs() <= 4.0 * se + 0.02 * want,
            "subsurface σa {sa}, σs {ss}: {m:.4} ± {se:.4}, expected {want:.4}"
        );
    }
}

#[test]
fn a_mix_keeps_its_first_materials_bssrdf() {
    // pbrt-v3's mix keeps the BSSRDF of its first material: light enters through that
    // material's transmission, scaled by the mix's weight a, so the slab returns a times
    // what the subsurface material alone returns (the second material here is black). The
    // same through a mix whose first material is itself a mix; a mix whose subsurface
    // material is the second one has no BSSRDF (the light passes through the slab).
    let kd = 0.7;
    let sss = format!(
        r#"MakeNamedMaterial "sss" "string type" "kdsubsurface" "rgb Kd" [ {kd} {kd} {kd} ] "rgb mfp" [ 0.02 0.02 0.02 ] "float eta" [ {ETA} ]
MakeNamedMaterial "black" "string type" "matte" "rgb Kd" [ 0 0 0 ]"#
    );
    let mix = |m1: &str, m2: &str, a: f64| {
        format!(
            r#"MakeNamedMaterial "{m1}-{m2}" "string type" "mix" "string namedmaterial1" "{m1}" "string namedmaterial2" "{m2}" "rgb amount" [ {a} {a} {a} ]"#
        )
    };
    for (a, nested) in [(0.6, false), (1.0, false), (0.6, true)] {
        let (defs, name) = if nested {
            // A mix of weight 1 first, then the mix of weight a.
            (
                format!(
                    "{}\n{}",
                    mix("sss", "black", 1.0),
                    mix("sss-black", "black", a)
                ),
                "sss-black-black",
            )
        } else {
            (mix("sss", "black", a), "sss-black")
        };
        let s = scene(&format!("{sss}\n{defs}\nNamedMaterial \"{name}\""));
        let (m, se) = mean_green(&s);
        let want = a * expected(kd);
        assert!(
            (m - want).abs() <= 4.0 * se + 0.02 * want,
            "mix a {a}, nested {nested}: {m:.4} ± {se:.4}, expected {want:.4}"
        );
    }
    let s = scene(&format!(
        "{sss}\n{}\nNamedMaterial \"black-sss\"",
        mix("black", "sss", 0.4)
    ));
    let (m, _) = mean_green(&s);
    assert!(m < 0.02 * expected(kd), "{m}");
}

#[test]
fn named_media_and_bad_parameters() {
    let s = scene(r#"Material "subsurface" "string name" "Ketchup" "float scale" [ 10 ]"#);
    assert!(s.materials.iter().any(|m| m.has_bssrdf()));
    for (bad, what) in [
        (
            r#"Material "subsurface" "string name" "Ketchupp""#,
            "Ketchupp",
        ),
        (r#"Material "subsurface" "float g" [ 1.5 ]"#, "\"g\""),
        (r#"Material "kdsubsurface" "float eta" [ -1 ]"#, "\"eta\""),
    ] {
        let text = format!("WorldBegin\n{bad}\nShape \"sphere\"\nWorldEnd\n");
        let Err(e) = load_str(&text, "bad.pbrt", Path::new(".")) else {
            panic!("{bad} was accepted")
        };
        assert!(e.to_string().contains(what), "{e}");
        assert_eq!(e.loc.as_ref().map(|l| l.line), Some(2), "{e}");
    }
}
