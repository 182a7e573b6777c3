//! Ray spawning never re-hits the surface it leaves, at the scales real scenes use
//! (1e-3 to 1e4 world units), for meshes, spheres and instances.

use caustica::geometry::{vec3, Ray, Vec3};
use caustica::sampling::{uniform_sample_sphere, Rng};
use caustica::scene::{load_str, Scene};
use std::path::Path;

fn scene(scale: f64, offset: f64) -> Scene {
    // A bumpy closed mesh (an octahedron-like sphere of 4096 facets), a sphere and an instance
    // of the mesh, all scaled and moved far from the origin.
    let n = 32;
    let mut p = String::new();
    let mut idx = String::new();
    for i in 0..=n {
        for j in 0..n {
            let th = std::f64::consts::PI * i as f64 / n as f64;
            let ph = 2.0 * std::f64::consts::PI * j as f64 / n as f64;
            let r = 1.0 + 0.1 * (5.0 * th).sin() * (7.0 * ph).cos();
            p += &format!(
                "{} {} {} ",
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos()
            );
        }
    }
    for i in 0..n {
        for j in 0..n {
            let a = i * n + j;
            let b = i * n + (j + 1) % n;
            idx += &format!("{a} {} {b} {b} {} {} ", a + n, a + n, b + n);
        }
    }
    load_str(
        &format!(
            r#"
WorldBegin
LightSource "point"
# The object is defined at the origin (its shapes take the CTM of the definition, and an
# instance applies its own CTM on top, as in pbrt-v3).
ObjectBegin "blob"
  Shape "trianglemesh" "point P" [ {p} ] "integer indices" [ {idx} ]
ObjectEnd
Translate {offset} {offset} {offset}
Scale {scale} {scale} {scale}
Shape "trianglemesh" "point P" [ {p} ] "integer indices" [ {idx} ]
AttributeBegin
  Translate 3 0 0
  Shape "sphere" "float radius" [ 1 ]
AttributeEnd
AttributeBegin
  Translate -3 0 0
  Rotate 30 1 1 0
  ObjectInstance "blob"
AttributeEnd
WorldEnd
"#
        ),
        "spawn.pbrt",
        Path::new("."),
    )
    .unwrap()
}

#[test]
fn spawned_rays_do_not_self_intersect_at_any_scale() {
    for &(scale, offset) in &[
        (1e-3, 0.0),
        (1e-3, 0.05),
        (1.0, 0.0),
        (1.0, 100.0),
        (1e4, 0.0),
        (1e4, 3e4),
    ] {
        let s = scene(scale, offset);
        let b = s.geometry.bounds();
        let c = b.centroid();
        let radius = b.diagonal().length();
        let mut rng = Rng::new(11);
        let mut hits = 0;
        let mut bad = 0;
        for k in 0..20000 {
            // A ray from outside towards one of the three objects.
            let target = c
                + vec3((k % 3) as f32 - 1.0, 0.0, 0.0) * (3.0 * scale as f32)
                + uniform_sample_sphere(rng.uniform2()) * (0.7 * scale as f32);
            let o = c + uniform_sample_sphere(rng.uniform2()) * radius;
            let ray = Ray::new(o, (target - o).normalize(), f32::INFINITY);
            let Some(h1) = s.geometry.intersect(&ray) else {
                continue;
            };
            let si = s.geometry.interaction(&ray, &h1);
            hits += 1;
            // Leave on either side — reflection and transmission — at least a little away from
            // the tangent plane. The spawned ray may hit other surfaces (the mesh is bumpy, so
            // concave), but never its own primitive at its own point: a triangle cannot be
            // hit twice, and the sphere only on its far side.
            for side in [1.0f32, -1.0] {
                let mut d = uniform_sample_sphere(rng.uniform2());
                if d.dot(si.n) * side < 0.0 {
                    d = -d;
                }
                if d.dot(si.n).abs() < 0.1 {
                    continue;
                }
                let r2 = si.spawn_ray(d);
                if let Some(h2) = s.geometry.intersect(&r2) {
                    let same = h2.prim == h1.prim && h2.instance == h1.instance;
                    let p2 = s.geometry.interaction(&r2, &h2).p;
                    if same && p2.distance(si.p) < 0.05 * scale as f32 {
                        bad += 1;
                    }
                }
                // A shadow ray to a nearby point on the same side never reports the surface.
                let sh = si.spawn_ray_to(si.p + d * (0.01 * scale as f32));
                if let Some(h3) = s.geometry.intersect(&sh) {
                    if h3.prim == h1.prim && h3.instance == h1.instance {
                        bad += 1;
                    }
                }
            }
        }
        assert!(
            hits > 5000,
            "scale {scale}, offset {offset}: only {hits} hits"
        );
        assert_eq!(
            bad, 0,
            "scale {scale}, offset {offset}: {bad} spawned rays re-hit their own surface"
        );
    }
    let _ = Vec3::ZERO;
}
