//! BVH benchmark: build time and single-thread closest-hit / shadow ray throughput on
//! incoherent rays, on all triangles of the corpus's killeroo-simple and coffee scenes (when
//! `../shared/corpus` is present) and on a bumpy sphere of one million triangles; before them,
//! the coherent camera and shadow rays of the killeroo scene.
//!
//! `cargo bench --bench bvh` (set CAUSTICA_BENCH_RAYS to change the ray count,
//! CAUSTICA_BENCH_ROUNDS the number of interleaved rounds (5) and CAUSTICA_BENCH_ONLY to a
//! part of a case's name to run only that case); with `--features embree` (needs Debian's
//! `libembree-dev`) the same rays also go through Embree 3, one ray at a time on one thread,
//! in the same rounds, and the median of the rounds' ratios of the rates is printed.

use caustica::accel::{Geometry, PrimInfo, ShapeRef, Width};
use caustica::geometry::{vec3, Ray, Vec3};
use caustica::sampling::{uniform_sample_sphere, Rng};
use caustica::shapes::{TriangleMesh, NONE};
use std::time::Instant;

#[cfg(feature = "embree")]
mod embree;

fn bumpy_sphere(n_theta: usize, n_phi: usize) -> TriangleMesh {
    let mut p = Vec::new();
    for i in 0..=n_theta {
        let theta = std::f32::consts::PI * i as f32 / n_theta as f32;
        for j in 0..n_phi {
            let phi = 2.0 * std::f32::consts::PI * j as f32 / n_phi as f32;
            let r = 1.0 + 0.05 * (7.0 * theta).sin() * (9.0 * phi).cos();
            p.push(vec3(
                r * theta.sin() * phi.cos(),
                r * theta.sin() * phi.sin(),
                r * theta.cos(),
            ));
        }
    }
    let mut indices = Vec::new();
    for i in 0..n_theta {
        for j in 0..n_phi {
            let a = (i * n_phi + j) as u32;
            let b = (i * n_phi + (j + 1) % n_phi) as u32;
            let c = a + n_phi as u32;
            let d = b + n_phi as u32;
            indices.extend_from_slice(&[a, c, b, b, c, d]);
        }
    }
    TriangleMesh {
        p,
        indices,
        alpha: NONE,
        ..Default::default()
    }
}

/// All triangles of a corpus scene in one mesh (world space), if the corpus is present.
fn scene_mesh(rel: &str) -> Option<TriangleMesh> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    let scene = caustica::scene::load_file(&path).ok()?;
    let mut out = TriangleMesh {
        alpha: NONE,
        ..Default::default()
    };
    for m in &scene.geometry.meshes {
        let base = out.p.len() as u32;
        out.p.extend_from_slice(&m.p);
        out.indices.extend(m.indices.iter().map(|i| i + base));
    }
    Some(out)
}

/// Rays of a real render: the killeroo scene's camera rays through every pixel centre, and
/// shadow rays from their hits towards the light's centre.
fn scene_rays() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/corpus/killeroo-simple/killeroo-simple.pbrt");
    let Ok(scene) = caustica::scene::load_file(&path) else {
        return;
    };
    let [w, h] = scene.camera.resolution;
    let mut rays = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let p = caustica::geometry::vec2(x as f32 + 0.5, y as f32 + 0.5);
            if let Some((ray, _)) = scene.camera.generate_ray_weighted(p, [0.5, 0.5]) {
                rays.push(ray);
            }
        }
    }
    let light = vec3(150.0, 120.0, 20.0);
    let t = Instant::now();
    let mut shadow = Vec::with_capacity(rays.len());
    for ray in &rays {
        if let Some(hit) = scene.geometry.intersect(ray) {
            let p = ray.at(hit.t);
            let n = (light - p).normalize();
            let o = p + n * 1e-2;
            // A point on the near side of the light sphere (radius 3).
            let target = light - n * 3.0;
            shadow.push(Ray::new(o, target - o, 1.0 - 1e-3));
        }
    }
    let closest = t.elapsed();
    let t = Instant::now();
    let mut n_si = 0usize;
    for ray in &rays {
        if scene.intersect(ray).is_some() {
            n_si += 1;
        }
    }
    let with_si = t.elapsed();
    let t = Instant::now();
    let mut occl = 0usize;
    for ray in &shadow {
        if scene.geometry.occluded(ray) {
            occl += 1;
        }
    }
    let any = t.elapsed();
    println!("killeroo-simple scene: {} camera rays", rays.len());
    println!(
        "  camera rays:  {:8.2} Mrays/s closest hit, {:.2} Mrays/s with the surface interaction ({:.0}% hit)",
        rays.len() as f64 / closest.as_secs_f64() / 1e6,
        rays.len() as f64 / with_si.as_secs_f64() / 1e6,
        100.0 * n_si as f64 / rays.len() as f64
    );
    println!(
        "  shadow rays:  {:8.2} Mrays/s ({:.0}% occluded)",
        shadow.len() as f64 / any.as_secs_f64() / 1e6,
        100.0 * occl as f64 / shadow.len().max(1) as f64
    );
}

/// Incoherent rays through a mesh's box (origins uniform in the box, directions uniform) and
/// shadow rays from the same origins to points on its bounding sphere.
fn incoherent_rays(b: caustica::geometry::Bounds3, n: usize) -> (Vec<Ray>, Vec<Ray>) {
    let (c, r) = b.bounding_sphere();
    let mut rng = Rng::new(42);
    let rays: Vec<Ray> = (0..n)
        .map(|_| {
            let o = b.min
                + b.diagonal()
                    .mul_elem(Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()));
            Ray::new(o, uniform_sample_sphere(rng.uniform2()), f32::INFINITY)
        })
        .collect();
    let shadow = rays
        .iter()
        .map(|ray| {
            let target = c + uniform_sample_sphere(rng.uniform2()) * r;
            Ray::new(ray.o, target - ray.o, 1.0 - 1e-4)
        })
        .collect();
    (rays, shadow)
}

/// Rays per second (millions) of `f` over `rays` on this thread, and how many returned true.
fn rate(rays: &[Ray], mut f: impl FnMut(&Ray) -> bool) -> (f64, usize) {
    let t = Instant::now();
    let n = rays.iter().filter(|r| f(r)).count();
    (rays.len() as f64 / t.elapsed().as_secs_f64() / 1e6, n)
}

/// Builds the mesh's geometry with traversal nodes of `width`; returns it and the build time.
fn build(mesh: &TriangleMesh, width: Width) -> (Geometry, std::time::Duration) {
    let mut geo = Geometry::default();
    geo.node_width = Some(width);
    geo.meshes.push(mesh.clone());
    let prims: Vec<PrimInfo> = (0..mesh.len() as u32)
        .map(|tri| PrimInfo {
            shape: ShapeRef::Triangle { mesh: 0, tri },
            material: 0,
            area_light: NONE,
            alpha: NONE,
            medium: 0,
        })
        .collect();
    let t = Instant::now();
    geo.finish(prims);
    (geo, t.elapsed())
}

/// The median of `v` (not empty).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The rounds of every case (CAUSTICA_BENCH_ROUNDS, default 5): each round measures every
/// width and Embree once, one after the other, so that a burst of load from elsewhere on
/// the host falls on one round of all of them, not on one of them.
fn rounds() -> usize {
    std::env::var("CAUSTICA_BENCH_ROUNDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(5)
        .max(1)
}

fn bench_mesh(name: &str, mesh: TriangleMesh, n_rays: usize) {
    let n_tris = mesh.len();
    // Every width this processor traverses, the widest (the renderer's choice) last.
    // CAUSTICA_BENCH_WIDTH=4 or 8 measures only that width.
    let widths: &[Width] = match (
        std::env::var("CAUSTICA_BENCH_WIDTH").as_deref(),
        Width::best(),
    ) {
        (Ok("4"), _) | (_, Width::Four) => &[Width::Four],
        (Ok("8"), _) => &[Width::Eight],
        _ => &[Width::Four, Width::Eight],
    };
    let geos: Vec<(Geometry, std::time::Duration)> =
        widths.iter().map(|&w| build(&mesh, w)).collect();
    println!(
        "{name}: {n_tris} triangles, {} BVH nodes",
        geos[0].0.stats().nodes
    );
    // The same rays for every width (and Embree): the box is that of the triangles.
    let (rays, shadow) = incoherent_rays(geos[0].0.bounds(), n_rays);
    #[cfg(feature = "embree")]
    let (embree, ebuild) = {
        let (ep, ei): (Vec<[f32; 3]>, Vec<u32>) = (
            mesh.p.iter().map(|v| [v.x, v.y, v.z]).collect(),
            mesh.indices.clone(),
        );
        let t = Instant::now();
        let e = embree::Scene::new(&ep, &ei, rayon::current_num_threads());
        (e, t.elapsed())
    };
    // Per round: (closest, shadow) rates of every width, then Embree's.
    let mut ours = vec![Vec::new(); widths.len()];
    let mut counts = vec![(0, 0); widths.len()];
    #[cfg(feature = "embree")]
    let mut theirs = Vec::new();
    #[cfg(feature = "embree")]
    let mut embree_counts = (0, 0);
    for _ in 0..rounds() {
        // One thread: the figure of merit of the intersection code itself.
        for (k, (geo, _)) in geos.iter().enumerate() {
            let (closest, hits) = rate(&rays, |r| geo.intersect(r).is_some());
            let (any, occl) = rate(&shadow, |r| geo.occluded(r));
            ours[k].push((closest, any));
            counts[k] = (hits, occl);
        }
        #[cfg(feature = "embree")]
        {
            let (closest, hits) = rate(&rays, |r| embree.intersect(r).is_some());
            let (any, occl) = rate(&shadow, |r| embree.occluded(r));
            theirs.push((closest, any));
            embree_counts = (hits, occl);
        }
    }
    let medians = |v: &[(f64, f64)]| {
        (
            median(v.iter().map(|x| x.0).collect()),
            median(v.iter().map(|x| x.1).collect()),
        )
    };
    for (k, &width) in widths.iter().enumerate() {
        let (closest, any) = medians(&ours[k]);
        let (hits, occl) = counts[k];
        let lanes = if width == Width::Eight { 8 } else { 4 };
        println!(
            "  caustica {lanes}-wide build {:8.1} ms ({} threads); closest hit {closest:6.2} Mrays/s, shadow {any:6.2} Mrays/s (1 thread, median of {} rounds; {:.0}% hit, {:.0}% occluded)",
            geos[k].1.as_secs_f64() * 1e3,
            rayon::current_num_threads(),
            ours[k].len(),
            100.0 * hits as f64 / n_rays as f64,
            100.0 * occl as f64 / n_rays as f64
        );
    }
    if Width::best() == Width::Eight {
        println!("  (the renderer traverses 8-wide nodes here)");
    }
    #[cfg(feature = "embree")]
    {
        let (eclosest, eany) = medians(&theirs);
        let (ehits, eoccl) = embree_counts;
        let (hits, occl) = counts[widths.len() - 1];
        println!(
            "  embree   build {:8.1} ms; closest hit {eclosest:6.2} Mrays/s, shadow {eany:6.2} Mrays/s ({ehits} / {hits} hits, {eoccl} / {occl} occluded)",
            ebuild.as_secs_f64() * 1e3
        );
        // The ratio of each round (the two measured seconds apart), then their median and
        // range: the renderer's width against Embree.
        let last = &ours[widths.len() - 1];
        let ratio = |f: fn(&(f64, f64)) -> f64| -> Vec<f64> {
            last.iter().zip(&theirs).map(|(a, b)| f(a) / f(b)).collect()
        };
        let (rc, rs) = (ratio(|x| x.0), ratio(|x| x.1));
        let range = |v: &[f64]| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(0.0, f64::max);
            format!("{lo:.2}-{hi:.2}")
        };
        println!(
            "  caustica / embree: closest hit {:.2} (rounds {}), shadow {:.2} (rounds {}) (rays per second, median of the rounds' ratios)",
            median(rc.clone()),
            range(&rc),
            median(rs.clone()),
            range(&rs)
        );
    }
}

fn main() {
    // CAUSTICA_BENCH_ONLY=coffee (a substring of the case names) runs only matching cases.
    let only = std::env::var("CAUSTICA_BENCH_ONLY").unwrap_or_default();
    let wanted = |name: &str| name.contains(only.as_str());
    if wanted("killeroo-simple scene") {
        scene_rays();
    }
    let n_rays: usize = std::env::var("CAUSTICA_BENCH_RAYS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_000_000);
    #[cfg(not(feature = "embree"))]
    println!("(built without the `embree` feature: no Embree comparison)");
    for (name, rel) in [
        (
            "killeroo-simple (all triangles)",
            "../shared/corpus/killeroo-simple/killeroo-simple.pbrt",
        ),
        (
            "coffee (all triangles)",
            "../shared/corpus/coffee/scene.pbrt",
        ),
    ] {
        if !wanted(name) {
            continue;
        }
        match scene_mesh(rel) {
            Some(m) => bench_mesh(name, m, n_rays),
            None => println!("({rel} not found: {name} skipped)"),
        }
    }
    // 2 * 708 * 708 = 1,002,528 triangles.
    if wanted("bumpy sphere") {
        bench_mesh("bumpy sphere", bumpy_sphere(708, 708), n_rays);
    }
}
