//! Integration tests of the pbrt-v3 scene parser and builder: the tokenizer, every
//! directive and parameter type, located errors, warnings and error display, observed
//! through the public API (`caustica::scene::load_str` / `load_file` and the built `Scene`).
//!
//! Tests that need files write them into a fresh temporary directory that is removed when
//! the test ends.

#![allow(irrefutable_let_patterns)]

use caustica::camera::Projection;
use caustica::geometry::{vec2, vec3, Ray, Vec3};
use caustica::integrators::IntegratorSettings;
use caustica::lights::{AreaShape, Light};
use caustica::materials::MaterialKind;
use caustica::scene::{load_file, load_str, Scene, SceneError, Warning};
use caustica::shapes::SurfaceInteraction;
use caustica::spectrum::Rgb;
use caustica::textures::{FloatTexture, SpectrumTexture, TexCtx};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

// ---------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A fresh temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let n = COUNTER.fetch_add(1, Ordering::SeqCst);
        let p = std::env::temp_dir().join(format!(
            "caustica-parser-test-{}-{}-{}",
            std::process::id(),
            n,
            tag
        ));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        TempDir(p)
    }

    fn path(&self) -> &Path {
        &self.0
    }

    /// Write a file (creating parent directories) and return its path.
    fn write(&self, rel: &str, contents: impl AsRef<[u8]>) -> PathBuf {
        let p = self.0.join(rel);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).expect("create dirs");
        }
        std::fs::write(&p, contents).expect("write file");
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A directory that does not exist: text-only scenes resolve nothing against it.
fn no_dir() -> PathBuf {
    std::env::temp_dir().join("caustica-parser-test-no-such-directory")
}

fn try_load(text: &str) -> Result<Scene, SceneError> {
    load_str(text, "test.pbrt", &no_dir())
}

fn load(text: &str) -> Scene {
    match try_load(text) {
        Ok(s) => s,
        Err(e) => panic!("scene failed to load:\n{e}\n--- scene ---\n{text}"),
    }
}

fn load_err(text: &str) -> SceneError {
    match try_load(text) {
        Ok(_) => panic!("expected an error for the scene:\n{text}"),
        Err(e) => e,
    }
}

fn load_file_ok(path: &Path) -> Scene {
    match load_file(path) {
        Ok(s) => s,
        Err(e) => panic!("scene {} failed to load:\n{e}", path.display()),
    }
}

fn load_file_err(path: &Path) -> SceneError {
    match load_file(path) {
        Ok(_) => panic!("expected an error loading {}", path.display()),
        Err(e) => e,
    }
}

/// Wrap a world body.
fn world(body: &str) -> String {
    format!("WorldBegin\n{body}\nWorldEnd\n")
}

fn ray(o: [f32; 3], d: [f32; 3]) -> Ray {
    Ray::new(Vec3::from_array(o), Vec3::from_array(d), f32::INFINITY)
}

fn hit(scene: &Scene, o: [f32; 3], d: [f32; 3]) -> Option<SurfaceInteraction> {
    scene.intersect(&ray(o, d))
}

fn hit_t(scene: &Scene, o: [f32; 3], d: [f32; 3]) -> Option<f32> {
    hit(scene, o, d).map(|si| si.t)
}

/// Asserts a hit at `t` (within 1e-3 relative).
fn assert_hit_t(scene: &Scene, o: [f32; 3], d: [f32; 3], t: f32) {
    match hit_t(scene, o, d) {
        Some(got) => assert!(
            (got - t).abs() <= 1e-3 * t.abs().max(1.0),
            "ray {o:?} -> {d:?}: expected a hit at t = {t}, got t = {got}"
        ),
        None => panic!("ray {o:?} -> {d:?}: expected a hit at t = {t}, got none"),
    }
}

fn assert_miss(scene: &Scene, o: [f32; 3], d: [f32; 3]) {
    if let Some(t) = hit_t(scene, o, d) {
        panic!("ray {o:?} -> {d:?}: expected no hit, got one at t = {t}");
    }
}

fn close(a: f32, b: f32, eps: f32) -> bool {
    (a - b).abs() <= eps
}

fn close3(a: Vec3, b: [f32; 3], eps: f32) -> bool {
    close(a.x, b[0], eps) && close(a.y, b[1], eps) && close(a.z, b[2], eps)
}

fn assert_v3(a: Vec3, b: [f32; 3], eps: f32, what: &str) {
    assert!(close3(a, b, eps), "{what}: expected {b:?}, got {a:?}");
}

fn assert_rgb(c: Rgb, want: [f32; 3], eps: f32, what: &str) {
    assert!(
        close(c.r, want[0], eps) && close(c.g, want[1], eps) && close(c.b, want[2], eps),
        "{what}: expected {want:?}, got {c:?}"
    );
}

/// Line and column of an error's location.
fn line_col(e: &SceneError) -> (u32, u32) {
    let loc = e
        .loc
        .as_ref()
        .unwrap_or_else(|| panic!("error has no location: {e}"));
    (loc.line, loc.col)
}

fn assert_err_at(e: &SceneError, line: u32, col: u32, needles: &[&str]) {
    let (l, c) = line_col(e);
    assert_eq!(
        (l, c),
        (line, col),
        "error located at {l}:{c}, expected {line}:{col}: {e}"
    );
    for n in needles {
        assert!(
            e.message.contains(n),
            "error message {:?} does not contain {:?}",
            e.message,
            n
        );
    }
}

fn assert_err_line(e: &SceneError, line: u32, needles: &[&str]) {
    let (l, _) = line_col(e);
    assert_eq!(l, line, "error located on line {l}, expected {line}: {e}");
    for n in needles {
        assert!(
            e.message.contains(n),
            "error message {:?} does not contain {:?}",
            e.message,
            n
        );
    }
}

fn warnings_with<'a>(scene: &'a Scene, needle: &str) -> Vec<&'a Warning> {
    scene
        .warnings
        .iter()
        .filter(|w| w.message.contains(needle))
        .collect()
}

fn all_warnings(scene: &Scene) -> String {
    scene
        .warnings
        .iter()
        .map(|w| w.to_string())
        .collect::<Vec<_>>()
        .join("\n")
}

fn assert_no_warnings(scene: &Scene) {
    assert!(
        scene.warnings.is_empty(),
        "expected no warnings, got:\n{}",
        all_warnings(scene)
    );
}

/// The constant value of a spectrum texture.
fn const_rgb(scene: &Scene, id: u32) -> Rgb {
    match &scene.textures.spectra[id as usize] {
        SpectrumTexture::Constant(c) => *c,
        other => panic!("spectrum texture {id} is not a constant: {other:?}"),
    }
}

/// The constant value of a float texture.
fn const_float(scene: &Scene, id: u32) -> f32 {
    scene
        .textures
        .float_constant(id)
        .unwrap_or_else(|| panic!("float texture {id} is not a constant"))
}

/// The material kind of the surface hit by a ray from (x, y, -10) along +z.
fn material_at(scene: &Scene, x: f32, y: f32) -> &MaterialKind {
    let si = hit(scene, [x, y, -10.0], [0.0, 0.0, 1.0])
        .unwrap_or_else(|| panic!("no surface at x = {x}, y = {y}"));
    &scene.materials[si.material as usize].kind
}

/// The world-space direction of the camera ray through raster position (x, y).
fn camera_dir(scene: &Scene, x: f32, y: f32) -> Vec3 {
    scene.camera.generate_ray(vec2(x, y), [0.5, 0.5]).ray.d
}

fn camera_origin(scene: &Scene, x: f32, y: f32) -> Vec3 {
    scene.camera.generate_ray(vec2(x, y), [0.5, 0.5]).ray.o
}

fn point_lights(scene: &Scene) -> Vec<(Vec3, Rgb)> {
    scene
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Point { p, i } => Some((*p, *i)),
            _ => None,
        })
        .collect()
}

fn area_lights(scene: &Scene) -> Vec<(AreaShape, Rgb, bool, f32)> {
    scene
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Area {
                shape,
                l,
                two_sided,
                area,
            } => Some((*shape, *l, *two_sided, *area)),
            _ => None,
        })
        .collect()
}

/// The intensity of the single point light of a scene with the given light parameters.
fn point_light_i(params: &str) -> Rgb {
    let s = load(&world(&format!("LightSource \"point\" {params}")));
    let pl = point_lights(&s);
    assert_eq!(pl.len(), 1, "expected one point light");
    pl[0].1
}

/// The Kd of a matte material given by `params`.
fn matte_kd(scene_dir: Option<&Path>, params: &str) -> Result<Rgb, SceneError> {
    let text = world(&format!("Material \"matte\" {params}\nShape \"sphere\""));
    let s = match scene_dir {
        Some(d) => load_str(&text, "scene.pbrt", d)?,
        None => try_load(&text)?,
    };
    match material_at(&s, 0.0, 0.0) {
        MaterialKind::Matte(caustica::materials::Matte { kd, .. }) => Ok(const_rgb(&s, *kd)),
        other => panic!("expected matte, got {other:?}"),
    }
}

const UNIT_QUAD_Z0: &str =
    r##""point3 P" [-1 -1 0  1 -1 0  1 1 0  -1 1 0] "integer indices" [0 1 2 0 2 3]"##;

// ---------------------------------------------------------------------------------------
// 1. Tokenizer
// ---------------------------------------------------------------------------------------

#[test]
fn tokenizer_comments_whole_line_and_line_end() {
    let s = load(
        r##"# a whole-line comment before anything
WorldBegin # a comment after a directive
   # an indented whole-line comment: Shape "sphere" "float radius" 50
Translate 0 0 5 # Translate 100 0 0
Shape "sphere"#comment right after a token: "float radius" [7]
# Shape "sphere" "float radius" 100
WorldEnd
# trailing comment without a newline"##,
    );
    assert_eq!(
        s.geometry.quadrics.len(),
        1,
        "commented-out shapes were parsed"
    );
    // Radius 1 (not 7, 50 or 100) at z = 5 (not translated by 100 in x).
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_no_warnings(&s);
}

#[test]
fn tokenizer_hash_inside_string_is_not_a_comment() {
    let s = load(
        r##"Film "image" "string filename" "out#1.exr" "integer xresolution" 10 "integer yresolution" 10
WorldBegin
"##,
    );
    assert_eq!(s.film.filename, PathBuf::from("out#1.exr"));
    assert_eq!(s.film.resolution, [10, 10]);
}

#[test]
fn tokenizer_quoted_strings_with_spaces_brackets_and_escapes() {
    let s = load(
        r##"Film "image" "string filename" "my render [final] v2.exr"
WorldBegin
"##,
    );
    assert_eq!(s.film.filename, PathBuf::from("my render [final] v2.exr"));
    let s = load(
        r##"Film "image" "string filename" "a\"b.exr"
WorldBegin
"##,
    );
    assert_eq!(s.film.filename, PathBuf::from("a\"b.exr"));
}

#[test]
fn tokenizer_numbers_in_every_form() {
    let s = load(&world(
        r##"Shape "trianglemesh"
  "point3 P" [1 -1 +1   1.5 .5 -.5   5. 1e3 1E-3   -2.5e+2 0 -0]
  "integer indices" [0 +1 2  0 1 3]"##,
    ));
    assert_eq!(s.geometry.meshes.len(), 1);
    let p = &s.geometry.meshes[0].p;
    let want = [
        [1.0, -1.0, 1.0],
        [1.5, 0.5, -0.5],
        [5.0, 1000.0, 0.001],
        [-250.0, 0.0, 0.0],
    ];
    assert_eq!(p.len(), 4);
    for (got, want) in p.iter().zip(want) {
        assert_v3(*got, want, 1e-6, "mesh point");
    }
    assert_eq!(s.geometry.meshes[0].indices, vec![0, 1, 2, 0, 1, 3]);
}

#[test]
fn tokenizer_numbers_as_directive_arguments() {
    // +1e1 = 10, -.5, 5. = 5: the sphere's centre is (10, -0.5, 5).
    let s = load(&world("Translate +1e1 -.5 5.\nShape \"sphere\""));
    assert_hit_t(&s, [10.0, -0.5, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_miss(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]);
}

#[test]
fn tokenizer_directive_arguments_with_and_without_brackets() {
    for body in [
        "Translate 0 0 5\nShape \"sphere\"",
        "Translate [0 0 5]\nShape \"sphere\"",
        "Translate [ 0\n 0\n 5 ]\nShape \"sphere\"",
    ] {
        let s = load(&world(body));
        assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    }
    for cam in [
        "LookAt 0 0 0  1 0 0  0 0 1",
        "LookAt [0 0 0 1 0 0 0 0 1]",
        "LookAt\n  0 0 0 # eye\n  1 0 0 # target\n  0 0 1 # up",
    ] {
        let s = load(&format!("{cam}\nCamera \"perspective\"\nWorldBegin\n"));
        assert_v3(camera_dir(&s, 640.0, 360.0), [1.0, 0.0, 0.0], 1e-5, cam);
    }
}

#[test]
fn tokenizer_single_values_with_and_without_brackets() {
    let a = load(
        r##"Film "image" "integer xresolution" 100 "integer yresolution" 50 "string filename" "a.exr"
Camera "perspective" "float fov" 45
WorldBegin"##,
    );
    let b = load(
        r##"Film "image" "integer xresolution" [100] "integer yresolution" [50] "string filename" ["a.exr"]
Camera "perspective" "float fov" [45]
WorldBegin"##,
    );
    for s in [&a, &b] {
        assert_eq!(s.film.resolution, [100, 50]);
        assert_eq!(s.film.filename, PathBuf::from("a.exr"));
        // The fov spans the shorter (vertical) axis: the top edge ray is at 22.5 degrees.
        let d = camera_dir(s, 50.0, 0.0);
        assert!(
            close(d.y / d.z, (22.5f32).to_radians().tan(), 1e-4),
            "top edge direction {d:?}"
        );
    }
    for (x, y) in [(0.0, 0.0), (100.0, 50.0), (30.0, 20.0)] {
        assert_v3(
            camera_dir(&a, x, y),
            camera_dir(&b, x, y).to_array(),
            1e-6,
            "bracketed and bare fov give the same rays",
        );
    }
}

#[test]
fn tokenizer_parameters_span_lines() {
    let s = load(&world(
        r##"Shape
  "trianglemesh"
  "point3 P" [ 0 0 5
               1 0 5
               0 1 5 ]
  "integer indices"
  [
    0 1 2
  ]
  "point2 uv"
  [ 0 0
    1 0
    0 1 ]"##,
    ));
    assert_eq!(s.geometry.meshes.len(), 1);
    assert_eq!(s.geometry.meshes[0].len(), 1);
    assert!(s.geometry.meshes[0].uv.is_some());
    assert_hit_t(&s, [0.25, 0.25, -10.0], [0.0, 0.0, 1.0], 15.0);
    assert_no_warnings(&s);
}

#[test]
fn tokenizer_crlf_and_tabs() {
    let text = "WorldBegin\r\n\tTranslate\t0 0 5\r\n\tShape \"sphere\"\r\nWorldEnd\r\n";
    let s = load(text);
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    // Lines are still counted correctly with CRLF endings.
    let e = load_err("WorldBegin\r\n\r\nBogus\r\n");
    assert_err_at(&e, 3, 1, &["Bogus"]);
}

// ---------------------------------------------------------------------------------------
// 2. Directives
// ---------------------------------------------------------------------------------------

#[test]
fn directive_identity_resets_the_transform() {
    let s = load(&world("Translate 0 0 5\nIdentity\nShape \"sphere\""));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 9.0);
}

#[test]
fn directive_translate() {
    let s = load(&world("Translate 0 0 5\nShape \"sphere\""));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    let s = load(&world("Translate 3 0 0\nTranslate 0 2 0\nShape \"sphere\""));
    assert_hit_t(&s, [-10.0, 2.0, 0.0], [1.0, 0.0, 0.0], 12.0);
    assert_miss(&s, [-10.0, 0.0, 0.0], [1.0, 0.0, 0.0]);
    let b = s.geometry.bounds();
    assert_v3(b.centroid(), [3.0, 2.0, 0.0], 1e-3, "bounds centre");
}

#[test]
fn directive_scale() {
    let s = load(&world("Scale 2 2 2\nShape \"sphere\""));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 8.0);
    let s = load(&world("Scale 1 1 3\nShape \"sphere\""));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 7.0);
    assert_hit_t(&s, [-10.0, 0.0, 0.0], [1.0, 0.0, 0.0], 9.0);
    // Transforms compose: Translate then Scale scales the shape about its own origin.
    let s = load(&world("Translate 0 0 5\nScale 2 2 2\nShape \"sphere\""));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 13.0);
    // ... and Scale then Translate scales the translation too.
    let s = load(&world("Scale 2 2 2\nTranslate 0 0 5\nShape \"sphere\""));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 18.0);
}

#[test]
fn directive_rotate() {
    // Rotating +z by 90 degrees about +y gives +x.
    let s = load(&world("Rotate 90 0 1 0\nTranslate 0 0 5\nShape \"sphere\""));
    assert_hit_t(&s, [-10.0, 0.0, 0.0], [1.0, 0.0, 0.0], 14.0);
    assert_miss(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]);
    // Rotating +x by 90 degrees about +z gives +y (the axis need not be unit length).
    let s = load(&world("Rotate 90 0 0 7\nTranslate 5 0 0\nShape \"sphere\""));
    assert_hit_t(&s, [0.0, -10.0, 0.0], [0.0, 1.0, 0.0], 14.0);
    assert_miss(&s, [-10.0, 0.0, 0.0], [1.0, 0.0, 0.0]);
}

#[test]
fn directive_lookat_sets_the_camera() {
    let s = load(
        "Film \"image\" \"integer xresolution\" 100 \"integer yresolution\" 100\n\
         LookAt 1 2 3  1 2 10  0 1 0\nCamera \"perspective\"\nWorldBegin\n",
    );
    assert_v3(camera_origin(&s, 50.0, 50.0), [1.0, 2.0, 3.0], 1e-5, "eye");
    assert_v3(camera_dir(&s, 50.0, 50.0), [0.0, 0.0, 1.0], 1e-5, "centre");
    // pbrt's camera: raster x grows to the right (world +x here), raster y downwards.
    let right = camera_dir(&s, 100.0, 50.0);
    assert!(right.x > 0.5 && close(right.y, 0.0, 1e-5), "{right:?}");
    let top = camera_dir(&s, 50.0, 0.0);
    assert!(top.y > 0.5 && close(top.x, 0.0, 1e-5), "{top:?}");

    // Looking along +x with +z up: right is +y, top is +z.
    let s = load(
        "Film \"image\" \"integer xresolution\" 100 \"integer yresolution\" 100\n\
         LookAt 0 0 0  5 0 0  0 0 1\nCamera \"perspective\"\nWorldBegin\n",
    );
    assert_v3(camera_dir(&s, 50.0, 50.0), [1.0, 0.0, 0.0], 1e-5, "centre");
    let right = camera_dir(&s, 100.0, 50.0);
    assert!(right.y > 0.5 && close(right.z, 0.0, 1e-5), "{right:?}");
    let top = camera_dir(&s, 50.0, 0.0);
    assert!(top.z > 0.5 && close(top.y, 0.0, 1e-5), "{top:?}");

    // A degenerate LookAt is a located error.
    let e = load_err("LookAt 0 0 0  0 0 0  0 1 0\nCamera \"perspective\"\nWorldBegin\n");
    assert_err_at(&e, 1, 1, &["LookAt"]);
}

#[test]
fn directive_coordinate_system_and_coordsys_transform() {
    let s = load(&world(
        r##"Translate 0 0 5
CoordinateSystem "five"
Identity
AttributeBegin
  CoordSysTransform "five"
  Shape "sphere"
AttributeEnd
Translate 40 0 0
Shape "sphere""##,
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_hit_t(&s, [40.0, 0.0, -10.0], [0.0, 0.0, 1.0], 9.0);

    // The camera's coordinate system is predefined ("camera"), and so is "world".
    let s = load(
        r##"LookAt 0 0 -10  0 0 0  0 1 0
Camera "perspective"
WorldBegin
AttributeBegin
  CoordSysTransform "camera"
  Shape "sphere"
AttributeEnd
Translate 30 0 0
CoordSysTransform "world"
Translate 0 30 0
Shape "sphere"
"##,
    );
    assert_hit_t(&s, [0.0, 0.0, -20.0], [0.0, 0.0, 1.0], 9.0);
    assert_hit_t(&s, [0.0, 30.0, -20.0], [0.0, 0.0, 1.0], 19.0);
    assert_miss(&s, [30.0, 30.0, -20.0], [0.0, 0.0, 1.0]);

    // An undefined name is a located warning and leaves the transform alone.
    let s = load(&world(
        "Translate 0 0 5\nCoordSysTransform \"nowhere\"\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    let w = warnings_with(&s, "nowhere");
    assert_eq!(w.len(), 1, "warnings: {}", all_warnings(&s));
    assert_eq!(w[0].loc.as_ref().map(|l| l.line), Some(3));
}

#[test]
fn directive_coordsys_transform_respects_active_transform() {
    // pbrt-v3 applies CoordSysTransform only to the active transforms. With EndTime active,
    // the start transform (which shapes use) must stay the identity.
    let s = load(&world(
        r##"Translate 0 0 5
CoordinateSystem "five"
Identity
ActiveTransform EndTime
CoordSysTransform "five"
ActiveTransform All
Shape "sphere""##,
    ));
    // Rays at time 0 see the start transform; the shape moves (motion blur).
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 9.0);
    assert!(s.has_motion);
    assert_no_warnings(&s);
}

#[test]
fn directive_transform_replaces_the_ctm() {
    let s = load(&world(
        "Translate 100 0 0\nTransform [1 0 0 0  0 1 0 0  0 0 1 0  0 0 5 1]\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_miss(&s, [100.0, 0.0, -10.0], [0.0, 0.0, 1.0]);
    // Without brackets too.
    let s = load(&world(
        "Transform 2 0 0 0  0 2 0 0  0 0 2 0  0 0 0 1\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 8.0);
    let e = load_err(&world("Transform [0 0 0 0  0 0 0 0  0 0 0 0  0 0 0 1]"));
    assert_err_at(&e, 2, 1, &["singular"]);
}

#[test]
fn directive_concat_transform_composes() {
    let s = load(&world(
        "Translate 0 0 5\nConcatTransform [2 0 0 0  0 2 0 0  0 0 2 0  0 0 0 1]\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 13.0);
    let s = load(&world(
        "Translate 0 0 5\nConcatTransform [1 0 0 0  0 1 0 0  0 0 1 0  3 0 0 1]\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [3.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
}

#[test]
fn directive_transform_begin_end() {
    let s = load(&world(
        r##"Translate 0 0 5
TransformBegin
  Translate 0 0 100
  Material "mirror"
TransformEnd
Shape "sphere""##,
    ));
    // The transform is restored ...
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    // ... but TransformBegin/End does not save the material (pbrt-v3).
    assert!(
        matches!(
            material_at(&s, 0.0, 0.0),
            MaterialKind::Mirror(caustica::materials::Mirror { .. })
        ),
        "material: {:?}",
        material_at(&s, 0.0, 0.0)
    );
    let e = load_err(&world("Shape \"sphere\"\n  TransformEnd"));
    assert_err_at(&e, 3, 3, &["TransformEnd"]);
    let e = load_err(&world("AttributeBegin\nTransformEnd"));
    assert_err_at(&e, 3, 1, &["TransformEnd"]);
}

#[test]
fn directive_active_transform_start_end_all() {
    // Only the start transform moves: rays at time 0 see it, and the shapes move.
    let s = load(&world(
        "ActiveTransform StartTime\nTranslate 0 0 5\nActiveTransform All\nShape \"sphere\"\nShape \"disk\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert!(s.has_motion);
    assert_no_warnings(&s);

    // Only the end transform moves: the start transform stays the identity.
    let s = load(&world(
        "ActiveTransform EndTime\nTranslate 0 0 5\nActiveTransform All\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 9.0);
    assert!(s.has_motion);
    // At time 1 the sphere has moved to z = 5.
    let r = caustica::geometry::Ray::new(
        caustica::geometry::vec3(0.0, 0.0, -10.0),
        caustica::geometry::vec3(0.0, 0.0, 1.0),
        f32::INFINITY,
    )
    .at_time(1.0);
    let t = s.geometry.intersect(&r).map(|h| h.t);
    assert!(t.is_some_and(|t| (t - 14.0).abs() < 1e-3), "{t:?}");

    // With All, both move together: no motion, no warning.
    let s = load(&world(
        "ActiveTransform EndTime\nActiveTransform All\nTranslate 0 0 5\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_no_warnings(&s);

    // TransformBegin/End restores the active selection.
    let s = load(&world(
        "TransformBegin\nActiveTransform EndTime\nTransformEnd\nTranslate 0 0 5\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_no_warnings(&s);

    let e = load_err(&world("ActiveTransform Sometimes"));
    assert_err_at(&e, 2, 17, &["StartTime", "Sometimes"]);
}

#[test]
fn directive_transform_times_is_accepted() {
    let s = load(
        "TransformTimes 0 1\nTransformTimes [0.25 0.75]\nWorldBegin\nTranslate 0 0 5\nShape \"sphere\"\n",
    );
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_no_warnings(&s);
    let e = load_err("TransformTimes 0\nWorldBegin\n");
    assert_err_line(&e, 2, &["TransformTimes"]);
}

#[test]
fn directive_attribute_block_restores_transform() {
    let s = load(&world(
        "AttributeBegin\n  Translate 0 0 5\n  Shape \"sphere\"\nAttributeEnd\nShape \"sphere\"",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 9.0);
    assert_hit_t(&s, [0.0, 0.0, 10.0], [0.0, 0.0, -1.0], 4.0);
}

#[test]
fn directive_attribute_block_restores_material() {
    let s = load(&world(
        r##"Material "mirror"
AttributeBegin
  Material "glass"
  Shape "sphere"
AttributeEnd
Translate 3 0 0
Shape "sphere""##,
    ));
    assert!(matches!(
        material_at(&s, 0.0, 0.0),
        MaterialKind::Glass(caustica::materials::Glass { .. })
    ));
    assert!(matches!(
        material_at(&s, 3.0, 0.0),
        MaterialKind::Mirror(caustica::materials::Mirror { .. })
    ));
}

#[test]
fn directive_attribute_block_restores_area_light() {
    let s = load(&world(
        r##"AttributeBegin
  AreaLightSource "diffuse" "rgb L" [1 1 1]
  Shape "sphere"
AttributeEnd
Translate 3 0 0
Shape "sphere""##,
    ));
    assert_eq!(area_lights(&s).len(), 1);
    let a = hit(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    let b = hit(&s, [3.0, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert!(matches!(
        s.lights[a.area_light as usize],
        Light::Area { .. }
    ));
    assert_eq!(b.area_light, caustica::shapes::NONE);
}

#[test]
fn directive_attribute_block_restores_reverse_orientation() {
    let s = load(&world(
        r##"AttributeBegin
  ReverseOrientation
  Shape "sphere"
AttributeEnd
Translate 3 0 0
Shape "sphere""##,
    ));
    let a = hit(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    let b = hit(&s, [3.0, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert_v3(a.n, [0.0, 0.0, 1.0], 1e-4, "reversed sphere normal");
    assert_v3(
        b.n,
        [0.0, 0.0, -1.0],
        1e-4,
        "sphere normal after AttributeEnd",
    );
}

#[test]
fn directive_attribute_block_restores_named_materials_and_textures() {
    let e = load_err(&world(
        "AttributeBegin\n  MakeNamedMaterial \"m\" \"string type\" \"mirror\"\nAttributeEnd\nNamedMaterial \"m\"",
    ));
    assert_err_at(&e, 5, 1, &["\"m\""]);
    let e = load_err(&world(
        "AttributeBegin\n  Texture \"t\" \"spectrum\" \"constant\" \"rgb value\" [1 0 0]\nAttributeEnd\nMaterial \"matte\" \"texture Kd\" \"t\"",
    ));
    assert_err_line(&e, 5, &["\"t\""]);
    // Inside the block both are visible.
    let s = load(&world(
        r##"AttributeBegin
  MakeNamedMaterial "m" "string type" "mirror"
  Texture "t" "spectrum" "constant" "rgb value" [1 0 0]
  NamedMaterial "m"
  Shape "sphere"
  Translate 3 0 0
  Material "matte" "texture Kd" "t"
  Shape "sphere"
AttributeEnd"##,
    ));
    assert!(matches!(
        material_at(&s, 0.0, 0.0),
        MaterialKind::Mirror(caustica::materials::Mirror { .. })
    ));
    let MaterialKind::Matte(caustica::materials::Matte { kd, .. }) = material_at(&s, 3.0, 0.0)
    else {
        panic!("expected matte")
    };
    assert_rgb(const_rgb(&s, *kd), [1.0, 0.0, 0.0], 0.0, "Kd from texture");
}

#[test]
fn directive_reverse_orientation_flips_normals() {
    // Sphere normals point outwards.
    let s = load(&world("Shape \"sphere\""));
    let si = hit(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert_v3(si.n, [0.0, 0.0, -1.0], 1e-4, "sphere normal");
    let s = load(&world("ReverseOrientation\nShape \"sphere\""));
    let si = hit(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert_v3(si.n, [0.0, 0.0, 1.0], 1e-4, "reversed sphere normal");
    // ReverseOrientation toggles.
    let s = load(&world(
        "ReverseOrientation\nReverseOrientation\nShape \"sphere\"",
    ));
    let si = hit(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert_v3(si.n, [0.0, 0.0, -1.0], 1e-4, "twice-reversed sphere normal");
    // pbrt flips a quadric's object-space normal when the transform swaps handedness, so
    // a mirrored sphere faces inwards (as ReverseOrientation would).
    let s = load(&world("Scale -1 1 1\nShape \"sphere\""));
    let si = hit(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert_v3(si.n, [0.0, 0.0, 1.0], 1e-4, "mirrored sphere normal");

    // Triangles: the normal of (0,0,0), (1,0,0), (0,1,0) is +z.
    let tri = "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2]";
    let n = |body: &str| {
        let s = load(&world(body));
        hit(&s, [0.25, 0.25, -10.0], [0.0, 0.0, 1.0]).unwrap().n
    };
    assert_v3(n(tri), [0.0, 0.0, 1.0], 1e-5, "triangle normal");
    assert_v3(
        n(&format!("ReverseOrientation\n{tri}")),
        [0.0, 0.0, -1.0],
        1e-5,
        "reversed triangle normal",
    );
    // A mirroring transform mirrors the winding, and pbrt-v3 flips it back.
    let s = load(&world(&format!("Scale -1 1 1\n{tri}")));
    let si = hit(&s, [-0.25, 0.25, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert_v3(si.n, [0.0, 0.0, 1.0], 1e-5, "mirrored triangle normal");
}

#[test]
fn directive_camera_perspective_fov() {
    let s = load(
        "Film \"image\" \"integer xresolution\" 100 \"integer yresolution\" 100\n\
         Camera \"perspective\" \"float fov\" 60\nWorldBegin\n",
    );
    assert_eq!(s.camera.projection, Projection::Perspective);
    assert_eq!(s.camera.resolution, [100, 100]);
    let d = camera_dir(&s, 0.0, 50.0);
    assert!(close(d.x / d.z, -(30f32).to_radians().tan(), 1e-4), "{d:?}");
    // The default fov is 90 degrees.
    let s = load(
        "Film \"image\" \"integer xresolution\" 100 \"integer yresolution\" 100\n\
         Camera \"perspective\"\nWorldBegin\n",
    );
    let d = camera_dir(&s, 100.0, 50.0);
    assert!(close(d.x / d.z, 1.0, 1e-4), "{d:?}");
    // A wide film: the fov spans the vertical axis, the horizontal extent is wider.
    let s = load(
        "Film \"image\" \"integer xresolution\" 200 \"integer yresolution\" 100\n\
         Camera \"perspective\" \"float fov\" 90\nWorldBegin\n",
    );
    let d = camera_dir(&s, 100.0, 0.0);
    assert!(close(d.y / d.z, 1.0, 1e-4), "{d:?}");
    let d = camera_dir(&s, 200.0, 50.0);
    assert!(close(d.x / d.z, 2.0, 1e-3), "{d:?}");
    assert_no_warnings(&s);
}

#[test]
fn directive_camera_orthographic_and_screenwindow() {
    let s = load(
        "Film \"image\" \"integer xresolution\" 100 \"integer yresolution\" 100\n\
         Camera \"orthographic\"\nWorldBegin\n",
    );
    assert_eq!(s.camera.projection, Projection::Orthographic);
    for (x, y) in [(0.0, 0.0), (50.0, 50.0), (100.0, 30.0)] {
        assert_v3(
            camera_dir(&s, x, y),
            [0.0, 0.0, 1.0],
            1e-5,
            "orthographic direction",
        );
    }
    assert!(close(camera_origin(&s, 0.0, 50.0).x, -1.0, 1e-4));
    assert!(close(camera_origin(&s, 100.0, 50.0).x, 1.0, 1e-4));
    let s = load(
        "Film \"image\" \"integer xresolution\" 100 \"integer yresolution\" 100\n\
         Camera \"orthographic\" \"float screenwindow\" [-2 2 -3 3]\nWorldBegin\n",
    );
    assert!(close(camera_origin(&s, 0.0, 50.0).x, -2.0, 1e-4));
    assert!(close(camera_origin(&s, 50.0, 0.0).y, 3.0, 1e-4));
    assert_no_warnings(&s);
}

#[test]
fn directive_film_settings() {
    let s = load(
        r##"Film "image" "integer xresolution" 320 "integer yresolution" 200
  "float cropwindow" [0.25 0.75 0 0.5] "string filename" "render.png" "float scale" 2.5
WorldBegin"##,
    );
    assert_eq!(s.film.resolution, [320, 200]);
    assert_eq!(s.film.crop, [0.25, 0.75, 0.0, 0.5]);
    assert_eq!(s.film.filename, PathBuf::from("render.png"));
    assert_eq!(s.film.scale, 2.5);
    let pb = s.film.pixel_bounds();
    assert_eq!((pb.x0, pb.x1, pb.y0, pb.y1), (80, 240, 0, 100));
    // The camera follows the film resolution.
    assert_eq!(s.camera.resolution, [320, 200]);
    assert_no_warnings(&s);
    // Defaults.
    let s = load("WorldBegin\n");
    assert_eq!(s.film.resolution, [1280, 720]);
    assert_eq!(s.film.crop, [0.0, 1.0, 0.0, 1.0]);
    assert_eq!(s.film.scale, 1.0);
    let e = load_err("Film \"image\" \"float cropwindow\" [0 1 0]\nWorldBegin\n");
    assert_err_at(&e, 1, 14, &["cropwindow", "4"]);
}

#[test]
fn directive_sampler_settings() {
    let s = load("Sampler \"halton\" \"integer pixelsamples\" 32\nWorldBegin\n");
    assert_eq!(s.sampler.name, "halton");
    assert_eq!(s.sampler.pixel_samples, 32);
    let s = load(
        "Sampler \"stratified\" \"integer xsamples\" 3 \"integer ysamples\" 5 \"bool jitter\" \"false\"\nWorldBegin\n",
    );
    assert_eq!(s.sampler.name, "stratified");
    assert_eq!((s.sampler.x_samples, s.sampler.y_samples), (3, 5));
    assert!(!s.sampler.jitter);
    assert_no_warnings(&s);
}

#[test]
fn directive_integrator_sppm_settings() {
    let s = load(
        r##"Integrator "sppm" "integer numiterations" 10 "integer maxdepth" 7 "float radius" 0.5
   "integer photonsperiteration" 1000 "integer imagewritefrequency" 3
WorldBegin"##,
    );
    let IntegratorSettings::Sppm(p) = &s.integrator else {
        panic!("expected sppm settings")
    };
    assert_eq!(p.iterations, 10);
    assert_eq!(p.max_depth, 7);
    assert_eq!(p.radius, 0.5);
    assert_eq!(p.photons_per_iteration, 1000);
    assert_eq!(p.write_frequency, 3);
    assert_no_warnings(&s);
    let e = load_err("Integrator \"sppm\" \"float radius\" -1\nWorldBegin\n");
    assert_err_at(&e, 1, 19, &["radius"]);
}

#[test]
fn directive_pixel_filter_and_accelerator_are_accepted() {
    let s = load(
        r##"PixelFilter "box" "float xwidth" 1 "float ywidth" 1
Accelerator "bvh" "integer maxnodeprims" 4 "string splitmethod" "sah"
WorldBegin
Shape "sphere""##,
    );
    assert_no_warnings(&s);
    assert_eq!(s.geometry.stats().primitives, 1);
}

#[test]
fn directive_options_must_come_before_world_begin() {
    for (d, col) in [
        ("Camera \"perspective\"", 3),
        ("Film \"image\"", 3),
        ("Sampler \"halton\"", 3),
        ("PixelFilter \"box\"", 3),
        ("Integrator \"sppm\"", 3),
        ("Accelerator \"bvh\"", 3),
    ] {
        let e = load_err(&format!("WorldBegin\n  {d}\n"));
        assert_err_at(&e, 2, col, &["WorldBegin"]);
    }
    // World directives need WorldBegin.
    let e = load_err("Shape \"sphere\"\nWorldBegin\n");
    assert_err_at(&e, 1, 1, &["WorldBegin"]);
    let e = load_err("WorldBegin\nWorldBegin\n");
    assert_err_at(&e, 2, 1, &["WorldBegin"]);
}

#[test]
fn directive_world_begin_and_end() {
    // WorldEnd is optional.
    let s = load("WorldBegin\nShape \"sphere\"\n");
    assert_eq!(s.geometry.quadrics.len(), 1);
    // WorldBegin resets the transform.
    let s = load("Translate 0 0 5\nWorldBegin\nShape \"sphere\"\n");
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 9.0);
    // No WorldBegin: an error (without a location).
    let e = load_err("Film \"image\"\n");
    assert!(e.message.contains("WorldBegin"), "{e}");
    // Nothing after WorldEnd.
    let e = load_err("WorldBegin\nWorldEnd\nShape \"sphere\"\n");
    assert_err_at(&e, 3, 1, &["WorldEnd"]);
}

#[test]
fn directive_include_is_relative_to_the_including_file() {
    let d = TempDir::new("include");
    d.write(
        "main.pbrt",
        "WorldBegin\nInclude \"sub/geo.pbrt\"\nWorldEnd\n",
    );
    d.write("sub/geo.pbrt", "# geometry\nInclude \"more.pbrt\"\n");
    d.write(
        "sub/more.pbrt",
        "AttributeBegin\n  Translate 0 0 5\n  Shape \"sphere\"\nAttributeEnd\n",
    );
    // A decoy next to the main file: it must not be picked.
    d.write(
        "more.pbrt",
        "AttributeBegin\n  Translate 100 0 0\n  Shape \"sphere\"\nAttributeEnd\n",
    );
    let s = load_file_ok(&d.path().join("main.pbrt"));
    assert_eq!(s.geometry.quadrics.len(), 1);
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_miss(&s, [100.0, 0.0, -10.0], [0.0, 0.0, 1.0]);

    // load_str resolves against its directory.
    let s = match load_str(
        "WorldBegin\nInclude \"sub/geo.pbrt\"\n",
        "text.pbrt",
        d.path(),
    ) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
}

#[test]
fn directive_include_shares_graphics_state_and_may_repeat() {
    let d = TempDir::new("include-twice");
    d.write("sphere.pbrt", "Shape \"sphere\"\n");
    d.write(
        "main.pbrt",
        r##"WorldBegin
Material "mirror"
AttributeBegin
  Translate 0 0 5
  Include "sphere.pbrt"
AttributeEnd
AttributeBegin
  Translate 10 0 5
  Include "sphere.pbrt"
AttributeEnd
"##,
    );
    let s = load_file_ok(&d.path().join("main.pbrt"));
    assert_eq!(s.geometry.quadrics.len(), 2);
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_hit_t(&s, [10.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert!(matches!(
        material_at(&s, 10.0, 0.0),
        MaterialKind::Mirror(caustica::materials::Mirror { .. })
    ));
}

#[test]
fn directive_include_splices_tokens() {
    // The directive at the end of the included file takes the parameters that follow the
    // Include in the including file.
    let d = TempDir::new("include-splice");
    d.write("head.pbrt", "Shape \"sphere\"\n");
    d.write(
        "main.pbrt",
        "WorldBegin\nInclude \"head.pbrt\" \"float radius\" 2\n",
    );
    let s = load_file_ok(&d.path().join("main.pbrt"));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 8.0);
}

#[test]
fn directive_materials_of_every_kind() {
    let s = load(&world(
        r##"AttributeBegin Translate 0 0 0
  Material "matte" "rgb Kd" [0.1 0.2 0.3] "float sigma" 10
  Shape "sphere" AttributeEnd
AttributeBegin Translate 3 0 0
  Material "plastic" "rgb Kd" [0.4 0.5 0.6] "rgb Ks" [0.7 0.8 0.9] "float roughness" 0.3 "bool remaproughness" "false"
  Shape "sphere" AttributeEnd
AttributeBegin Translate 6 0 0
  Material "mirror" "rgb Kr" [0.5 0.6 0.7]
  Shape "sphere" AttributeEnd
AttributeBegin Translate 9 0 0
  Material "glass" "float index" 1.33 "float uroughness" 0.2
  Shape "sphere" AttributeEnd
AttributeBegin Translate 12 0 0
  Material "metal" "float roughness" 0.05
  Shape "sphere" AttributeEnd
AttributeBegin Translate 15 0 0
  Material "uber" "rgb Kd" [0.2 0.2 0.2] "rgb Kr" [0.1 0.1 0.1] "float eta" 1.7
  Shape "sphere" AttributeEnd
AttributeBegin Translate 18 0 0
  Material ""
  Shape "sphere" AttributeEnd
AttributeBegin Translate 21 0 0
  Material "none"
  Shape "sphere" AttributeEnd
AttributeBegin Translate 24 0 0
  Shape "sphere" AttributeEnd"##,
    ));
    assert_no_warnings(&s);
    match material_at(&s, 0.0, 0.0) {
        MaterialKind::Matte(caustica::materials::Matte { kd, sigma }) => {
            assert_rgb(const_rgb(&s, *kd), [0.1, 0.2, 0.3], 1e-6, "matte Kd");
            assert_eq!(const_float(&s, *sigma), 10.0);
        }
        other => panic!("expected matte, got {other:?}"),
    }
    match material_at(&s, 3.0, 0.0) {
        MaterialKind::Plastic(caustica::materials::Plastic {
            kd,
            ks,
            roughness,
            remap,
        }) => {
            assert_rgb(const_rgb(&s, *kd), [0.4, 0.5, 0.6], 1e-6, "plastic Kd");
            assert_rgb(const_rgb(&s, *ks), [0.7, 0.8, 0.9], 1e-6, "plastic Ks");
            assert!(close(const_float(&s, *roughness), 0.3, 1e-6));
            assert!(!remap);
        }
        other => panic!("expected plastic, got {other:?}"),
    }
    match material_at(&s, 6.0, 0.0) {
        MaterialKind::Mirror(caustica::materials::Mirror { kr }) => {
            assert_rgb(const_rgb(&s, *kr), [0.5, 0.6, 0.7], 1e-6, "mirror Kr")
        }
        other => panic!("expected mirror, got {other:?}"),
    }
    match material_at(&s, 9.0, 0.0) {
        MaterialKind::Glass(caustica::materials::Glass {
            eta,
            urough,
            vrough,
            kr,
            ..
        }) => {
            assert!(close(const_float(&s, *eta), 1.33, 1e-6));
            assert!(close(const_float(&s, *urough), 0.2, 1e-6));
            assert_eq!(const_float(&s, *vrough), 0.0);
            assert_rgb(const_rgb(&s, *kr), [1.0, 1.0, 1.0], 0.0, "glass default Kr");
        }
        other => panic!("expected glass, got {other:?}"),
    }
    match material_at(&s, 12.0, 0.0) {
        MaterialKind::Metal(caustica::materials::Metal {
            urough,
            vrough,
            remap,
            ..
        }) => {
            assert!(close(const_float(&s, *urough), 0.05, 1e-6));
            assert!(close(const_float(&s, *vrough), 0.05, 1e-6));
            assert!(*remap);
        }
        other => panic!("expected metal, got {other:?}"),
    }
    match material_at(&s, 15.0, 0.0) {
        MaterialKind::Uber(caustica::materials::Uber {
            kd, kr, kt, eta, ..
        }) => {
            assert_rgb(const_rgb(&s, *kd), [0.2, 0.2, 0.2], 1e-6, "uber Kd");
            assert_rgb(const_rgb(&s, *kr), [0.1, 0.1, 0.1], 1e-6, "uber Kr");
            assert_rgb(const_rgb(&s, *kt), [0.0, 0.0, 0.0], 0.0, "uber Kt");
            assert!(close(const_float(&s, *eta), 1.7, 1e-6));
        }
        other => panic!("expected uber, got {other:?}"),
    }
    assert!(matches!(
        material_at(&s, 18.0, 0.0),
        MaterialKind::Interface
    ));
    assert!(matches!(
        material_at(&s, 21.0, 0.0),
        MaterialKind::Interface
    ));
    // No Material: the default is matte with Kd 0.5.
    match material_at(&s, 24.0, 0.0) {
        MaterialKind::Matte(caustica::materials::Matte { kd, .. }) => {
            assert_rgb(const_rgb(&s, *kd), [0.5, 0.5, 0.5], 1e-6, "default Kd")
        }
        other => panic!("expected the default matte, got {other:?}"),
    }
}

#[test]
fn directive_named_materials() {
    let s = load(&world(
        r##"MakeNamedMaterial "red" "string type" "matte" "rgb Kd" [1 0 0]
MakeNamedMaterial "shiny" "string type" "mirror"
NamedMaterial "red"
Shape "sphere"
Translate 3 0 0
NamedMaterial "shiny"
Shape "sphere"
Translate 3 0 0
Material "glass"
Shape "sphere"
Translate 3 0 0
NamedMaterial "red"
Shape "sphere""##,
    ));
    assert_no_warnings(&s);
    match material_at(&s, 0.0, 0.0) {
        MaterialKind::Matte(caustica::materials::Matte { kd, .. }) => {
            assert_rgb(const_rgb(&s, *kd), [1.0, 0.0, 0.0], 0.0, "named Kd")
        }
        other => panic!("expected matte, got {other:?}"),
    }
    assert!(matches!(
        material_at(&s, 3.0, 0.0),
        MaterialKind::Mirror(caustica::materials::Mirror { .. })
    ));
    assert!(matches!(
        material_at(&s, 6.0, 0.0),
        MaterialKind::Glass(caustica::materials::Glass { .. })
    ));
    assert!(matches!(
        material_at(&s, 9.0, 0.0),
        MaterialKind::Matte(caustica::materials::Matte { .. })
    ));
    let e = load_err(&world("MakeNamedMaterial \"x\" \"rgb Kd\" [1 0 0]"));
    assert_err_at(&e, 2, 1, &["type"]);
}

#[test]
fn directive_shape_parameters_override_material_parameters() {
    let s = load(&world(
        r##"Material "matte" "rgb Kd" [1 0 0]
Shape "sphere" "rgb Kd" [0 1 0]
Translate 3 0 0
Shape "sphere""##,
    ));
    assert_no_warnings(&s);
    let MaterialKind::Matte(caustica::materials::Matte { kd, .. }) = material_at(&s, 0.0, 0.0)
    else {
        panic!()
    };
    assert_rgb(const_rgb(&s, *kd), [0.0, 1.0, 0.0], 0.0, "overridden Kd");
    let MaterialKind::Matte(caustica::materials::Matte { kd, .. }) = material_at(&s, 3.0, 0.0)
    else {
        panic!()
    };
    assert_rgb(const_rgb(&s, *kd), [1.0, 0.0, 0.0], 0.0, "material Kd");
}

#[test]
fn directive_textures_constant_scale_mix() {
    let s = load(&world(
        r##"Texture "c" "spectrum" "constant" "rgb value" [0.1 0.2 0.3]
Texture "s" "spectrum" "scale" "texture tex1" "c" "rgb tex2" [2 2 2]
Texture "m" "spectrum" "mix" "texture tex1" "c" "rgb tex2" [1 1 1] "float amount" 0.25
Texture "f" "float" "constant" "float value" 0.3
Texture "fs" "float" "scale" "texture tex1" "f" "float tex2" 2
Texture "fm" "float" "mix" "float tex1" 0 "float tex2" 1 "texture amount" "f"
Material "matte" "texture Kd" "c" "texture sigma" "f"
Shape "sphere"
Translate 3 0 0
Material "matte" "texture Kd" "s" "texture sigma" "fs"
Shape "sphere"
Translate 3 0 0
Material "matte" "texture Kd" "m" "texture sigma" "fm"
Shape "sphere""##,
    ));
    assert_no_warnings(&s);
    let ctx = TexCtx::default();
    let kd_sigma = |x: f32| match material_at(&s, x, 0.0) {
        MaterialKind::Matte(caustica::materials::Matte { kd, sigma }) => (*kd, *sigma),
        other => panic!("expected matte, got {other:?}"),
    };
    let (kd, sigma) = kd_sigma(0.0);
    assert!(matches!(
        s.textures.spectra[kd as usize],
        SpectrumTexture::Constant(_)
    ));
    assert_rgb(
        s.textures.eval_rgb(kd, &ctx),
        [0.1, 0.2, 0.3],
        1e-6,
        "constant",
    );
    assert!(close(s.textures.eval_float(sigma, &ctx), 0.3, 1e-6));

    let (kd, sigma) = kd_sigma(3.0);
    assert!(matches!(
        s.textures.spectra[kd as usize],
        SpectrumTexture::Scale(..)
    ));
    assert_rgb(
        s.textures.eval_rgb(kd, &ctx),
        [0.2, 0.4, 0.6],
        1e-6,
        "scale",
    );
    assert!(matches!(
        s.textures.floats[sigma as usize],
        FloatTexture::Scale(..)
    ));
    assert!(close(s.textures.eval_float(sigma, &ctx), 0.6, 1e-6));

    let (kd, sigma) = kd_sigma(6.0);
    assert!(matches!(
        s.textures.spectra[kd as usize],
        SpectrumTexture::Mix { .. }
    ));
    // 0.75 * (0.1, 0.2, 0.3) + 0.25 * 1
    assert_rgb(
        s.textures.eval_rgb(kd, &ctx),
        [0.325, 0.4, 0.475],
        1e-6,
        "mix",
    );
    assert!(matches!(
        s.textures.floats[sigma as usize],
        FloatTexture::Mix { .. }
    ));
    assert!(close(s.textures.eval_float(sigma, &ctx), 0.3, 1e-6));

    // A texture of the wrong kind is not found.
    let e = load_err(&world(
        "Texture \"f\" \"float\" \"constant\" \"float value\" 1\nMaterial \"matte\" \"texture Kd\" \"f\"",
    ));
    assert_err_line(&e, 3, &["\"f\""]);
}

#[test]
fn directive_light_point() {
    let s = load(&world(
        r##"AttributeBegin
  Translate 1 2 3
  LightSource "point" "point from" [1 0 0] "rgb I" [2 3 4] "rgb scale" [0.5 0.5 0.5]
AttributeEnd
LightSource "point""##,
    ));
    assert_no_warnings(&s);
    let pl = point_lights(&s);
    assert_eq!(pl.len(), 2);
    assert_v3(pl[0].0, [2.0, 2.0, 3.0], 1e-5, "point light position");
    assert_rgb(pl[0].1, [1.0, 1.5, 2.0], 1e-6, "point light intensity");
    assert_v3(pl[1].0, [0.0, 0.0, 0.0], 0.0, "default position");
    assert_rgb(pl[1].1, [1.0, 1.0, 1.0], 0.0, "default intensity");
}

#[test]
fn directive_light_spot() {
    let s = load(&world(
        r##"LightSource "spot" "point from" [0 0 1] "point to" [1 0 1] "float coneangle" 40 "float conedeltaangle" 10 "rgb I" [5 5 5]
Rotate 90 0 0 1
LightSource "spot" "point from" [0 0 0] "point to" [1 0 0]"##,
    ));
    assert_no_warnings(&s);
    let spots: Vec<_> = s
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Spot {
                p,
                frame,
                i,
                cos_total,
                cos_falloff,
            } => Some((*p, frame.z, *i, *cos_total, *cos_falloff)),
            _ => None,
        })
        .collect();
    assert_eq!(spots.len(), 2);
    let (p, z, i, ct, cf) = spots[0];
    assert_v3(p, [0.0, 0.0, 1.0], 1e-6, "spot position");
    assert_v3(z, [1.0, 0.0, 0.0], 1e-5, "spot axis");
    assert_rgb(i, [5.0, 5.0, 5.0], 0.0, "spot intensity");
    assert!(close(ct, (40f32).to_radians().cos(), 1e-5));
    assert!(close(cf, (30f32).to_radians().cos(), 1e-5));
    let (_, z, _, ct, cf) = spots[1];
    assert_v3(z, [0.0, 1.0, 0.0], 1e-5, "rotated spot axis");
    assert!(close(ct, (30f32).to_radians().cos(), 1e-5), "default cone");
    assert!(close(cf, (25f32).to_radians().cos(), 1e-5), "default delta");
}

#[test]
fn directive_light_distant() {
    let s = load(&world(
        r##"LightSource "distant" "point from" [1 1 0] "point to" [0 0 0] "rgb L" [3 3 3]
LightSource "distant"
Shape "sphere""##,
    ));
    assert_no_warnings(&s);
    let d: Vec<_> = s
        .lights
        .iter()
        .filter_map(|l| match l {
            Light::Distant { w, l, radius, .. } => Some((*w, *l, *radius)),
            _ => None,
        })
        .collect();
    assert_eq!(d.len(), 2);
    let h = std::f32::consts::FRAC_1_SQRT_2;
    assert_v3(d[0].0, [h, h, 0.0], 1e-5, "towards the light");
    assert_rgb(d[0].1, [3.0, 3.0, 3.0], 0.0, "radiance");
    assert_v3(d[1].0, [0.0, 0.0, -1.0], 1e-6, "default direction");
    // The scene's bounding sphere (the unit sphere's box) was passed on.
    assert!(d[0].2 >= 1.0 && d[0].2 < 2.0, "radius {}", d[0].2);
    let e = load_err(&world(
        "LightSource \"distant\" \"point from\" [1 1 1] \"point to\" [1 1 1]",
    ));
    assert_err_at(&e, 2, 1, &["distant"]);
}

#[test]
fn directive_light_infinite() {
    let s = load(&world(
        "LightSource \"infinite\" \"rgb L\" [0.5 0.25 0.125] \"rgb scale\" [2 2 2] \"integer samples\" 4",
    ));
    assert_no_warnings(&s);
    assert_eq!(s.lights.len(), 1);
    let Light::Infinite { map, .. } = &s.lights[0] else {
        panic!("expected an infinite light, got {:?}", s.lights[0])
    };
    assert_eq!((map.width, map.height), (1, 1));
    assert_rgb(
        map.texels[0],
        [1.0, 0.5, 0.25],
        1e-6,
        "environment radiance",
    );
    assert_eq!(s.infinite_lights, vec![0]);
    let e = load_err(&world(
        "LightSource \"infinite\" \"string mapname\" \"sky.exr\"",
    ));
    assert_err_at(&e, 2, 24, &["file not found"]);
}

#[test]
fn directive_area_light_one_per_triangle() {
    let s = load(&world(&format!(
        "AreaLightSource \"diffuse\" \"rgb L\" [2 4 6] \"rgb scale\" [0.5 0.5 0.5] \"bool twosided\" true\n\
         Translate 0 0 5\nShape \"trianglemesh\" {UNIT_QUAD_Z0}"
    )));
    assert_no_warnings(&s);
    let a = area_lights(&s);
    assert_eq!(a.len(), 2, "one area light per triangle");
    for (k, (shape, l, two_sided, area)) in a.iter().enumerate() {
        // A flat quad without shading normals: the same oriented normal everywhere.
        assert!(
            matches!(
                *shape,
                AreaShape::Triangle { mesh: 0, tri, normal: Some(n) }
                    if tri == k as u32 && n.z.abs() > 0.999
            ),
            "{shape:?}"
        );
        assert_rgb(*l, [1.0, 2.0, 3.0], 1e-6, "L * scale");
        assert!(*two_sided);
        assert!(close(*area, 2.0, 1e-5), "triangle area {area}");
    }
    // The hit surfaces know their lights.
    let si = hit(&s, [0.5, -0.5, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert!(matches!(
        s.lights[si.area_light as usize],
        Light::Area { .. }
    ));

    // "area" is an alias, twosided defaults to false, L to 1.
    let s = load(&world(&format!(
        "AreaLightSource \"area\"\nShape \"trianglemesh\" {UNIT_QUAD_Z0}"
    )));
    let a = area_lights(&s);
    assert_eq!(a.len(), 2);
    assert!(!a[0].2);
    assert_rgb(a[0].1, [1.0, 1.0, 1.0], 0.0, "default L");
}

#[test]
fn directive_area_light_on_quadrics() {
    let s = load(&world(
        "AreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\nShape \"sphere\" \"float radius\" 2\nTranslate 10 0 0\nShape \"disk\"",
    ));
    let a = area_lights(&s);
    assert_eq!(a.len(), 2);
    assert!(matches!(a[0].0, AreaShape::Quadric(_)));
    assert!(
        close(a[0].3, 4.0 * std::f32::consts::PI * 4.0, 1e-3),
        "sphere area {}",
        a[0].3
    );
    assert!(
        close(a[1].3, std::f32::consts::PI, 1e-4),
        "disk area {}",
        a[1].3
    );
}

#[test]
fn directive_area_light_none_inside_object_definitions() {
    let s = load(&world(&format!(
        r##"ObjectBegin "lamp"
  AreaLightSource "diffuse" "rgb L" [5 5 5]
  Shape "trianglemesh" {UNIT_QUAD_Z0}
ObjectEnd
ObjectInstance "lamp""##
    )));
    assert!(area_lights(&s).is_empty(), "lights: {:?}", s.lights);
    let w = warnings_with(&s, "area light");
    assert_eq!(w.len(), 1, "{}", all_warnings(&s));
    assert!(w[0].loc.is_some());
    // The instance is still there.
    assert_hit_t(&s, [0.5, 0.5, -10.0], [0.0, 0.0, 1.0], 10.0);
}

#[test]
fn shape_trianglemesh_with_normals_tangents_and_uvs() {
    let s = load(&world(
        r##"Translate 0 0 5
Shape "trianglemesh" "point3 P" [0 0 0  2 0 0  0 2 0] "integer indices" [0 1 2]
  "normal N" [0 0 2  0 0 2  0 0 2] "vector3 S" [1 0 0  1 0 0  1 0 0] "point2 uv" [0 0  1 0  0 1]"##,
    ));
    assert_no_warnings(&s);
    let m = &s.geometry.meshes[0];
    assert_eq!(m.len(), 1);
    assert_v3(m.p[1], [2.0, 0.0, 5.0], 0.0, "world-space point");
    let n = m.n.as_ref().expect("normals");
    assert_v3(n[0], [0.0, 0.0, 1.0], 1e-6, "normalised normal");
    assert!(m.s.is_some(), "tangents");
    let si = hit(&s, [0.5, 0.5, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert!(close(si.t, 15.0, 1e-4));
    assert!(
        close(si.uv.x, 0.25, 1e-5) && close(si.uv.y, 0.25, 1e-5),
        "uv {:?}",
        si.uv
    );
    assert_v3(si.ns, [0.0, 0.0, 1.0], 1e-5, "shading normal");
    // Three points need no indices.
    let s = load(&world(
        "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0]",
    ));
    assert_eq!(s.geometry.meshes[0].indices, vec![0, 1, 2]);
    // More need them.
    let e = load_err(&world(
        "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]",
    ));
    assert_err_at(&e, 2, 1, &["indices"]);
    // Normals must match the points.
    let e = load_err(&world(
        "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"normal N\" [0 0 1]",
    ));
    assert_err_at(&e, 2, 53, &["N"]);
}

fn ascii_quad_ply() -> String {
    "ply\nformat ascii 1.0\ncomment a unit quad\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
     element face 1\nproperty list uchar int vertex_indices\nend_header\n\
     0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"
        .to_string()
}

/// A binary little-endian PLY triangle with normals and uvs.
fn binary_triangle_ply() -> Vec<u8> {
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n\
property float x\nproperty float y\nproperty float z\n\
property float nx\nproperty float ny\nproperty float nz\n\
property float u\nproperty float v\n\
element face 1\nproperty list uchar int vertex_indices\nend_header\n"
        .to_vec();
    let verts: [[f32; 8]; 3] = [
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        [2.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.0],
        [0.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0],
    ];
    for v in verts {
        for x in v {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    b.push(3);
    for i in [0i32, 1, 2] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

#[test]
fn shape_plymesh_ascii() {
    let d = TempDir::new("ply-ascii");
    d.write("quad.ply", ascii_quad_ply());
    let p = d.write(
        "scene.pbrt",
        "WorldBegin\nTranslate 0 0 5\nShape \"plymesh\" \"string filename\" \"quad.ply\"\n",
    );
    let s = load_file_ok(&p);
    assert_no_warnings(&s);
    assert_eq!(s.geometry.meshes.len(), 1);
    assert_eq!(s.geometry.meshes[0].len(), 2, "the quad is split in two");
    assert_eq!(s.geometry.stats().triangles, 2);
    assert_hit_t(&s, [0.25, 0.5, -10.0], [0.0, 0.0, 1.0], 15.0);
    assert_hit_t(&s, [0.75, 0.5, -10.0], [0.0, 0.0, 1.0], 15.0);
    assert_miss(&s, [1.5, 0.5, -10.0], [0.0, 0.0, 1.0]);
    // An area light on a PLY mesh: one light per triangle.
    let p = d.write(
        "lit.pbrt",
        "WorldBegin\nAreaLightSource \"diffuse\" \"rgb L\" [2 2 2]\nShape \"plymesh\" \"string filename\" \"quad.ply\"\n",
    );
    let s = load_file_ok(&p);
    let a = area_lights(&s);
    assert_eq!(a.len(), 2);
    assert!(a.iter().all(|l| close(l.3, 0.5, 1e-6)), "areas {a:?}");
}

#[test]
fn shape_plymesh_binary_little_endian() {
    let d = TempDir::new("ply-binary");
    d.write("tri.ply", binary_triangle_ply());
    let p = d.write(
        "scene.pbrt",
        "WorldBegin\nTranslate 0 0 5\nShape \"plymesh\" \"string filename\" \"tri.ply\"\n",
    );
    let s = load_file_ok(&p);
    assert_no_warnings(&s);
    let m = &s.geometry.meshes[0];
    assert_eq!(m.len(), 1);
    assert_v3(m.p[1], [2.0, 0.0, 5.0], 0.0, "binary vertex");
    assert!(m.n.is_some() && m.uv.is_some());
    let si = hit(&s, [0.5, 0.5, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert!(close(si.t, 15.0, 1e-4));
    assert!(
        close(si.uv.x, 0.25, 1e-5) && close(si.uv.y, 0.25, 1e-5),
        "uv {:?}",
        si.uv
    );
}

#[test]
fn shape_plymesh_relative_to_the_including_file() {
    let d = TempDir::new("ply-include");
    d.write("models/quad.ply", ascii_quad_ply());
    d.write(
        "models/quad.pbrt",
        "Shape \"plymesh\" \"string filename\" \"quad.ply\"\n",
    );
    let p = d.write("scene.pbrt", "WorldBegin\nInclude \"models/quad.pbrt\"\n");
    let s = load_file_ok(&p);
    assert_eq!(s.geometry.meshes.len(), 1);
    assert_hit_t(&s, [0.5, 0.5, -10.0], [0.0, 0.0, 1.0], 10.0);
}

#[test]
fn shape_loopsubdiv() {
    let tetra = r##""point3 P" [0 0 0  1 0 0  0 1 0  0 0 1] "integer indices" [0 2 1  0 1 3  0 3 2  1 2 3]"##;
    for (levels, tris) in [(0, 4), (1, 16), (2, 64)] {
        let s = load(&world(&format!(
            "Shape \"loopsubdiv\" \"integer levels\" {levels} {tetra}"
        )));
        assert_no_warnings(&s);
        assert_eq!(s.geometry.meshes.len(), 1);
        assert_eq!(s.geometry.meshes[0].len(), tris, "levels {levels}");
        assert!(s.geometry.meshes[0].n.is_some());
        let b = s.geometry.bounds();
        assert!(
            b.min.min_component() >= -1e-4 && b.max.max_component() <= 1.0 + 1e-4,
            "subdivision stays in the control hull: {b:?}"
        );
    }
    // Subdivision smooths: the corners move inwards.
    let s = load(&world(&format!(
        "Shape \"loopsubdiv\" \"integer levels\" 2 {tetra}"
    )));
    let far = s.geometry.meshes[0]
        .p
        .iter()
        .map(|p| p.x)
        .fold(f32::MIN, f32::max);
    assert!(far < 0.99, "corner not smoothed: max x = {far}");
    // Area lights: one per subdivided triangle.
    let s = load(&world(&format!(
        "AreaLightSource \"diffuse\"\nShape \"loopsubdiv\" \"integer levels\" 1 {tetra}"
    )));
    assert_eq!(area_lights(&s).len(), 16);
    // The default is 3 levels.
    let s = load(&world(&format!("Shape \"loopsubdiv\" {tetra}")));
    assert_eq!(s.geometry.meshes[0].len(), 256);
}

#[test]
fn shape_sphere_parameters() {
    let s = load(&world("Shape \"sphere\" \"float radius\" 2.5"));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 7.5);
    // zmin/zmax clip the poles.
    let s = load(&world(
        "Shape \"sphere\" \"float zmin\" -0.5 \"float zmax\" 0.5",
    ));
    assert_miss(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]);
    assert_hit_t(&s, [-10.0, 0.0, 0.0], [1.0, 0.0, 0.0], 9.0);
    // phimax 180 keeps y >= 0 only.
    let s = load(&world("Shape \"sphere\" \"float phimax\" 180"));
    assert_hit_t(&s, [0.0, 10.0, 0.0], [0.0, -1.0, 0.0], 9.0);
    assert_hit_t(&s, [0.0, -10.0, 0.0], [0.0, 1.0, 0.0], 11.0);
}

#[test]
fn shape_disk() {
    let s = load(&world(
        "Shape \"disk\" \"float height\" 2 \"float radius\" 1 \"float innerradius\" 0.25",
    ));
    assert_no_warnings(&s);
    assert_hit_t(&s, [0.5, 0.0, -10.0], [0.0, 0.0, 1.0], 12.0);
    assert_miss(&s, [0.1, 0.0, -10.0], [0.0, 0.0, 1.0]);
    assert_miss(&s, [1.5, 0.0, -10.0], [0.0, 0.0, 1.0]);
    let si = hit(&s, [0.5, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    // pbrt's disk faces +z (whichever side the ray comes from).
    assert_v3(si.n, [0.0, 0.0, 1.0], 1e-5, "disk normal");
    let s = load(&world("ReverseOrientation\nShape \"disk\""));
    let si = hit(&s, [0.5, 0.0, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert_v3(si.n, [0.0, 0.0, -1.0], 1e-5, "reversed disk normal");
}

#[test]
fn shape_cylinder() {
    let s = load(&world(
        "Shape \"cylinder\" \"float radius\" 1 \"float zmin\" -1 \"float zmax\" 1",
    ));
    assert_no_warnings(&s);
    assert_hit_t(&s, [-10.0, 0.0, 0.0], [1.0, 0.0, 0.0], 9.0);
    let si = hit(&s, [-10.0, 0.0, 0.0], [1.0, 0.0, 0.0]).unwrap();
    assert_v3(
        si.n,
        [-1.0, 0.0, 0.0],
        1e-5,
        "cylinder normal points outwards",
    );
    assert_miss(&s, [-10.0, 0.0, 1.5], [1.0, 0.0, 0.0]);
    // Open ends: a ray down the axis passes through.
    assert_miss(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]);
    let s = load(&world(
        "Shape \"cylinder\" \"float radius\" 2 \"float zmax\" 3",
    ));
    assert_hit_t(&s, [-10.0, 0.0, 2.5], [1.0, 0.0, 0.0], 8.0);
}

#[test]
fn object_instances_share_geometry() {
    let s = load(&world(&format!(
        r##"ObjectBegin "quad"
  Material "mirror"
  Shape "trianglemesh" {UNIT_QUAD_Z0}
ObjectEnd
AttributeBegin Translate 0 0 5 ObjectInstance "quad" AttributeEnd
AttributeBegin Translate 10 0 5 ObjectInstance "quad" AttributeEnd
AttributeBegin Translate 20 0 7 Scale 2 2 2 ObjectInstance "quad" AttributeEnd"##
    )));
    assert_no_warnings(&s);
    // The mesh is stored once.
    assert_eq!(s.geometry.meshes.len(), 1);
    assert_eq!(s.geometry.stats().triangles, 2);
    assert_eq!(s.geometry.object_sets.len(), 1);
    assert_eq!(s.geometry.instances.len(), 3);
    assert_eq!(s.geometry.stats().primitives, 3);
    // Each instance is hit where it was placed.
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 15.0);
    assert_hit_t(&s, [10.0, 0.0, -10.0], [0.0, 0.0, 1.0], 15.0);
    assert_hit_t(&s, [21.5, 0.0, -10.0], [0.0, 0.0, 1.0], 17.0);
    assert_miss(&s, [5.0, 0.0, -10.0], [0.0, 0.0, 1.0]);
    assert_miss(&s, [11.5, 0.0, -10.0], [0.0, 0.0, 1.0]);
    let si = hit(&s, [21.5, 0.5, -10.0], [0.0, 0.0, 1.0]).unwrap();
    assert_v3(si.p, [21.5, 0.5, 7.0], 1e-4, "instance hit point");
    assert!(matches!(
        s.materials[si.material as usize].kind,
        MaterialKind::Mirror(caustica::materials::Mirror { .. })
    ));
    assert!(s.occluded(&Ray::new(
        vec3(10.0, 0.0, -10.0),
        vec3(0.0, 0.0, 1.0),
        100.0
    )));
    assert!(!s.occluded(&Ray::new(vec3(5.0, 0.0, -10.0), vec3(0.0, 0.0, 1.0), 100.0)));
    // ObjectEnd restored the material outside.
    let s2 = load(&world(
        "ObjectBegin \"o\"\nMaterial \"mirror\"\nShape \"sphere\"\nObjectEnd\nShape \"sphere\"",
    ));
    assert!(matches!(
        material_at(&s2, 0.0, 0.0),
        MaterialKind::Matte(caustica::materials::Matte { .. })
    ));
    // As in pbrt-v3, the transform at ObjectBegin places the shapes within the object and
    // the instance's transform is applied on top.
    let s4 = load(&world(
        "Translate 0 0 5\nObjectBegin \"o\"\nShape \"sphere\"\nObjectEnd\nIdentity\nObjectInstance \"o\"\nTranslate 10 0 0\nObjectInstance \"o\"",
    ));
    assert_hit_t(&s4, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_hit_t(&s4, [10.0, 0.0, -10.0], [0.0, 0.0, 1.0], 14.0);
    assert_eq!(s4.geometry.quadrics.len(), 1);
    // Shapes inside an object are not drawn by themselves.
    let s3 = load(&world("ObjectBegin \"o\"\nShape \"sphere\"\nObjectEnd"));
    assert_miss(&s3, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0]);
}

#[test]
fn media_directives_build_media_interfaces_and_the_camera_medium() {
    let s = load(
        r##"MakeNamedMedium "fog" "string type" "homogeneous" "rgb sigma_a" [1 1 1] "rgb sigma_s" [0.1 0.1 0.1]
MediumInterface "" "fog"
Camera "perspective"
WorldBegin
LightSource "point"
MediumInterface "fog" ""
Shape "sphere"
"##,
    );
    assert_eq!(s.media.len(), 1);
    assert_eq!(s.camera_medium, 0);
    assert_eq!(s.light_media, vec![0]);
    // The sphere's interface: inside fog, outside vacuum (index 0 means "no change").
    assert_eq!(s.medium_interfaces.len(), 2);
    assert_eq!(s.medium_interfaces[1], [0, caustica::shapes::NONE]);
    // No warning about media, and no parameter of the medium reported as unused.
    assert!(
        warnings_with(&s, "media").is_empty(),
        "{}",
        all_warnings(&s)
    );
    assert!(
        warnings_with(&s, "sigma").is_empty(),
        "{}",
        all_warnings(&s)
    );
    assert_eq!(s.geometry.quadrics.len(), 1);
    // An interface naming an undefined medium is a located error.
    let e = caustica::scene::load_str(
        &world("  MediumInterface \"a\" \"b\"\nShape \"sphere\""),
        "t.pbrt",
        std::path::Path::new("."),
    )
    .err()
    .expect("unknown medium");
    assert!(e.to_string().contains("unknown medium \"a\""), "{e}");
    assert_eq!(e.loc.as_ref().map(|l| (l.line, l.col)), Some((2, 3)));
}

// ---------------------------------------------------------------------------------------
// 3. Parameter types
// ---------------------------------------------------------------------------------------

#[test]
fn param_integer_and_float() {
    // An integer is accepted where a float is wanted.
    let s = load(
        "Film \"image\" \"integer xresolution\" 100 \"integer yresolution\" 100\n\
         Camera \"perspective\" \"integer fov\" 60\nWorldBegin\n",
    );
    let d = camera_dir(&s, 0.0, 50.0);
    assert!(close(d.x / d.z, -(30f32).to_radians().tan(), 1e-4), "{d:?}");
    // A fractional number is not an integer.
    let e = load_err("Film \"image\" \"integer xresolution\" 64.5\nWorldBegin\n");
    assert_err_at(&e, 1, 14, &["integer", "64.5"]);
}

#[test]
fn param_point2_and_vector2() {
    for decl in ["point2 uv", "float uv", "point2 st"] {
        let s = load(&world(&format!(
            "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"{decl}\" [0 0 1 0 0 1]"
        )));
        assert_no_warnings(&s);
        let uv = s.geometry.meshes[0].uv.as_ref().expect(decl);
        assert_eq!(uv[1], vec2(1.0, 0.0), "{decl}");
    }
    // Pairs are counted.
    let e = load_err(&world("Shape \"sphere\" \"point2 foo\" [1 2 3]"));
    assert_err_at(&e, 2, 16, &["2", "3"]);
    let e = load_err(&world("Shape \"sphere\" \"vector2 foo\" [1 2 3]"));
    assert_err_at(&e, 2, 16, &["2", "3"]);
    // A vector2 is a valid type (reported unused here).
    let s = load(&world("Shape \"sphere\" \"vector2 foo\" [1 2]"));
    assert_eq!(
        warnings_with(&s, "vector2 foo").len(),
        1,
        "{}",
        all_warnings(&s)
    );
}

#[test]
fn param_point_vector_and_normal_aliases() {
    for (p, n, sdecl) in [
        ("point3 P", "normal N", "vector3 S"),
        ("point P", "normal3 N", "vector S"),
    ] {
        let s = load(&world(&format!(
            "Shape \"trianglemesh\" \"{p}\" [0 0 0 1 0 0 0 1 0] \"{n}\" [0 0 1 0 0 1 0 0 1] \"{sdecl}\" [1 0 0 1 0 0 1 0 0]"
        )));
        assert_no_warnings(&s);
        let m = &s.geometry.meshes[0];
        assert_v3(m.p[2], [0.0, 1.0, 0.0], 0.0, p);
        assert!(m.n.is_some(), "{n}");
        assert!(m.s.is_some(), "{sdecl}");
    }
    // A "point" and a "vector" both give a light position.
    for decl in ["point from", "point3 from", "vector3 from", "vector from"] {
        let s = load(&world(&format!("LightSource \"point\" \"{decl}\" [1 2 3]")));
        assert_v3(point_lights(&s)[0].0, [1.0, 2.0, 3.0], 0.0, decl);
    }
}

#[test]
fn param_rgb_color_and_xyz() {
    assert_rgb(
        point_light_i("\"rgb I\" [0.1 0.2 0.3]"),
        [0.1, 0.2, 0.3],
        1e-6,
        "rgb",
    );
    assert_rgb(
        point_light_i("\"color I\" [0.1 0.2 0.3]"),
        [0.1, 0.2, 0.3],
        1e-6,
        "color",
    );
    // The D65 white point in XYZ is RGB white.
    assert_rgb(
        point_light_i("\"xyz I\" [0.95047 1 1.08883]"),
        [1.0, 1.0, 1.0],
        2e-3,
        "xyz",
    );
}

#[test]
fn param_spectrum_inline_pairs() {
    let c = point_light_i("\"spectrum I\" [300 1  500 1  800 1]");
    let mean = (c.r + c.g + c.b) / 3.0;
    assert!(mean > 0.8 && mean < 1.2, "constant spectrum {c:?}");
    for v in [c.r, c.g, c.b] {
        assert!(
            (v - mean).abs() < 0.25 * mean,
            "constant spectrum {c:?} is not grey"
        );
    }
    // Linear in the values.
    let c2 = point_light_i("\"spectrum I\" [300 2 800 2]");
    assert_rgb(c2, [2.0 * c.r, 2.0 * c.g, 2.0 * c.b], 1e-4, "linear");
    // A spectrum peaked in the red is red.
    let r = point_light_i("\"spectrum I\" [380 0 600 0 650 1 700 0 780 0]");
    assert!(r.r > 5.0 * r.b.abs() && r.r > r.g, "red spectrum {r:?}");
    // Spectra also work for materials.
    let kd = matte_kd(None, "\"spectrum Kd\" [300 0.5 800 0.5]").unwrap();
    assert!(close(kd.g, c.g * 0.5, 1e-4), "{kd:?}");
}

#[test]
fn param_spectrum_from_spd_file() {
    let d = TempDir::new("spd");
    d.write(
        "flat.spd",
        "# a flat spectrum\n300 1\n500 1 # middle\n800 1\n",
    );
    d.write(
        "scene.pbrt",
        "WorldBegin\nLightSource \"point\" \"spectrum I\" \"flat.spd\"\n",
    );
    let s = load_file_ok(&d.path().join("scene.pbrt"));
    let from_file = point_lights(&s)[0].1;
    let inline = point_light_i("\"spectrum I\" [300 1  500 1  800 1]");
    assert_rgb(
        from_file,
        inline.to_array(),
        1e-5,
        ".spd file = inline pairs",
    );
    // Materials read .spd files too, relative to the scene's directory.
    let kd = matte_kd(Some(d.path()), "\"spectrum Kd\" \"flat.spd\"").unwrap();
    assert_rgb(kd, inline.to_array(), 1e-5, ".spd Kd");
    // A missing file is a located error.
    let e = matte_kd(Some(d.path()), "\"spectrum Kd\" \"missing.spd\"").unwrap_err();
    assert_err_at(&e, 2, 18, &["missing.spd", "file not found"]);
}

#[test]
fn param_blackbody() {
    let warm = point_light_i("\"blackbody I\" [2500 1]");
    assert!(warm.r > warm.b, "2500 K should be warm: {warm:?}");
    assert!(warm.r > warm.g && warm.g > warm.b, "2500 K: {warm:?}");
    let cool = point_light_i("\"blackbody I\" [10000 1]");
    assert!(cool.b > cool.r, "10000 K should be cool: {cool:?}");
    // The scale multiplies.
    let warm3 = point_light_i("\"blackbody I\" [2500 3]");
    assert_rgb(warm3, (warm * 3.0).to_array(), 1e-4, "blackbody scale");
    // A temperature without a scale is a located error.
    let e = load_err(&world("LightSource \"point\" \"blackbody I\" [2500]"));
    assert_err_at(&e, 2, 21, &["blackbody I"]);
}

#[test]
fn param_bool_forms() {
    for (v, want) in [
        ("\"true\"", true),
        ("true", true),
        ("[\"true\"]", true),
        ("[true]", true),
        ("\"false\"", false),
        ("false", false),
        ("[false]", false),
    ] {
        let s = load(&world(&format!(
            "AreaLightSource \"diffuse\" \"bool twosided\" {v}\nShape \"sphere\""
        )));
        let a = area_lights(&s);
        assert_eq!(a.len(), 1);
        assert_eq!(a[0].2, want, "bool value {v}");
    }
    let e = load_err(&world(
        "AreaLightSource \"diffuse\" \"bool twosided\" \"yes\"",
    ));
    assert_err_at(&e, 2, 27, &["true", "yes"]);
    let e = load_err(&world("AreaLightSource \"diffuse\" \"bool twosided\" 1"));
    assert_err_at(&e, 2, 27, &["bool"]);
}

#[test]
fn param_string_and_texture() {
    let s = load("Film \"image\" \"string filename\" \"x.pfm\"\nWorldBegin\n");
    assert_eq!(s.film.filename, PathBuf::from("x.pfm"));
    let e = load_err("Film \"image\" \"string filename\" 5\nWorldBegin\n");
    assert_err_at(&e, 1, 14, &["string"]);
    let e = load_err("Film \"image\" \"string filename\" true\nWorldBegin\n");
    assert_err_at(&e, 1, 14, &["string"]);
    // texture: a name that must refer to a texture.
    let s = load(&world(
        "Texture \"t\" \"spectrum\" \"constant\" \"rgb value\" [0 0 1]\nMaterial \"matte\" \"texture Kd\" \"t\"\nShape \"sphere\"",
    ));
    let MaterialKind::Matte(caustica::materials::Matte { kd, .. }) = material_at(&s, 0.0, 0.0)
    else {
        panic!()
    };
    assert_rgb(const_rgb(&s, *kd), [0.0, 0.0, 1.0], 0.0, "texture Kd");
    let e = load_err(&world("Material \"matte\" \"texture Kd\" 3"));
    assert_err_at(&e, 2, 18, &["texture"]);
    let e = load_err(&world("Material \"matte\" \"texture Kd\" \"nope\""));
    assert_err_at(&e, 2, 18, &["nope"]);
}

#[test]
fn param_later_duplicate_replaces_earlier() {
    let s = load(&world(
        "Shape \"sphere\" \"float radius\" 1 \"float radius\" 3",
    ));
    assert_hit_t(&s, [0.0, 0.0, -10.0], [0.0, 0.0, 1.0], 7.0);
    assert_no_warnings(&s);
}

// ---------------------------------------------------------------------------------------
// 4. Located errors
// ---------------------------------------------------------------------------------------

#[test]
fn error_unterminated_string() {
    let e = load_err("WorldBegin\nShape \"sphere\n\"float radius\" 2\n");
    assert_err_at(&e, 2, 7, &["unterminated string"]);
    let e = load_err("WorldBegin\nShape \"sphere\" \"float radius");
    assert_err_at(&e, 2, 16, &["unterminated string", "end of the file"]);
}

#[test]
fn error_bad_numbers() {
    for (text, col, bad) in [
        ("Translate 1.2.3 0 0", 11, "1.2.3"),
        ("Translate 0 12abc 0", 13, "12abc"),
        ("Translate 0 0 1e", 15, "1e"),
        ("Translate 0 0 --1", 15, "--1"),
        ("Translate 0 0 1e999", 15, "1e999"),
    ] {
        let e = load_err(&format!("WorldBegin\n{text}\n"));
        assert_err_at(&e, 2, col, &["bad number", bad]);
    }
    let e = load_err(&world("Shape \"sphere\" \"float radius\" [1.2.3]"));
    assert_err_at(&e, 2, 32, &["bad number", "1.2.3"]);
}

#[test]
fn error_missing_closing_bracket() {
    // The next directive shows the bracket was never closed.
    let e = load_err(
        "WorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0\nShape \"sphere\"\n",
    );
    // Either the unclosed parameter or the directive that shows it is unclosed is located.
    let at = line_col(&e);
    assert!(
        at == (2, 22) || at == (3, 1),
        "error located at {at:?}: {e}"
    );
    for n in ["missing ']'", "point3 P", "Shape"] {
        assert!(e.message.contains(n), "{n:?} not in {:?}", e.message);
    }
    // The end of the file.
    let e = load_err("WorldBegin\nShape \"sphere\" \"float radius\" [2\n");
    assert_err_line(&e, 2, &["missing ']'", "float radius"]);
    // Directive arguments.
    let e = load_err("WorldBegin\nTranslate [0 0 5\nShape \"sphere\"\n");
    assert_err_at(&e, 3, 1, &["']'", "Shape"]);
}

#[test]
fn error_unknown_directive() {
    let e = load_err("WorldBegin\n  Sphere \"x\"\n");
    assert_err_at(&e, 2, 3, &["unknown directive", "Sphere"]);
    // A value where a directive should be.
    let e = load_err("WorldBegin\nShape \"sphere\" 2\n");
    assert_err_at(&e, 2, 16, &["directive", "2"]);
    let e = load_err("WorldBegin\n@\n");
    assert_err_at(&e, 2, 1, &["@"]);
}

#[test]
fn error_unknown_parameter_type() {
    let e = load_err(&world("Shape \"sphere\" \"flot radius\" 2"));
    assert_err_at(&e, 2, 16, &["unknown parameter type", "flot"]);
    let e = load_err(&world("Shape \"sphere\" \"radius\" 2"));
    assert_err_at(&e, 2, 16, &["\"<type> <name>\"", "radius"]);
}

#[test]
fn error_wrong_parameter_type() {
    let e = load_err("Camera \"perspective\" \"float fov\" \"wide\"\nWorldBegin\n");
    assert_err_at(&e, 1, 22, &["float fov", "numbers", "strings"]);
    let e = load_err(&world("Material \"matte\" \"rgb Kd\" \"red\""));
    assert_err_at(&e, 2, 18, &["rgb Kd", "numbers", "strings"]);
    // Well-formed, but not what the reader wants.
    let e = load_err(&world("Material \"matte\" \"float Kd\" 0.5"));
    assert_err_at(&e, 2, 18, &["Kd", "wrong type", "float"]);
    let e = load_err(&world("Shape \"sphere\" \"rgb radius\" [1 1 1]"));
    assert_err_at(&e, 2, 16, &["radius", "wrong type"]);
    // Mixed values.
    let e = load_err(&world("Shape \"sphere\" \"float radius\" [1 \"two\"]"));
    assert_err_at(&e, 2, 16, &["mixes"]);
}

#[test]
fn error_wrong_value_count() {
    let e = load_err(&world("Material \"matte\" \"rgb Kd\" [1 2]"));
    assert_err_at(&e, 2, 18, &["rgb Kd", "3", "2"]);
    let e = load_err(&world(
        "Shape \"trianglemesh\"\n  \"point3 P\" [1 2 3 4] \"integer indices\" [0 0 0]",
    ));
    assert_err_at(&e, 3, 3, &["point3 P", "3", "4"]);
    let e = load_err("Camera \"perspective\" \"float fov\" [45 50]\nWorldBegin\n");
    assert_err_at(&e, 1, 22, &["fov", "single value", "2"]);
    let e = load_err(&world("LightSource \"point\" \"rgb I\" [1 1 1 2 2 2]"));
    assert_err_at(&e, 2, 21, &["rgb I", "3", "6"]);
    let e = load_err(&world("LightSource \"point\" \"point from\" [1 1 1 2 2 2]"));
    assert_err_at(&e, 2, 21, &["from", "6"]);
    let e = load_err(&world("Shape \"sphere\" \"float radius\" []"));
    assert_err_at(&e, 2, 16, &["no values"]);
}

#[test]
fn error_indices_not_a_multiple_of_three() {
    let e = load_err(&world(
        "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]\n   \"integer indices\" [0 1 2 3]",
    ));
    assert_err_at(&e, 3, 4, &["indices", "multiple of 3", "4"]);
}

#[test]
fn error_mesh_index_out_of_range() {
    let e = load_err(&world(
        "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0]\n   \"integer indices\" [0 1 3]",
    ));
    assert_err_at(&e, 3, 4, &["out of range", "3"]);
    let e = load_err(&world(
        "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0]\n   \"integer indices\" [0 -1 2]",
    ));
    assert_err_at(&e, 3, 4, &["out of range", "-1"]);
}

#[test]
fn error_missing_include_file() {
    let d = TempDir::new("missing-include");
    let p = d.write("main.pbrt", "WorldBegin\n  Include \"nothere.pbrt\"\n");
    let e = load_file_err(&p);
    assert_err_at(&e, 2, 3, &["nothere.pbrt", "file not found"]);
    assert!(e.is_file_not_found());
    assert!(e.loc.as_ref().unwrap().file.path.ends_with("main.pbrt"));
    // A missing scene file has no location.
    let e = load_file_err(&d.path().join("absent.pbrt"));
    assert!(
        e.loc.is_none() && e.message.contains("file not found"),
        "{e}"
    );
}

#[test]
fn error_cyclic_include() {
    let d = TempDir::new("cycle");
    let a = d.write("a.pbrt", "WorldBegin\nInclude \"b.pbrt\"\n");
    d.write("b.pbrt", "# b includes a\nInclude \"a.pbrt\"\n");
    let e = load_file_err(&a);
    assert_err_at(&e, 2, 1, &["cycle", "a.pbrt"]);
    assert!(
        e.loc.as_ref().unwrap().file.path.ends_with("b.pbrt"),
        "the error is in b.pbrt: {e}"
    );
    // Including itself.
    let s = d.write("self.pbrt", "WorldBegin\n\n  Include \"self.pbrt\"\n");
    let e = load_file_err(&s);
    assert_err_at(&e, 3, 3, &["cycle"]);
}

#[test]
fn error_located_in_the_included_file() {
    let d = TempDir::new("include-error");
    d.write("parts/bad.pbrt", "Shape \"sphere\"\n   Bogus 1 2 3\n");
    let p = d.write("main.pbrt", "WorldBegin\nInclude \"parts/bad.pbrt\"\n");
    let e = load_file_err(&p);
    assert_err_at(&e, 2, 4, &["Bogus"]);
    assert!(
        e.loc.as_ref().unwrap().file.path.ends_with("bad.pbrt"),
        "{e}"
    );
    assert_eq!(e.loc.as_ref().unwrap().line_text(), Some("   Bogus 1 2 3"));
}

#[test]
fn error_undefined_named_material() {
    let e = load_err(&world("Material \"matte\"\n  NamedMaterial \"gold\""));
    assert_err_at(&e, 3, 3, &["gold"]);
}

#[test]
fn error_undefined_object_instance() {
    let e = load_err(&world(
        "ObjectBegin \"a\"\nShape \"sphere\"\nObjectEnd\n ObjectInstance \"b\"",
    ));
    assert_err_at(&e, 5, 2, &["\"b\""]);
    let e = load_err(&world("ObjectEnd"));
    assert_err_at(&e, 2, 1, &["ObjectEnd"]);
    let e = load_err(&world("ObjectBegin \"a\"\nObjectInstance \"a\""));
    assert_err_at(&e, 3, 1, &["ObjectInstance"]);
}

#[test]
fn error_missing_ply_file() {
    let d = TempDir::new("missing-ply");
    let p = d.write(
        "scene.pbrt",
        "WorldBegin\nShape \"plymesh\" \"string filename\" \"nope.ply\"\n",
    );
    let e = load_file_err(&p);
    assert_err_at(&e, 2, 17, &["nope.ply", "file not found"]);
    assert!(e.is_file_not_found());
}

#[test]
fn error_truncated_ply() {
    let d = TempDir::new("truncated-ply");
    let full = binary_triangle_ply();
    d.write("cut.ply", &full[..full.len() - 5]);
    let mut ascii = ascii_quad_ply();
    ascii.truncate(ascii.len() - "1 1 0\n0 1 0\n4 0 1 2 3\n".len());
    d.write("cut_ascii.ply", ascii);
    d.write("empty.ply", "");
    for (file, needle) in [
        ("cut.ply", "file ends"),
        ("cut_ascii.ply", "file ends"),
        ("empty.ply", "ply"),
    ] {
        let p = d.write(
            "scene.pbrt",
            format!("WorldBegin\nShape \"plymesh\"\n  \"string filename\" \"{file}\"\n"),
        );
        let e = load_file_err(&p);
        assert_err_at(&e, 3, 3, &[file, needle]);
        assert!(!e.is_file_not_found(), "{e}");
    }
}

#[test]
fn error_attribute_end_without_begin() {
    let e = load_err(&world("Shape \"sphere\"\n AttributeEnd"));
    assert_err_at(&e, 3, 2, &["AttributeEnd", "AttributeBegin"]);
    let e = load_err(&world("AttributeBegin\nAttributeEnd\nAttributeEnd"));
    assert_err_at(&e, 4, 1, &["AttributeEnd"]);
    let e = load_err(&world("TransformBegin\nAttributeEnd"));
    assert_err_at(&e, 3, 1, &["AttributeEnd"]);
    // An unclosed block is a warning pointing at its opening.
    let s = load(&world("Shape \"sphere\"\n  AttributeBegin\nShape \"disk\""));
    let w = warnings_with(&s, "AttributeBegin");
    assert_eq!(w.len(), 1, "{}", all_warnings(&s));
    assert_eq!(w[0].loc.as_ref().map(|l| (l.line, l.col)), Some((3, 3)));
}

#[test]
fn error_other_located_errors() {
    let e = load_err(&world("Scale 0 1 1"));
    assert_err_at(&e, 2, 1, &["Scale"]);
    let e = load_err(&world("Rotate 30 0 0 0"));
    assert_err_at(&e, 2, 1, &["Rotate"]);
    let e = load_err(&world("Translate 1 2"));
    assert_err_line(&e, 3, &["Translate"]);
    let e = load_err(&world("Shape sphere"));
    assert_err_at(&e, 2, 7, &["quoted string", "sphere"]);
    let e = load_err(&world("Texture \"t\" \"vector\" \"constant\""));
    assert_err_at(&e, 2, 1, &["vector"]);
}

const FUZZ_SCENE: &str = r##"# a scene touching many parser paths
LookAt 0 0 -5  0 0 0  0 1 0
Camera "perspective" "float fov" [45] "float lensradius" 0.01
Film "image" "integer xresolution" 64 "integer yresolution" 48 "string filename" "f.exr"
  "float cropwindow" [0 1 0 1]
Sampler "halton" "integer pixelsamples" 4
Integrator "sppm" "integer numiterations" 2 "float radius" .5
TransformTimes 0 1
WorldBegin
LightSource "point" "point from" [0 4 0] "blackbody I" [2500 1]
LightSource "distant" "point from" [0 1 0] "point to" [0 0 0] "spectrum L" [300 1 800 1]
AttributeBegin
  Texture "c" "spectrum" "constant" "rgb value" [.1 .2 .3]
  Texture "f" "float" "scale" "float tex1" 2 "float tex2" .25
  MakeNamedMaterial "m" "string type" "plastic" "texture Kd" "c" "texture roughness" "f"
  NamedMaterial "m"
  Rotate 30 0 1 0
  Scale 1 2 1
  Shape "sphere" "float radius" 1.5 "float zmin" -1 "float phimax" 270
AttributeEnd
TransformBegin
  Translate 0 -1 0
  ReverseOrientation
  AreaLightSource "diffuse" "rgb L" [4 4 4] "bool twosided" "true"
  Shape "trianglemesh" "point3 P" [-1 0 -1 1 0 -1 1 0 1 -1 0 1]
    "integer indices" [0 1 2 0 2 3] "point2 uv" [0 0 1 0 1 1 0 1]
TransformEnd
ObjectBegin "obj"
  Material "glass" "float index" 1.5
  Shape "disk" "float radius" 2 "float innerradius" .5
  Shape "cylinder" "float zmin" -1 "float zmax" 1
  Shape "loopsubdiv" "integer levels" 1 "point P" [0 0 0 1 0 0 0 1 0 0 0 1]
    "integer indices" [0 2 1 0 1 3 0 3 2 1 2 3]
ObjectEnd
AttributeBegin
  ConcatTransform [1 0 0 0 0 1 0 0 0 0 1 0 3 0 0 1]
  ObjectInstance "obj"
AttributeEnd
CoordinateSystem "here"
CoordSysTransform "here"
ActiveTransform EndTime
Translate 0 0 1e-3
ActiveTransform All
MakeNamedMedium "fog" "string type" "homogeneous"
MediumInterface "fog" ""
WorldEnd
"##;

/// Loads text under catch_unwind; returns the description of a panic, if any. Also checks
/// that a located error points inside the text.
fn no_panic(text: &str) -> Result<(), String> {
    let r = catch_unwind(AssertUnwindSafe(|| match try_load(text) {
        Ok(_) => Ok(()),
        Err(e) => {
            if let Some(loc) = &e.loc {
                let lines = text.split('\n').count() as u32;
                if loc.line == 0 || loc.line > lines || loc.col == 0 {
                    return Err(format!("error located outside the text: {e}"));
                }
            }
            Ok(())
        }
    }));
    match r {
        Ok(x) => x,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            Err(format!("panicked: {msg}"))
        }
    }
}

#[test]
fn fuzz_scene_loads_cleanly() {
    // The fuzz base scene itself is valid.
    let s = load(FUZZ_SCENE);
    assert!(s.geometry.stats().primitives >= 4);
    assert_eq!(area_lights(&s).len(), 2);
}

#[test]
fn fuzz_truncations_at_every_byte_never_panic() {
    assert!(FUZZ_SCENE.is_ascii());
    let mut failures = Vec::new();
    for cut in 0..=FUZZ_SCENE.len() {
        if let Err(e) = no_panic(&FUZZ_SCENE[..cut]) {
            failures.push(format!("truncated at byte {cut}: {e}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

#[test]
fn fuzz_garbage_never_panics() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut failures = Vec::new();
    // Random bytes (made valid UTF-8 lossily).
    for i in 0..1500 {
        let len = rng.below(200);
        let bytes: Vec<u8> = (0..len).map(|_| rng.next() as u8).collect();
        let text = String::from_utf8_lossy(&bytes).into_owned();
        if let Err(e) = no_panic(&text) {
            failures.push(format!("random bytes #{i} {bytes:?}: {e}"));
        }
    }
    // Random byte edits of the valid scene.
    let alphabet = b" \n\"[]#.-+eE0123456789abcXYZ\t";
    for i in 0..1500 {
        let mut bytes = FUZZ_SCENE.as_bytes().to_vec();
        for _ in 0..1 + rng.below(4) {
            let at = rng.below(bytes.len());
            match rng.below(3) {
                0 => bytes[at] = alphabet[rng.below(alphabet.len())],
                1 => {
                    bytes.remove(at);
                }
                _ => bytes.insert(at, alphabet[rng.below(alphabet.len())]),
            }
        }
        let text = String::from_utf8_lossy(&bytes).into_owned();
        if let Err(e) = no_panic(&text) {
            failures.push(format!("edit #{i}:\n{text}\n{e}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn fuzz_token_soup_never_panics() {
    const TOKENS: &[&str] = &[
        "WorldBegin",
        "WorldEnd",
        "AttributeBegin",
        "AttributeEnd",
        "TransformBegin",
        "TransformEnd",
        "ObjectBegin",
        "ObjectEnd",
        "ObjectInstance",
        "Shape",
        "Material",
        "MakeNamedMaterial",
        "NamedMaterial",
        "Texture",
        "LightSource",
        "AreaLightSource",
        "Translate",
        "Scale",
        "Rotate",
        "LookAt",
        "Transform",
        "ConcatTransform",
        "Identity",
        "CoordinateSystem",
        "CoordSysTransform",
        "ActiveTransform",
        "StartTime",
        "EndTime",
        "All",
        "ReverseOrientation",
        "Camera",
        "Film",
        "Include",
        "MediumInterface",
        "MakeNamedMedium",
        "\"sphere\"",
        "\"disk\"",
        "\"cylinder\"",
        "\"trianglemesh\"",
        "\"loopsubdiv\"",
        "\"plymesh\"",
        "\"matte\"",
        "\"glass\"",
        "\"diffuse\"",
        "\"point\"",
        "\"spot\"",
        "\"infinite\"",
        "\"distant\"",
        "\"spectrum\"",
        "\"float\"",
        "\"constant\"",
        "\"mix\"",
        "\"scale\"",
        "\"o\"",
        "\"t\"",
        "\"m\"",
        "\"float radius\"",
        "\"point3 P\"",
        "\"integer indices\"",
        "\"rgb Kd\"",
        "\"rgb L\"",
        "\"texture Kd\"",
        "\"texture tex1\"",
        "\"spectrum Kd\"",
        "\"blackbody I\"",
        "\"bool twosided\"",
        "\"string type\"",
        "\"float fov\"",
        "\"integer levels\"",
        "\"float value\"",
        "\"point2 uv\"",
        "\"normal N\"",
        "\"float zmin\"",
        "\"float zmax\"",
        "\"float phimax\"",
        "[",
        "]",
        "[",
        "]",
        "0",
        "1",
        "-1",
        "2",
        "3",
        "0.5",
        "90",
        "1e30",
        "-1e30",
        "1e-30",
        "1e38",
        "255",
        "true",
        "false",
        "\"true\"",
    ];
    let mut rng = Rng(0xfeed_beef_cafe_f00d);
    let mut failures = Vec::new();
    for i in 0..4000 {
        let mut text = String::new();
        if rng.below(4) != 0 {
            text.push_str("WorldBegin\n");
        }
        for _ in 0..rng.below(60) {
            text.push_str(TOKENS[rng.below(TOKENS.len())]);
            text.push(if rng.below(5) == 0 { '\n' } else { ' ' });
        }
        if let Err(e) = no_panic(&text) {
            failures.push(format!("soup #{i}:\n{text}\n{e}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn fuzz_extreme_values_never_panic() {
    let bodies = [
        "Translate 1e39 0 0\nShape \"sphere\"",
        "Scale 1e30 1e30 1e30\nScale 1e30 1e30 1e30\nShape \"sphere\"",
        "Scale 1e-30 1e-30 1e-30\nScale 1e-30 1e-30 1e-30\nShape \"sphere\"",
        "Shape \"sphere\" \"float radius\" 1e39",
        "Shape \"disk\" \"float radius\" -1",
        "Shape \"cylinder\" \"float radius\" -1",
        "Shape \"sphere\" \"float radius\" 0",
        "Shape \"sphere\" \"float zmin\" 5 \"float zmax\" -5",
        "Shape \"disk\" \"float radius\" 1 \"float innerradius\" 2",
        "Shape \"cylinder\" \"float zmin\" 1 \"float zmax\" 1 \"float phimax\" -10",
        "Shape \"trianglemesh\" \"point3 P\" [1e39 0 0 0 1e39 0 0 0 1e39]",
        "Shape \"trianglemesh\" \"point3 P\" [0 0 0 0 0 0 0 0 0]",
        "ObjectBegin \"o\"\nShape \"trianglemesh\" \"point3 P\" [1e39 0 0 0 1e39 0 0 0 1e39]\nObjectEnd\nObjectInstance \"o\"",
        "ObjectBegin \"o\"\nTranslate 1e39 0 0\nShape \"sphere\"\nObjectEnd\nObjectInstance \"o\"",
        "ObjectBegin \"o\"\nObjectEnd\nObjectInstance \"o\"\nObjectInstance \"o\"",
        "ObjectBegin \"o\"\nShape \"sphere\"\nObjectEnd\nTranslate 1e39 0 0\nObjectInstance \"o\"",
        "ObjectBegin \"o\"\nShape \"sphere\"\nObjectEnd\nObjectBegin \"p\"\nObjectEnd\nObjectInstance \"o\"",
        "Shape \"loopsubdiv\" \"integer levels\" 100 \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2]",
        "Shape \"loopsubdiv\" \"integer levels\" -5 \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2 0 1 2]",
        "Shape \"loopsubdiv\" \"point3 P\" [0 0 0 0 0 0 0 0 0] \"integer indices\" [0 1 2]",
        "Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2000000000]",
        "LightSource \"point\" \"rgb I\" [1e39 -1e39 0]",
        "LightSource \"spot\" \"point from\" [0 0 0] \"point to\" [0 0 0] \"float coneangle\" 1e30",
        "LightSource \"infinite\" \"rgb L\" [-1 -1 -1]",
        "LightSource \"infinite\" \"rgb L\" [0 0 0]",
        "LightSource \"point\" \"blackbody I\" [-5 1]",
        "LightSource \"point\" \"blackbody I\" [1e30 1]",
        "LightSource \"point\" \"spectrum I\" [500 1]",
        "LightSource \"point\" \"spectrum I\" [1e30 1 -1e30 1]",
        "AreaLightSource \"diffuse\"\nShape \"trianglemesh\" \"point3 P\" [0 0 0 0 0 0 0 0 0]",
        "AreaLightSource \"diffuse\"\nShape \"sphere\" \"float radius\" 0",
        "Rotate 1e30 1 0 0\nShape \"sphere\"",
        "Rotate 90 1e-300 0 0\nShape \"sphere\"",
        "Transform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 0]\nShape \"sphere\"",
        "Transform [1 0 0 1 0 1 0 1 0 0 1 1 0 0 0 1]\nShape \"sphere\"",
    ];
    let options = [
        "Camera \"perspective\" \"float fov\" 0",
        "Camera \"perspective\" \"float fov\" 180",
        "Camera \"perspective\" \"float fov\" -30",
        "Camera \"perspective\" \"float frameaspectratio\" 0",
        "Camera \"perspective\" \"float screenwindow\" [0 0 0 0]",
        "Camera \"orthographic\" \"float lensradius\" -1",
        "Film \"image\" \"integer xresolution\" 0 \"integer yresolution\" -5",
        "Film \"image\" \"integer xresolution\" 2000000000 \"integer yresolution\" 2000000000",
        "Film \"image\" \"float cropwindow\" [1 0 1 0]",
        "Sampler \"halton\" \"integer pixelsamples\" -1",
        "Integrator \"sppm\" \"integer numiterations\" 0",
        "Integrator \"sppm\" \"integer photonsperiteration\" -7",
        "LookAt 0 0 0 0 0 1 0 0 1\nCamera \"perspective\"",
        "Scale 1e30 1e30 1e30\nScale 1e30 1e30 1e30\nCamera \"perspective\"",
    ];
    let mut failures = Vec::new();
    for b in bodies {
        let text = world(b);
        if let Err(e) = no_panic(&text) {
            failures.push(format!("{text}\n{e}"));
        }
    }
    for o in options {
        let text = format!("{o}\nWorldBegin\nShape \"sphere\"\n");
        if let Err(e) = no_panic(&text) {
            failures.push(format!("{text}\n{e}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

#[test]
fn fuzz_negative_sphere_radius_does_not_panic() {
    let text = world("Shape \"sphere\" \"float radius\" -1");
    if let Err(e) = no_panic(&text) {
        panic!("{text}\n{e}");
    }
}

#[test]
fn fuzz_non_ascii_and_binary_files_never_panic() {
    let d = TempDir::new("binary-scene");
    let texts: Vec<Vec<u8>> = vec![
        "WorldBegin\nShape \"sph\u{e9}re\"\n".into(),
        "WorldBegin\n\u{e9}\u{e9}\u{e9}\n".into(),
        "\u{feff}WorldBegin\n".into(),
        "WorldBegin\nShape \"sphere\" \"float r\u{e4}dius\" 1\n".into(),
        vec![0xff, 0xfe, 0x00, 0x57, 0x6f, 0x72, 0x6c, 0x64],
        b"WorldBegin\n\x00\x01\x02\"\xff\xfe\"\n".to_vec(),
        binary_triangle_ply(),
    ];
    let mut failures = Vec::new();
    for (i, t) in texts.iter().enumerate() {
        let p = d.write(&format!("s{i}.pbrt"), t);
        let r = catch_unwind(AssertUnwindSafe(|| load_file(&p).map(|_| ())));
        if r.is_err() {
            failures.push(format!("file {i} panicked: {t:?}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // A non-ASCII character is located by characters, not bytes.
    let e = load_err("WorldBegin\n\"\u{e9}\u{e9}\" Bogus\n");
    assert_err_at(&e, 2, 1, &["directive"]);
    let e = load_err("WorldBegin\nShape \"\u{e9}\u{e9}\" Bogus\n");
    assert_err_at(&e, 2, 12, &["Bogus"]);
}

// ---------------------------------------------------------------------------------------
// 5. Warnings
// ---------------------------------------------------------------------------------------

#[test]
fn warning_unused_parameters_are_located() {
    let s = load(
        r##"Camera "perspective" "float fov" 45 "float fovv" 50
Film "image" "integer xresolution" 10 "integer yresolution" 10 "string filenmae" "x.exr"
WorldBegin
LightSource "point" "rgb I" [1 1 1] "rgb L" [1 1 1]
Material "matte" "rgb Kd" [1 1 1] "float roughness" 0.1
Shape "sphere" "float radius" 1
   "float bogus" 3
Texture "t" "float" "constant" "float value" 1 "float extra" 2
"##,
    );
    let expect = [
        ("fovv", 1, 37),
        ("filenmae", 2, 64),
        ("rgb L", 4, 37),
        ("roughness", 5, 35),
        ("bogus", 7, 4),
        ("extra", 8, 48),
    ];
    for (name, line, col) in expect {
        let w = warnings_with(&s, name);
        assert_eq!(w.len(), 1, "warnings about {name}: {}", all_warnings(&s));
        let loc = w[0].loc.as_ref().expect("located warning");
        assert_eq!((loc.line, loc.col), (line, col), "{name}: {}", w[0]);
    }
    assert_eq!(s.warnings.len(), expect.len(), "{}", all_warnings(&s));
}

#[test]
fn warning_unknown_material_falls_back_to_matte() {
    let s = load(&world(
        "Material \"velvet\" \"rgb Kd\" [1 0 0] \"float fuzz\" 2\nShape \"sphere\"\nTranslate 3 0 0\nShape \"sphere\"",
    ));
    assert_eq!(s.warnings.len(), 1, "{}", all_warnings(&s));
    assert!(s.warnings[0].message.contains("velvet"));
    assert_eq!(
        s.warnings[0].loc.as_ref().map(|l| (l.line, l.col)),
        Some((2, 1))
    );
    for x in [0.0, 3.0] {
        let MaterialKind::Matte(caustica::materials::Matte { kd, .. }) = material_at(&s, x, 0.0)
        else {
            panic!(
                "expected the matte fallback, got {:?}",
                material_at(&s, x, 0.0)
            )
        };
        assert_rgb(const_rgb(&s, *kd), [0.5, 0.5, 0.5], 1e-6, "fallback Kd");
    }
    // Also through MakeNamedMaterial.
    let s = load(&world(
        "MakeNamedMaterial \"x\" \"string type\" \"velvet\"\nNamedMaterial \"x\"\nShape \"sphere\"",
    ));
    assert_eq!(s.warnings.len(), 1, "{}", all_warnings(&s));
    assert!(matches!(
        material_at(&s, 0.0, 0.0),
        MaterialKind::Matte(caustica::materials::Matte { .. })
    ));
}

#[test]
fn warning_unknown_shape_is_skipped() {
    let s = load(&world(
        "Shape \"teapot\" \"float size\" 2\nShape \"teapot\"",
    ));
    assert_eq!(s.warnings.len(), 1, "{}", all_warnings(&s));
    assert!(s.warnings[0].message.contains("teapot"));
    assert_eq!(s.warnings[0].loc.as_ref().map(|l| l.line), Some(2));
    assert_eq!(s.geometry.stats().primitives, 0);
    assert!(s.geometry.meshes.is_empty() && s.geometry.quadrics.is_empty());
    // An area light on an unknown shape adds no light.
    let s = load(&world("AreaLightSource \"diffuse\"\nShape \"teapot\""));
    assert!(s.lights.is_empty());
}

#[test]
fn warning_unknown_light_is_skipped() {
    let s = load(&world(
        "\nLightSource \"sky\" \"rgb L\" [1 1 1]\nShape \"sphere\"",
    ));
    assert_eq!(s.warnings.len(), 1, "{}", all_warnings(&s));
    assert!(s.warnings[0].message.contains("sky"));
    assert_eq!(
        s.warnings[0].loc.as_ref().map(|l| (l.line, l.col)),
        Some((3, 1))
    );
    assert!(s.lights.is_empty());
    // An unknown area light: one warning, and the shapes do not emit.
    let s = load(&world(
        "AreaLightSource \"glow\" \"rgb L\" [1 1 1]\nShape \"sphere\"\nTranslate 3 0 0\nShape \"sphere\"",
    ));
    assert_eq!(s.warnings.len(), 1, "{}", all_warnings(&s));
    assert!(s.warnings[0].message.contains("glow"));
    assert_eq!(s.warnings[0].loc.as_ref().map(|l| l.line), Some(2));
    assert!(s.lights.is_empty());
    assert_eq!(s.geometry.quadrics.len(), 2);
}

#[test]
fn warning_unknown_texture_class_uses_default() {
    let s = load(&world(
        "Texture \"t\" \"spectrum\" \"marbled\" \"rgb vein\" [1 0 0] \"float scale\" 3\nMaterial \"matte\" \"texture Kd\" \"t\"\nShape \"sphere\"",
    ));
    assert_eq!(s.warnings.len(), 1, "{}", all_warnings(&s));
    assert!(s.warnings[0].message.contains("marbled"));
    assert_eq!(s.warnings[0].loc.as_ref().map(|l| l.line), Some(2));
    let MaterialKind::Matte(caustica::materials::Matte { kd, .. }) = material_at(&s, 0.0, 0.0)
    else {
        panic!()
    };
    assert_rgb(const_rgb(&s, *kd), [0.5, 0.5, 0.5], 1e-6, "default Kd");
}

#[test]
fn warning_unknown_integrator_falls_back_to_sppm() {
    let s = load("Integrator \"bdpt\" \"integer maxdepth\" 12\nWorldBegin\n");
    assert_eq!(s.warnings.len(), 1, "{}", all_warnings(&s));
    assert!(s.warnings[0].message.contains("bdpt"));
    assert_eq!(
        s.warnings[0].loc.as_ref().map(|l| (l.line, l.col)),
        Some((1, 1))
    );
    assert!(matches!(&s.integrator, IntegratorSettings::Sppm(p) if *p == Default::default()));
}

#[test]
fn warning_unknown_camera_and_film() {
    let s = load("Camera \"fisheye\" \"float fov\" 180\nWorldBegin\n");
    assert_eq!(s.warnings.len(), 1, "{}", all_warnings(&s));
    assert_eq!(s.camera.projection, Projection::Perspective);
}

#[test]
fn realistic_camera_without_its_lens_file_is_a_located_error() {
    let e = match load_str(
        "Camera \"realistic\" \"string lensfile\" \"no-such-lens.dat\"\nWorldBegin\n",
        "test.pbrt",
        Path::new("/nonexistent-dir"),
    ) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    };
    assert!(e.is_file_not_found(), "{e}");
    assert_eq!(e.loc.as_ref().map(|l| l.line), Some(1));
}

#[test]
fn warning_unused_area_light_parameter() {
    let s = load(&world(
        "AreaLightSource \"diffuse\" \"rgb L\" [1 1 1] \"float power\" 100\nShape \"sphere\"",
    ));
    let w = warnings_with(&s, "power");
    assert_eq!(w.len(), 1, "warnings: {}", all_warnings(&s));
    assert_eq!(w[0].loc.as_ref().map(|l| (l.line, l.col)), Some((2, 43)));
}

// ---------------------------------------------------------------------------------------
// 6. Display
// ---------------------------------------------------------------------------------------

#[test]
fn display_shows_location_line_and_caret() {
    let dir = Path::new("/scenes");
    let text = "WorldBegin\nShape \"sphere\" \"float radius\" \"big\"\n";
    let e = match load_str(text, "test.pbrt", dir) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e,
    };
    let shown = e.to_string();
    let loc = format!("{}:2:16", dir.join("test.pbrt").display());
    assert!(shown.contains(&loc), "no {loc} in:\n{shown}");
    assert!(shown.contains("error"), "{shown}");
    assert!(shown.contains(&e.message), "{shown}");
    let lines: Vec<&str> = shown.lines().collect();
    let src = lines
        .iter()
        .find(|l| l.contains("Shape \"sphere\" \"float radius\" \"big\""))
        .unwrap_or_else(|| panic!("the offending line is not quoted:\n{shown}"));
    let caret = lines
        .iter()
        .find(|l| l.trim_end().ends_with('^'))
        .unwrap_or_else(|| panic!("no caret line:\n{shown}"));
    let caret_col = caret.find('^').unwrap();
    let src_col = src.find("\"float radius\"").unwrap();
    assert_eq!(caret_col, src_col, "caret misplaced:\n{shown}");

    // Warnings display the same way.
    let s = load("WorldBegin\n  Shape \"sphere\" \"float bogus\" 1\n");
    let w = s.warnings[0].to_string();
    assert!(w.contains("test.pbrt:2:18") && w.contains("warning"), "{w}");
    let wl: Vec<&str> = w.lines().collect();
    let caret = wl
        .iter()
        .find(|l| l.trim_end().ends_with('^'))
        .expect("caret");
    let src = wl
        .iter()
        .find(|l| l.starts_with("2 |"))
        .expect("quoted line");
    assert!(src.contains("Shape \"sphere\" \"float bogus\" 1"), "{w}");
    assert_eq!(caret.find('^'), src.find("\"float bogus\""), "{w}");

    // Tabs are shown as single spaces, so the caret still lines up.
    let e = load_err("WorldBegin\n\tShape\t\"sphere\" Bogus\n");
    let shown = e.to_string();
    let lines: Vec<&str> = shown.lines().collect();
    let src = lines
        .iter()
        .find(|l| l.starts_with("2 |"))
        .expect("quoted line");
    let caret = lines
        .iter()
        .find(|l| l.trim_end().ends_with('^'))
        .expect("caret");
    assert!(!src.contains('\t'), "{shown}");
    assert_eq!(caret.find('^'), src.find("Bogus"), "{shown}");

    // An error without a location shows just the message.
    let e = load_err("Film \"image\"\n");
    assert!(e.loc.is_none());
    assert!(e.to_string().contains(&e.message) && !e.to_string().contains('^'));
}
