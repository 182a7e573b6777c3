//! Cameras through the scene language: the realistic camera focuses where it is told and
//! renders; the environment camera covers the sphere.

use caustica::geometry::vec2;
use caustica::scene::load_str;
use std::path::PathBuf;

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("caustica-cam-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const LENS: &str = "\
# An equiconvex singlet behind a 10 mm aperture stop (radius, thickness, eta, diameter in mm)
  0.0     2.0        0     10.0
  50.0    3.0        1.5   12.0
 -50.0    48.0       1     12.0
";

#[test]
fn realistic_camera_focuses_at_its_focus_distance_and_renders() {
    let dir = temp_dir("realistic");
    std::fs::write(dir.join("singlet.dat"), LENS).unwrap();
    let scene_text = r#"
LookAt 0 0 0  0 0 1  0 1 0
Camera "realistic" "string lensfile" "singlet.dat" "float aperturediameter" [ 8 ]
    "float focusdistance" [ 2 ]
Film "image" "integer xresolution" [ 48 ] "integer yresolution" [ 32 ] "float diagonal" [ 20 ]
Integrator "path" "integer maxdepth" [ 2 ]
Sampler "random" "integer pixelsamples" [ 8 ]
WorldBegin
LightSource "distant" "point from" [ 0 0 0 ] "point to" [ 0 0 1 ] "rgb L" [ 3 3 3 ]
Texture "checks" "spectrum" "checkerboard" "float uscale" [ 8 ] "float vscale" [ 8 ]
Material "matte" "texture Kd" "checks"
Shape "trianglemesh" "integer indices" [ 0 1 2 0 2 3 ]
  "point P" [ -2 -2 2  2 -2 2  2 2 2  -2 2 2 ] "float uv" [ 0 0 1 0 1 1 0 1 ]
WorldEnd
"#;
    let s = load_str(scene_text, "scene.pbrt", &dir).unwrap();
    let cam = &s.camera;
    assert!(cam.lens_system.is_some());
    // Rays from one film point through different parts of the lens meet on the focus plane
    // (z = 2 in world space; the film-to-focus distance is measured from the film, a few cm
    // behind the camera origin, so allow that much).
    for film in [[24.0f32, 16.0], [30.0, 10.0]] {
        let mut hits = Vec::new();
        for k in 0..64 {
            let u = [(k % 8) as f32 / 8.0 + 0.06, (k / 8) as f32 / 8.0 + 0.06];
            if let Some((ray, w)) = cam.generate_ray_weighted(vec2(film[0], film[1]), u) {
                assert!(w > 0.0 && w.is_finite());
                let t = (2.0 - ray.o.z) / ray.d.z;
                hits.push(ray.at(t));
            }
        }
        assert!(
            hits.len() > 20,
            "too few rays pass the lens: {}",
            hits.len()
        );
        let mean = hits
            .iter()
            .fold(caustica::geometry::Vec3::ZERO, |a, p| a + *p)
            / hits.len() as f32;
        let spread = hits
            .iter()
            .map(|p| (*p - mean).length())
            .fold(0.0f32, f32::max);
        // The aperture is 8 mm wide; in focus the bundle is far narrower than that.
        assert!(spread < 0.004, "rays spread {spread} m on the focus plane");
    }
    // And it renders: finite, lit, with the checkerboard's contrast.
    let settings = match &s.integrator {
        caustica::integrators::IntegratorSettings::Path(p) => p.clone(),
        _ => panic!("path expected"),
    };
    let sampler = caustica::integrators::make_sampler(&s, 8, 0);
    let filter = caustica::filters::FilterSampler::new(s.filter.clone());
    let rep = caustica::integrators::path::render(
        &s,
        &settings,
        &sampler,
        &filter,
        &Default::default(),
        None,
    )
    .unwrap();
    assert!(rep.image.iter().all(|p| p.is_finite()));
    let lum: Vec<f32> = rep.image.iter().map(|p| p.luminance()).collect();
    let (lo, hi) = lum
        .iter()
        .fold((f32::MAX, 0.0f32), |(a, b), v| (a.min(*v), b.max(*v)));
    assert!(
        hi > 0.05 && hi > 3.0 * lo,
        "no checkerboard contrast: {lo}..{hi}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn environment_camera_sees_all_directions() {
    let s = load_str(
        r#"
Camera "environment"
Film "image" "integer xresolution" [ 64 ] "integer yresolution" [ 32 ]
WorldBegin
LightSource "point"
WorldEnd
"#,
        "env.pbrt",
        std::path::Path::new("."),
    )
    .unwrap();
    let cam = &s.camera;
    // Top row looks up (+y), bottom row down, the middle row around the horizon.
    let up = cam.generate_ray_main(vec2(10.0, 0.01), [0.5, 0.5]).d;
    let down = cam.generate_ray_main(vec2(10.0, 31.99), [0.5, 0.5]).d;
    assert!(up.y > 0.99 && down.y < -0.99, "{up:?} {down:?}");
    let mut sum = caustica::geometry::Vec3::ZERO;
    for x in 0..64 {
        let d = cam
            .generate_ray_main(vec2(x as f32 + 0.5, 16.0), [0.5, 0.5])
            .d;
        assert!(d.y.abs() < 1e-4);
        sum += d;
    }
    // A full turn around the horizon averages to nothing.
    assert!(sum.length() / 64.0 < 1e-3);
}
