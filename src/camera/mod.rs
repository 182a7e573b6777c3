//! Cameras in pbrt-v3's conventions: camera space looks down +z, raster y grows downwards,
//! the field of view spans the shorter image axis.
//!
//! | scene syntax | parameters (defaults) |
//! |---|---|
//! | `Camera "perspective"` | `fov` (90), `lensradius` (0), `focaldistance` (1e6), `frameaspectratio`, `screenwindow` |
//! | `Camera "orthographic"` | `lensradius`, `focaldistance`, `frameaspectratio`, `screenwindow` |
//! | `Camera "environment"` | — (a latitude-longitude panorama of the full sphere) |
//! | `Camera "realistic"` | `lensfile`, `aperturediameter` (1 mm), `focusdistance` (10), `simpleweighting` (true); the film's `diagonal` (35 mm) |

pub mod realistic;

use crate::geometry::{vec3, Ray, Transform, Vec2, Vec3, PI};
use crate::sampling::concentric_sample_disk;

/// Projection type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// pinhole or thin lens
    Perspective,
    /// parallel projection
    Orthographic,
    /// full-sphere latitude-longitude panorama
    Environment,
    /// rays traced through a lens system
    Realistic,
}

/// A projective camera.
#[derive(Clone, Debug)]
pub struct Camera {
    /// projection
    pub projection: Projection,
    /// camera to world
    pub camera_to_world: Transform,
    raster_to_camera: Transform,
    /// thin-lens radius
    pub lens_radius: f32,
    /// focal distance
    pub focal_distance: f32,
    /// full film resolution
    pub resolution: [usize; 2],
    /// camera-space change of a ray direction (perspective) or origin (orthographic)
    /// per raster pixel in x and y
    pub dx_camera: Vec3,
    /// see `dx_camera`
    pub dy_camera: Vec3,
    /// the lens system of a realistic camera
    pub lens_system: Option<Box<realistic::RealisticCamera>>,
    /// pinhole perspective rays in closed form (computed at construction: the fields above
    /// are not to be changed afterwards)
    pinhole: Option<Pinhole>,
    /// `shutteropen`, `shutterclose` (0, 1)
    pub shutter: [f32; 2],
    /// camera to world over time, when the camera moves (`camera_to_world` is its start)
    pub motion: Option<Box<crate::geometry::animated::AnimatedTransform>>,
}

/// A pinhole perspective camera's rays: raster (x, y) has world direction
/// normalize(c + x·dx + y·dy) from the origin `o`. The raster-to-camera projection maps the
/// film plane affinely to the near plane, and normalising commutes with the camera-to-world
/// rotation, so this is the same ray as the general path up to float rounding.
#[derive(Clone, Copy, Debug)]
pub struct Pinhole {
    o: Vec3,
    c: Vec3,
    dx: Vec3,
    dy: Vec3,
}

impl Pinhole {
    fn new(raster_to_camera: &Transform, camera_to_world: &Transform) -> Option<Pinhole> {
        // Homogeneous raster-to-camera rows applied to (x, y, 0, 1), then the direction's
        // world-space images.
        let m = raster_to_camera.m;
        let w = |x: f64, y: f64| m[3][0] * x + m[3][1] * y + m[3][3];
        // The homogeneous weight must be a positive constant over the film plane.
        if m[3][0] != 0.0 || m[3][1] != 0.0 || !(w(0.0, 0.0) > 0.0) {
            return None;
        }
        let col = |j: usize| vec3(m[0][j] as f32, m[1][j] as f32, m[2][j] as f32);
        let to_world = |v: Vec3| camera_to_world.vector(v);
        Some(Pinhole {
            o: camera_to_world.point(Vec3::ZERO),
            c: to_world(col(3)),
            dx: to_world(col(0)),
            dy: to_world(col(1)),
        })
    }

    /// The ray through raster position `p_film` (what [`Camera::generate_ray_main`] gives).
    #[inline(always)]
    pub fn ray(&self, p_film: Vec2) -> Ray {
        let d = self.c + self.dx * p_film.x + self.dy * p_film.y;
        Ray::new(self.o, d.normalize(), f32::INFINITY)
    }
}

/// A camera ray with its one-pixel offsets for texture filtering.
#[derive(Clone, Copy, Debug)]
pub struct CameraRay {
    /// the ray (unit direction)
    pub ray: Ray,
    /// the ray through the pixel one to the right
    pub rx: Ray,
    /// the ray through the pixel one below
    pub ry: Ray,
}

impl Camera {
    /// Build from pbrt parameters. `screen` is [x0, x1, y0, y1].
    pub fn new(
        projection: Projection,
        camera_to_world: Transform,
        resolution: [usize; 2],
        screen: [f32; 4],
        fov_deg: f32,
        lens_radius: f32,
        focal_distance: f32,
    ) -> Option<Camera> {
        let camera_to_screen = match projection {
            Projection::Perspective | Projection::Environment | Projection::Realistic => {
                Transform::perspective(fov_deg as f64, 1e-2, 1000.0)?
            }
            Projection::Orthographic => {
                Transform::scale(1.0, 1.0, 1.0)? * Transform::translate(vec3(0.0, 0.0, 0.0))
            }
        };
        let [sx0, sx1, sy0, sy1] = screen.map(|v| v as f64);
        let screen_to_raster = Transform::scale(resolution[0] as f64, resolution[1] as f64, 1.0)?
            * Transform::scale(1.0 / (sx1 - sx0), 1.0 / (sy0 - sy1), 1.0)?
            * Transform::translate(vec3(-sx0 as f32, -sy1 as f32, 0.0));
        let raster_to_camera = camera_to_screen.inverse() * screen_to_raster.inverse();
        // Per-pixel changes: of the direction on the z = 1 plane (perspective) or of the
        // origin (orthographic), at the image centre.
        let c = vec3(resolution[0] as f32 / 2.0, resolution[1] as f32 / 2.0, 0.0);
        let at = |p: Vec3| {
            let q = raster_to_camera.point(p);
            match projection {
                Projection::Orthographic => q,
                _ if q.z != 0.0 => q / q.z,
                _ => q,
            }
        };
        let o = at(c);
        let dx_camera = at(c + vec3(1.0, 0.0, 0.0)) - o;
        let dy_camera = at(c + vec3(0.0, 1.0, 0.0)) - o;
        let pinhole = match projection {
            Projection::Perspective if lens_radius == 0.0 => {
                Pinhole::new(&raster_to_camera, &camera_to_world)
            }
            _ => None,
        };
        Some(Camera {
            projection,
            camera_to_world,
            raster_to_camera,
            lens_radius,
            focal_distance,
            resolution,
            dx_camera,
            dy_camera,
            lens_system: None,
            pinhole,
            shutter: [0.0, 1.0],
            motion: None,
        })
    }

    /// The time of a camera ray for a sample `u` in [0, 1): within the shutter interval.
    #[inline]
    pub fn time(&self, u: f32) -> f32 {
        self.shutter[0] + u * (self.shutter[1] - self.shutter[0])
    }

    /// A camera ray (made with the start transform) moved to `time`: for a moving camera,
    /// placed by its transform at that time.
    pub fn retime(&self, ray: Ray, time: f32) -> Ray {
        match &self.motion {
            None => ray.at_time(time),
            Some(m) => {
                let local = self.camera_to_world.inverse().ray(&ray);
                let w = m.at(time);
                Ray::new(w.point(local.o), w.vector(local.d).normalize(), ray.t_max).at_time(time)
            }
        }
    }

    /// [`Self::retime`] for a ray with its neighbours.
    pub fn retime_all(&self, r: CameraRay, time: f32) -> CameraRay {
        CameraRay {
            ray: self.retime(r.ray, time),
            rx: self.retime(r.rx, time),
            ry: self.retime(r.ry, time),
        }
    }

    /// True when rays depend on a lens sample.
    pub fn needs_lens_sample(&self) -> bool {
        self.lens_radius > 0.0 || self.lens_system.is_some()
    }

    /// The world-space ray for a film position and lens sample with its weight (the lens
    /// system's vignetting factor; 1 for the other cameras), or None when the lens blocks it.
    #[inline]
    pub fn generate_ray_weighted(&self, p_film: Vec2, lens: [f32; 2]) -> Option<(Ray, f32)> {
        match &self.lens_system {
            Some(ls) => {
                let (o, d, w) = ls.generate_ray([p_film.x, p_film.y], lens)?;
                let c2w = &self.camera_to_world;
                let ray = Ray::new(
                    c2w.point(Vec3::from_array(o)),
                    c2w.vector(Vec3::from_array(d)).normalize(),
                    f32::INFINITY,
                );
                (w > 0.0 && w.is_finite()).then_some((ray, w))
            }
            None => Some((self.generate_ray_main(p_film, lens), 1.0)),
        }
    }

    /// The default screen window for an aspect ratio.
    pub fn default_screen(frame_aspect: f32) -> [f32; 4] {
        if frame_aspect > 1.0 {
            [-frame_aspect, frame_aspect, -1.0, 1.0]
        } else {
            [-1.0, 1.0, -1.0 / frame_aspect, 1.0 / frame_aspect]
        }
    }

    /// How wide one pixel is at a distance d along a camera ray: angle·d + offset (world
    /// units; perspective cameras spread, orthographic ones do not).
    pub fn pixel_spread(&self) -> (f32, f32) {
        let dx = self.camera_to_world.vector(self.dx_camera).length();
        let dy = self.camera_to_world.vector(self.dy_camera).length();
        let w = dx.max(dy);
        match self.projection {
            Projection::Orthographic => (0.0, w),
            Projection::Environment => (2.0 * PI / self.resolution[0].max(1) as f32, 0.0),
            _ => (w, 0.0),
        }
    }

    fn camera_space_ray(&self, p_film: Vec2, lens: [f32; 2]) -> Ray {
        if self.projection == Projection::Environment {
            let theta = PI * p_film.y / self.resolution[1] as f32;
            let phi = 2.0 * PI * p_film.x / self.resolution[0] as f32;
            let d = vec3(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            return Ray::new(Vec3::ZERO, d, f32::INFINITY);
        }
        let p_camera = self.raster_to_camera.point(vec3(p_film.x, p_film.y, 0.0));
        let mut ray = match self.projection {
            Projection::Orthographic => Ray::new(p_camera, vec3(0.0, 0.0, 1.0), f32::INFINITY),
            _ => Ray::new(Vec3::ZERO, p_camera.normalize(), f32::INFINITY),
        };
        if self.lens_radius > 0.0 {
            let pl = concentric_sample_disk(lens);
            let p_lens = vec3(pl.x * self.lens_radius, pl.y * self.lens_radius, 0.0);
            let ft = self.focal_distance / ray.d.z;
            let p_focus = ray.at(ft);
            let o = match self.projection {
                Projection::Orthographic => ray.o + p_lens,
                _ => p_lens,
            };
            ray = Ray::new(o, (p_focus - o).normalize(), f32::INFINITY);
        }
        ray
    }

    /// The world-space ray (unit direction) for a film position (raster coordinates) and a
    /// lens sample, without the one-pixel offsets.
    #[inline]
    pub fn generate_ray_main(&self, p_film: Vec2, lens: [f32; 2]) -> Ray {
        if let Some(ph) = &self.pinhole {
            return ph.ray(p_film);
        }
        self.generate_ray_general(p_film, lens)
    }

    /// The closed-form rays of a pinhole perspective camera, when this is one (its rays need
    /// no lens sample and have weight 1).
    pub fn pinhole(&self) -> Option<&Pinhole> {
        self.pinhole.as_ref()
    }

    /// [`Self::generate_ray_main`] through the raster-to-camera and camera-to-world transforms.
    fn generate_ray_general(&self, p_film: Vec2, lens: [f32; 2]) -> Ray {
        let c2w = &self.camera_to_world;
        let r = self.camera_space_ray(p_film, lens);
        Ray::new(c2w.point(r.o), c2w.vector(r.d).normalize(), r.t_max)
    }

    /// Generate the world-space ray for a film position (raster coordinates) and lens sample,
    /// with the rays through the neighbouring pixels (for texture filtering).
    pub fn generate_ray(&self, p_film: Vec2, lens: [f32; 2]) -> CameraRay {
        let c2w = &self.camera_to_world;
        let to_world = |r: Ray| Ray::new(c2w.point(r.o), c2w.vector(r.d).normalize(), r.t_max);
        let r = self.camera_space_ray(p_film, lens);
        let rx = self.camera_space_ray(
            Vec2 {
                x: p_film.x + 1.0,
                y: p_film.y,
            },
            lens,
        );
        let ry = self.camera_space_ray(
            Vec2 {
                x: p_film.x,
                y: p_film.y + 1.0,
            },
            lens,
        );
        CameraRay {
            ray: to_world(r),
            rx: to_world(rx),
            ry: to_world(ry),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec2;

    #[test]
    fn centre_pixel_looks_forward_and_corners_span_fov() {
        let cam = Camera::new(
            Projection::Perspective,
            Transform::IDENTITY,
            [200, 100],
            Camera::default_screen(2.0),
            90.0,
            0.0,
            1e6,
        )
        .unwrap();
        let c = cam.generate_ray(vec2(100.0, 50.0), [0.5, 0.5]).ray;
        assert!((c.d - vec3(0.0, 0.0, 1.0)).length() < 1e-5);
        // fov 90 spans the shorter (vertical) axis: the top edge is at 45°.
        let top = cam.generate_ray(vec2(100.0, 0.0), [0.5, 0.5]).ray;
        assert!((top.d.y / top.d.z - 1.0).abs() < 1e-4, "{:?}", top.d);
        // Raster x to the right is camera +x; raster y down is camera −y.
        let right = cam.generate_ray(vec2(200.0, 50.0), [0.5, 0.5]).ray;
        assert!((right.d.x / right.d.z - 2.0).abs() < 1e-4);
        assert!(top.d.y > 0.0);
    }

    #[test]
    fn pinhole_rays_match_the_transform_path() {
        let c2w = Transform::look_at([400.0, 20.0, 30.0], [0.0, 63.0, -110.0], [0.0, 0.0, 1.0])
            .unwrap()
            .inverse()
            * Transform::scale(-1.0, 1.0, 1.0).unwrap();
        let cam = Camera::new(
            Projection::Perspective,
            c2w,
            [700, 500],
            Camera::default_screen(1.4),
            39.0,
            0.0,
            1e6,
        )
        .unwrap();
        assert!(cam.pinhole.is_some());
        let mut rng = crate::sampling::Rng::new(3);
        for _ in 0..1000 {
            let p = vec2(rng.uniform() * 700.0, rng.uniform() * 500.0);
            let fast = cam.generate_ray_main(p, [0.5, 0.5]);
            let slow = cam.generate_ray_general(p, [0.5, 0.5]);
            assert!(
                (fast.o - slow.o).length() < 1e-4,
                "{:?} {:?}",
                fast.o,
                slow.o
            );
            assert!(
                (fast.d - slow.d).length() < 1e-5,
                "{:?} {:?}",
                fast.d,
                slow.d
            );
            assert!((fast.d.length() - 1.0).abs() < 1e-6);
        }
        // A thin lens needs the general path.
        let lens = Camera::new(
            Projection::Perspective,
            c2w,
            [70, 50],
            Camera::default_screen(1.4),
            39.0,
            0.5,
            10.0,
        )
        .unwrap();
        assert!(lens.pinhole.is_none());
    }

    #[test]
    fn thin_lens_focuses_on_the_focal_plane() {
        let cam = Camera::new(
            Projection::Perspective,
            Transform::IDENTITY,
            [64, 64],
            Camera::default_screen(1.0),
            60.0,
            0.5,
            10.0,
        )
        .unwrap();
        let p = vec2(20.0, 40.0);
        let a = cam.generate_ray(p, [0.1, 0.9]).ray;
        let b = cam.generate_ray(p, [0.8, 0.3]).ray;
        let pa = a.at((10.0 - a.o.z) / a.d.z);
        let pb = b.at((10.0 - b.o.z) / b.d.z);
        assert!((pa - pb).length() < 1e-3);
        assert!((a.o - b.o).length() > 0.01);
    }

    #[test]
    fn orthographic_rays_are_parallel() {
        let cam = Camera::new(
            Projection::Orthographic,
            Transform::IDENTITY,
            [10, 10],
            Camera::default_screen(1.0),
            90.0,
            0.0,
            1e6,
        )
        .unwrap();
        let a = cam.generate_ray(vec2(0.0, 0.0), [0.5, 0.5]).ray;
        let b = cam.generate_ray(vec2(10.0, 10.0), [0.5, 0.5]).ray;
        assert_eq!(a.d, b.d);
        assert!((a.o - vec3(-1.0, 1.0, 0.0)).length() < 1e-5);
        assert!((b.o - vec3(1.0, -1.0, 0.0)).length() < 1e-5);
    }
}
