//! BVH benchmark: build time and closest-hit / shadow ray throughput on a mesh of 100k+
//! triangles (a bumpy subdivided sphere, or the corpus's killeroo model when present).
//!
//! `cargo bench --bench bvh` (set CAUSTICA_BENCH_RAYS to change the ray count).

use caustica::accel::{Geometry, PrimInfo, ShapeRef};
use caustica::geometry::{vec3, Ray, Vec3};
use caustica::sampling::{uniform_sample_sphere, Rng};
use caustica::shapes::{TriangleMesh, NONE};
use std::time::Instant;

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

fn killeroo() -> Option<TriangleMesh> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/corpus/killeroo-simple/killeroo-simple.pbrt");
    let scene = caustica::scene::load_file(&path).ok()?;
    scene.geometry.meshes.into_iter().max_by_key(|m| m.len())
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

fn main() {
    scene_rays();
    let n_rays: usize = std::env::var("CAUSTICA_BENCH_RAYS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(2_000_000);
    let meshes = vec![("bumpy sphere", bumpy_sphere(400, 400))]
        .into_iter()
        .chain(killeroo().map(|m| ("killeroo (loop subdivided)", m)));
    for (name, mesh) in meshes {
        let n_tris = mesh.len();
        let mut geo = Geometry::default();
        geo.meshes.push(mesh);
        let prims: Vec<PrimInfo> = (0..n_tris as u32)
            .map(|tri| PrimInfo {
                shape: ShapeRef::Triangle { mesh: 0, tri },
                material: 0,
                area_light: NONE,
                alpha: NONE,
            })
            .collect();
        let t = Instant::now();
        geo.finish(prims);
        let build = t.elapsed();
        let b = geo.bounds();
        let (c, r) = b.bounding_sphere();
        // Incoherent rays: origins uniformly in the bounding box, directions uniform.
        let mut rng = Rng::new(42);
        let rays: Vec<Ray> = (0..n_rays)
            .map(|_| {
                let o = b.min
                    + b.diagonal()
                        .mul_elem(Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()));
                Ray::new(o, uniform_sample_sphere(rng.uniform2()), f32::INFINITY)
            })
            .collect();
        let shadow: Vec<Ray> = rays
            .iter()
            .map(|ray| {
                let target =
                    c + uniform_sample_sphere([ray.d.x.abs().fract(), ray.d.y.abs().fract()]) * r;
                Ray::new(ray.o, target - ray.o, 1.0 - 1e-4)
            })
            .collect();
        // One thread: the figure of merit of the intersection code itself.
        let t = Instant::now();
        let mut hits = 0usize;
        for ray in &rays {
            if geo.intersect(ray).is_some() {
                hits += 1;
            }
        }
        let closest = t.elapsed();
        let t = Instant::now();
        let mut occl = 0usize;
        for ray in &shadow {
            if geo.occluded(ray) {
                occl += 1;
            }
        }
        let any = t.elapsed();
        let stats = geo.stats();
        println!("{name}: {n_tris} triangles, {} BVH nodes", stats.nodes);
        println!("  build:        {:8.1} ms", build.as_secs_f64() * 1e3);
        println!(
            "  closest hit:  {:8.2} Mrays/s (1 thread, {:.0}% hit)",
            n_rays as f64 / closest.as_secs_f64() / 1e6,
            100.0 * hits as f64 / n_rays as f64
        );
        println!(
            "  shadow rays:  {:8.2} Mrays/s (1 thread, {:.0}% occluded)",
            n_rays as f64 / any.as_secs_f64() / 1e6,
            100.0 * occl as f64 / n_rays as f64
        );
    }
}
