//! `caustica info SCENE...`: what a scene holds, without rendering it.

use super::args::InfoArgs;
use super::render::load;
use super::{EXIT_ERROR, EXIT_OK};
use crate::integrators::IntegratorSettings;
use crate::lights::sampler::Groups;
use crate::lights::{AreaShape, Light};
use crate::materials::MaterialKind;
use crate::scene::Scene;
use crate::shapes::{QuadricKind, NONE};
use crate::spectrum::Rgb;
use crate::textures::Texture;
use std::collections::BTreeMap;
use std::fmt::Write;

/// At most this many lights and materials are listed one by one.
const LIST: usize = 16;

/// Runs the subcommand; returns the exit status.
pub fn run(args: &InfoArgs) -> i32 {
    let scene = match load(&args.scenes) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return EXIT_ERROR;
        }
    };
    let name = if args.scenes.is_empty() {
        "cornell-box.pbrt (built in)".to_string()
    } else {
        let names: Vec<String> = args
            .scenes
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        names.join(" + ")
    };
    print!("{}", describe(&scene, &name));
    EXIT_OK
}

/// The whole description.
pub fn describe(scene: &Scene, name: &str) -> String {
    let mut out = format!("scene: {name}\n");
    out += &camera(scene);
    out += &integrator(scene);
    out += &shapes(scene);
    out += &lights(scene);
    out += &materials(scene);
    out += &textures(scene);
    out += &warnings(scene);
    out
}

/// Bytes as B, KiB or MiB.
fn bytes(n: usize) -> String {
    let n = n as f64;
    if n < 1024.0 {
        format!("{n} B")
    } else if n < 1024.0 * 1024.0 {
        format!("{:.1} KiB", n / 1024.0)
    } else {
        format!("{:.1} MiB", n / (1024.0 * 1024.0))
    }
}

fn rgb(c: Rgb) -> String {
    format!("[{:.4} {:.4} {:.4}]", c.r, c.g, c.b)
}

/// "3 sphere, 1 disk" from counts by name.
fn counts(map: &BTreeMap<&str, usize>) -> String {
    let parts: Vec<String> = map.iter().map(|(k, n)| format!("{n} {k}")).collect();
    parts.join(", ")
}

fn camera(scene: &Scene) -> String {
    let c = &scene.camera;
    let f = &scene.film;
    let b = f.pixel_bounds();
    let p = c.camera_to_world.point(crate::geometry::Vec3::ZERO);
    let mut s = format!(
        "camera: {} at ({:.3}, {:.3}, {:.3}), lens radius {}, focal distance {}, shutter {}..{}{}\n",
        format!("{:?}", c.projection).to_lowercase(),
        p.x,
        p.y,
        p.z,
        c.lens_radius,
        c.focal_distance,
        c.shutter[0],
        c.shutter[1],
        if c.motion.is_some() { ", moving" } else { "" }
    );
    let _ = writeln!(
        s,
        "film: {}x{} pixels, crop window [{} {} {} {}] = {}x{} pixels rendered, scale {}, output {}",
        f.resolution[0],
        f.resolution[1],
        f.crop[0],
        f.crop[1],
        f.crop[2],
        f.crop[3],
        b.width(),
        b.height(),
        f.scale,
        f.filename.display()
    );
    let _ = writeln!(
        s,
        "sampler (path tracer): {}, {} samples per pixel; filter: {:?}",
        scene.sampler.name, scene.sampler.pixel_samples, scene.filter
    );
    s
}

fn integrator(scene: &Scene) -> String {
    match &scene.integrator {
        IntegratorSettings::Sppm(s) => {
            let photons = if s.photons_per_iteration > 0 {
                s.photons_per_iteration.to_string()
            } else {
                format!("{} (one per pixel)", scene.film.pixel_bounds().area())
            };
            let writes = match s.write_frequency {
                0 => "at the end".to_string(),
                n => format!("every {n} iterations"),
            };
            format!(
                "integrator: sppm, {} iterations, max depth {}, {photons} photons per iteration, initial radius {}, image written {writes}, adaptive lights {}, direct light selection {:?}\n",
                s.iterations,
                s.max_depth,
                s.radius,
                if s.adaptive_lights { "on" } else { "off" },
                s.light_strategy
            )
        }
        IntegratorSettings::Path(p) => format!(
            "integrator: path, max depth {}, Russian roulette threshold {}, light selection {:?}, direct lighting {:?}\n",
            p.max_depth, p.rr_threshold, p.light_strategy, p.direct
        ),
    }
}

fn quadric_name(k: &QuadricKind) -> &'static str {
    #[allow(unreachable_patterns)]
    match k {
        QuadricKind::Sphere { .. } => "sphere",
        QuadricKind::Disk { .. } => "disk",
        QuadricKind::Cone(_) => "cone",
        QuadricKind::Paraboloid(_) => "paraboloid",
        QuadricKind::Hyperboloid(_) => "hyperboloid",
        QuadricKind::Cylinder { .. } => "cylinder",
        _ => "other quadric",
    }
}

fn shapes(scene: &Scene) -> String {
    let g = &scene.geometry;
    let st = g.stats();
    let vertices: usize = g.meshes.iter().map(|m| m.p.len()).sum();
    let mesh_bytes: usize = g
        .meshes
        .iter()
        .map(|m| {
            let v = m.p.len();
            12 * v
                + m.n.as_ref().map_or(0, |_| 12 * v)
                + m.s.as_ref().map_or(0, |_| 12 * v)
                + m.uv.as_ref().map_or(0, |_| 8 * v)
                + 4 * m.indices.len()
        })
        .sum();
    let mut quadrics = BTreeMap::new();
    for q in &g.quadrics {
        *quadrics.entry(quadric_name(&q.kind)).or_insert(0) += 1;
    }
    let mut s = format!(
        "shapes: {} triangle meshes with {} triangles and {vertices} vertices ({}); {} quadrics{}; {} curve segments\n",
        g.meshes.len(),
        st.triangles,
        bytes(mesh_bytes),
        g.quadrics.len(),
        if quadrics.is_empty() { String::new() } else { format!(" ({})", counts(&quadrics)) },
        g.curves.len()
    );
    let _ = writeln!(
        s,
        "  {} object instances of {} objects; {} top-level primitives, {} BVH nodes",
        g.instances.len(),
        g.object_sets.len(),
        st.primitives,
        st.nodes
    );
    s
}

fn light_name(l: &Light) -> String {
    #[allow(unreachable_patterns)]
    match l {
        Light::Point { .. } => "point".into(),
        Light::Spot { .. } => "spot".into(),
        Light::Distant { .. } => "distant".into(),
        Light::Area { shape, area, .. } => match shape {
            AreaShape::Triangle { .. } => format!("area (triangle, area {area:.4})"),
            AreaShape::Quadric(_) => format!("area (quadric, area {area:.4})"),
        },
        Light::PointMap { map, .. } => match map {
            Some(m) => format!("goniometric/projection ({}x{} map)", m.width, m.height),
            None => "goniometric/projection".into(),
        },
        Light::Infinite { map, .. } => format!("infinite ({}x{} map)", map.width, map.height),
        _ => "other".into(),
    }
}

fn kind_of(name: &str) -> &str {
    name.split(' ').next().unwrap_or(name)
}

fn lights(scene: &Scene) -> String {
    let powers: Vec<Rgb> = scene.lights.iter().map(|l| l.power()).collect();
    let total = powers.iter().fold(Rgb::BLACK, |a, &p| a + p);
    let names: Vec<String> = scene.lights.iter().map(light_name).collect();
    let mut by_kind = BTreeMap::new();
    for n in &names {
        *by_kind.entry(kind_of(n)).or_insert(0) += 1;
    }
    let mut s = format!(
        "lights: {} ({}), total power {}\n",
        scene.lights.len(),
        counts(&by_kind),
        rgb(total)
    );
    if let Some(g) = Groups::find(&scene.lights, &scene.geometry) {
        let _ = writeln!(
            s,
            "  direct lighting chooses among {} group{} (pieces of one flat emitter together)",
            g.len(),
            if g.len() == 1 { "" } else { "s" }
        );
    }
    let tl = total.luminance().max(1e-30);
    for (i, (n, p)) in names.iter().zip(&powers).enumerate().take(LIST) {
        let share = 100.0 * p.luminance() / tl;
        let _ = writeln!(s, "  light {i}: {n}, power {} ({share:.1}%)", rgb(*p));
    }
    if names.len() > LIST {
        let _ = writeln!(s, "  ... and {} more lights", names.len() - LIST);
    }
    s
}

fn material_name(k: &MaterialKind) -> &'static str {
    #[allow(unreachable_patterns)]
    match k {
        MaterialKind::Matte(_) => "matte",
        MaterialKind::Plastic(_) => "plastic",
        MaterialKind::Mirror(_) => "mirror",
        MaterialKind::Glass(_) => "glass",
        MaterialKind::Metal(_) => "metal",
        MaterialKind::Uber(_) => "uber",
        MaterialKind::Substrate(_) => "substrate",
        MaterialKind::Translucent(_) => "translucent",
        MaterialKind::Mix(_) => "mix",
        MaterialKind::Disney(_) => "disney",
        MaterialKind::Hair(_) => "hair",
        MaterialKind::Fourier(_) => "fourier",
        MaterialKind::Subsurface(_) => "subsurface",
        MaterialKind::KdSubsurface(_) => "kdsubsurface",
        MaterialKind::Interface => "interface",
        _ => "other",
    }
}

fn materials(scene: &Scene) -> String {
    let mut by_kind = BTreeMap::new();
    for m in &scene.materials {
        *by_kind.entry(material_name(&m.kind)).or_insert(0) += 1;
    }
    let mut s = format!(
        "materials: {} ({})\n",
        scene.materials.len(),
        counts(&by_kind)
    );
    for (i, m) in scene.materials.iter().enumerate().take(LIST) {
        let bump = if m.bump != NONE { ", bump mapped" } else { "" };
        let sss = if m.bssrdf_source(&scene.materials).is_some() {
            ", subsurface"
        } else {
            ""
        };
        let _ = writeln!(s, "  material {i}: {}{bump}{sss}", material_name(&m.kind));
    }
    if scene.materials.len() > LIST {
        let _ = writeln!(
            s,
            "  ... and {} more materials",
            scene.materials.len() - LIST
        );
    }
    s
}

fn texture_name<T>(t: &Texture<T>) -> &'static str {
    #[allow(unreachable_patterns)]
    match t {
        Texture::Constant(_) => "constant",
        Texture::Scale(..) => "scale",
        Texture::Mix { .. } => "mix",
        Texture::Image { .. } => "imagemap",
        Texture::Checkerboard2D { .. } | Texture::Checkerboard3D { .. } => "checkerboard",
        Texture::Dots { .. } => "dots",
        Texture::Fbm { .. } => "fbm",
        Texture::Wrinkled { .. } => "wrinkled",
        Texture::Windy { .. } => "windy",
        Texture::Marble { .. } => "marble",
        Texture::Bilerp { .. } => "bilerp",
        Texture::Uv { .. } => "uv",
        _ => "other",
    }
}

/// Bytes of a MIP pyramid of RGB f32 texels (each level half the last, at least 1x1).
fn pyramid_bytes(w: usize, h: usize, levels: usize) -> usize {
    (0..levels)
        .map(|l| (w >> l).max(1) * (h >> l).max(1) * 12)
        .sum()
}

/// Image pyramids of the textures, each once (textures of one file share theirs).
fn pyramids(scene: &Scene) -> Vec<(usize, usize, usize)> {
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    let maps = scene
        .textures
        .floats
        .iter()
        .filter_map(|t| match t {
            Texture::Image { map, .. } => Some(map.clone()),
            _ => None,
        })
        .chain(scene.textures.spectra.iter().filter_map(|t| match t {
            Texture::Image { map, .. } => Some(map.clone()),
            _ => None,
        }));
    for m in maps {
        if seen.insert(std::sync::Arc::as_ptr(&m) as usize) {
            out.push((m.width(), m.height(), m.levels()));
        }
    }
    out
}

fn textures(scene: &Scene) -> String {
    let t = &scene.textures;
    let mut by_kind = BTreeMap::new();
    for n in t.floats.iter().map(texture_name) {
        *by_kind.entry(n).or_insert(0) += 1;
    }
    for n in t.spectra.iter().map(texture_name) {
        *by_kind.entry(n).or_insert(0) += 1;
    }
    let maps = pyramids(scene);
    let map_bytes: usize = maps.iter().map(|&(w, h, l)| pyramid_bytes(w, h, l)).sum();
    let env_bytes: usize = scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Infinite { map, .. } => map.texels.len() * 12,
            Light::PointMap { map: Some(m), .. } => m.texels.len() * 12,
            _ => 0,
        })
        .sum();
    let mut s = format!(
        "textures: {} float, {} spectrum ({}); {} image pyramids ({}); light maps {}\n",
        t.floats.len(),
        t.spectra.len(),
        counts(&by_kind),
        maps.len(),
        bytes(map_bytes),
        bytes(env_bytes)
    );
    for (w, h, l) in maps.iter().take(LIST) {
        let _ = writeln!(
            s,
            "  image {w}x{h}, {l} levels, {}",
            bytes(pyramid_bytes(*w, *h, *l))
        );
    }
    s
}

fn warnings(scene: &Scene) -> String {
    if scene.warnings.is_empty() {
        return "warnings: none\n".into();
    }
    let mut s = format!("warnings: {}\n", scene.warnings.len());
    for w in &scene.warnings {
        let _ = writeln!(s, "{w}");
    }
    s
}
