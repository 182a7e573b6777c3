//! Places where what a pbrt-v3 scene file means is a convention of pbrt-v3's, checked on
//! small scenes of the repository's own (the corpus checks compare whole images when the
//! corpus is present).

use caustica::geometry::{vec3, Ray};
use caustica::scene::{load_str, Scene};
use std::path::Path;

fn scene_in(text: &str, dir: &Path) -> Scene {
    load_str(text, "semantics.pbrt", dir).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn loop_subdivision_normals_face_away_from_the_winding() {
    // pbrt-v3 takes the limit tangents around a clockwise one-ring, so its normals point to
    // the side from which the control triangles wind clockwise: into this octahedron, whose
    // triangles wind counter-clockwise seen from outside.
    let s = scene_in(
        r#"WorldBegin
Shape "loopsubdiv" "integer nlevels" [ 2 ]
  "point P" [ 1 0 0  -1 0 0  0 1 0  0 -1 0  0 0 1  0 0 -1 ]
  "integer indices" [ 0 2 4  2 1 4  1 3 4  3 0 4  2 0 5  1 2 5  3 1 5  0 3 5 ]
WorldEnd
"#,
        Path::new("."),
    );
    for d in [
        vec3(1.0, 0.3, 0.2),
        vec3(-0.2, -1.0, 0.5),
        vec3(0.1, 0.2, -1.0),
    ] {
        let d = d.normalize();
        let ray = Ray::new(d * 5.0, -d, f32::INFINITY);
        let si = s.intersect(&ray).expect("hits the surface");
        // Outward is along d at the hit (the surface is convex and around the origin).
        assert!(
            si.ns.dot(si.p.normalize()) < -0.5,
            "shading normal {:?} at {:?}",
            si.ns,
            si.p
        );
        assert!(
            si.n.dot(si.ns) > 0.0,
            "geometric normal follows the shading normal"
        );
    }
}

#[test]
fn light_image_maps_are_read_as_stored() {
    // A projection light's 8-bit map of grey 128 scales its intensity by 128/255, not by the
    // sRGB-decoded 0.216 (pbrt-v3 reads light maps with no transfer function).
    let dir = std::env::temp_dir().join(format!("caustica-lightmap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let v = caustica::imageio::srgb_to_linear(128.0 / 255.0);
    let img = caustica::imageio::RgbImage {
        width: 4,
        height: 4,
        pixels: vec![[v, v, v]; 16],
    };
    caustica::imageio::write_image(&dir.join("grey.png"), &img).unwrap();
    let s = scene_in(
        r#"WorldBegin
LightSource "projection" "rgb I" [ 10 10 10 ] "float fov" [ 30 ] "string mapname" "grey.png"
WorldEnd
"#,
        &dir,
    );
    let _ = std::fs::remove_dir_all(&dir);
    let light = &s.lights[0];
    // From a point 2 units along the light's +z axis.
    let ls = light
        .sample_li(&s.geometry, vec3(0.0, 0.0, 2.0), [0.5, 0.5])
        .expect("lit");
    let intensity = ls.li.g * 4.0;
    assert!(
        (intensity - 10.0 * 128.0 / 255.0).abs() < 1e-3,
        "intensity {intensity}, expected {}",
        10.0 * 128.0 / 255.0
    );
}

#[test]
fn mix_amount_weights_the_first_material() {
    // Two matte materials of albedo 0.8 and 0.2 mixed with amount 0.25: pbrt-v3 gives the
    // first 0.25 of the weight, so the albedo is 0.25·0.8 + 0.75·0.2 = 0.35.
    let s = scene_in(
        r#"WorldBegin
MakeNamedMaterial "a" "string type" "matte" "rgb Kd" [ 0.8 0.8 0.8 ]
MakeNamedMaterial "b" "string type" "matte" "rgb Kd" [ 0.2 0.2 0.2 ]
Material "mix" "string namedmaterial1" "a" "string namedmaterial2" "b" "rgb amount" [ 0.25 0.25 0.25 ]
Shape "trianglemesh" "point P" [ -1 -1 0  1 -1 0  1 1 0  -1 1 0 ] "integer indices" [ 0 1 2 0 2 3 ]
WorldEnd
"#,
        Path::new("."),
    );
    let ray = Ray::new(vec3(0.0, 0.0, 3.0), vec3(0.0, 0.0, -1.0), f32::INFINITY);
    let si = s.intersect(&ray).unwrap();
    let m = &s.materials[si.material as usize];
    let ctx = caustica::materials::tex_ctx(&si, None);
    let b = m
        .bsdf(
            &s.materials,
            &si,
            &ctx,
            &s.textures,
            caustica::bsdf::TransportMode::Radiance,
        )
        .unwrap();
    let f = b.f(vec3(0.0, 0.0, 1.0), vec3(0.3, 0.0, 1.0).normalize());
    assert!(
        (f.g * std::f32::consts::PI - 0.35).abs() < 1e-5,
        "albedo {}",
        f.g * std::f32::consts::PI
    );
}
