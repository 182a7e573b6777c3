//! Realistic camera: rays traced through a stack of spherical lens elements.
//!
//! This module implements the camera model described in *Physically Based
//! Rendering*, 3rd edition, §6.4 "Realistic cameras" (pbrt-v3's
//! `Camera "realistic"`), written from that description:
//!
//! * a lens system is a list of spherical (or planar) interfaces read from a
//!   pbrt-v3 lens description file ([`parse_lens_file`]);
//! * camera rays start on the film, are aimed at a point sampled inside a
//!   precomputed bound of the *exit pupil* for that film position, and are
//!   refracted through every interface (Snell's law, total internal reflection
//!   and element apertures block rays);
//! * the lens is focused with the thick-lens approximation: the cardinal
//!   points are found by tracing two rays parallel to the optical axis, and the
//!   distance between the rear element and the film is chosen so that the plane
//!   at the requested focus distance is imaged onto the film.
//!
//! # Conventions
//!
//! *Lens space* (used internally, as in the book): the film is the plane
//! z = 0, the lens elements lie towards −z and the scene is beyond them.
//! Element 0 is the front element (nearest the scene); element `i`'s
//! `thickness` is the axial distance from its vertex to the vertex of element
//! `i + 1`, and for the last element the distance to the film (this value is
//! replaced when the camera focuses). A positive curvature radius places the
//! centre of curvature on the film side of the vertex (a surface convex towards
//! the scene). `eta` is the index of refraction of the medium *behind* the
//! interface (on its film side); the scene side of element 0 is air.
//!
//! *Camera space* (what [`RealisticCamera::generate_ray`] returns): lens space
//! with z negated, so +z looks into the scene, +x is right and +y is up in the
//! final image (raster x grows to the right, raster y grows downwards).
//!
//! Lens tables are in millimetres; everything else is in metres.
//!
//! All internal computations use `f64`; only the public interface uses `f32`.
//! Generating a ray does not allocate.
//!
//! # Differences from pbrt-v3
//!
//! * A planar interface is the aperture stop only when it has air on both
//!   sides; planar interfaces bordering glass refract (pbrt-v3 treats every
//!   zero-radius row as a stop).
//! * Lens files are read line by line (exactly four numbers per line) and
//!   validated; errors carry the line number.
//! * Exit-pupil bounds (64 radial segments, as in pbrt-v3) are computed with
//!   an adaptive search instead of 1024² random rays per segment: a grid on a
//!   rigorous bound of the rear element, refined around the rays that pass, a
//!   search for the ray through the centre of the smallest aperture when the
//!   grid finds nothing (tiny stops), and growth until the border of the bound
//!   passes no light. Each segment's rectangle moves along with the chief ray
//!   across the segment, so even a pinhole-sized stop is sampled efficiently.
//! * The ray weight follows pbrt-v3 but without its shutter-interval factor,
//!   and lens samples outside [0, 1]² are rejected.
//! * Impossible focus settings are errors (pbrt-v3 warns); an aperture
//!   diameter larger than the stop's is clamped silently.

use crate::geometry::dvec::{add_scaled, dot, finite3, normalize, scale, sub, V3};

/// Number of radial exit-pupil bounds computed for the film (as in pbrt-v3).
const PUPIL_SEGMENTS: usize = 64;
/// Grid resolution (per axis) used when sampling the rear plane for a bound.
const PUPIL_GRID: usize = 24;
/// Number of film positions across one radial segment used when sampling.
const PUPIL_FILM_STEPS: usize = 4;
/// Maximum number of refinement levels of one exit-pupil bound.
const PUPIL_MAX_LEVELS: usize = 24;
/// Maximum number of growth steps when the boundary of a bound still passes light.
const PUPIL_GROW_STEPS: usize = 8;
/// Number of samples of the 1-D search for a ray through the limiting aperture.
const SEED_SCAN: usize = 64;
/// Smallest accepted ray parameter of an intersection (metres).
const T_EPS: f64 = 1e-12;

/// One interface of a lens system, in metres.
///
/// Produced by [`parse_lens_file`] (which converts millimetres to metres and
/// diameters to radii) and consumed by [`RealisticCamera::new`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LensElement {
    /// Signed radius of curvature (m). Positive: centre of curvature on the
    /// film side of the vertex. Zero: a planar interface; a planar interface
    /// with air on both sides is the aperture stop.
    pub curvature_radius: f32,
    /// Axial distance from this vertex to the next one, or to the film for the
    /// last element (m).
    pub thickness: f32,
    /// Index of refraction of the medium behind (film side of) this interface;
    /// 1 for air.
    pub eta: f32,
    /// Radius of the clear aperture of this interface (m).
    pub aperture_radius: f32,
}

/// Parses a pbrt-v3 lens description file.
///
/// Each non-blank line (after removing `#` comments) holds exactly four
/// numbers: curvature radius (mm, 0 for the aperture stop or another planar
/// interface), thickness (mm), index of refraction (0 or 1 for air) and
/// aperture diameter (mm). Rows are ordered from the scene side to the film
/// side. The result is in metres with aperture *radii*; an index of 0 becomes 1.
///
/// Errors (with the 1-based line number) for a line with a number count other
/// than four, a token that is not a finite number, a negative thickness, an
/// index of refraction that is neither 0 nor ≥ 1, a non-positive aperture
/// diameter, and for a file without any element.
pub fn parse_lens_file(text: &str) -> Result<Vec<LensElement>, String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut elements = Vec::new();
    for (index, raw_line) in text.lines().enumerate() {
        let line_no = index + 1;
        let content = match raw_line.find('#') {
            Some(pos) => &raw_line[..pos],
            None => raw_line,
        };
        let mut values = [0.0f32; 4];
        let mut count = 0usize;
        for token in content.split_whitespace() {
            let value: f32 = token
                .parse()
                .map_err(|_| format!("line {line_no}: '{token}' is not a number"))?;
            if !value.is_finite() {
                return Err(format!("line {line_no}: '{token}' is not a finite number"));
            }
            if let Some(slot) = values.get_mut(count) {
                *slot = value;
            }
            count += 1;
        }
        if count == 0 {
            continue;
        }
        if count != 4 {
            return Err(format!(
                "line {line_no}: expected 4 numbers (curvature radius, thickness, \
                 index of refraction, aperture diameter), found {count}"
            ));
        }
        let [radius, thickness, eta, diameter] = values;
        if thickness < 0.0 {
            return Err(format!(
                "line {line_no}: thickness must not be negative (got {thickness})"
            ));
        }
        if eta != 0.0 && eta < 1.0 {
            return Err(format!(
                "line {line_no}: index of refraction must be 0 (air) or at least 1 (got {eta})"
            ));
        }
        if diameter <= 0.0 {
            return Err(format!(
                "line {line_no}: aperture diameter must be positive (got {diameter})"
            ));
        }
        elements.push(LensElement {
            curvature_radius: radius * 1e-3,
            thickness: thickness * 1e-3,
            eta: if eta == 0.0 { 1.0 } else { eta },
            aperture_radius: diameter * 0.5e-3,
        });
    }
    if elements.is_empty() {
        return Err("lens file contains no lens elements".to_string());
    }
    Ok(elements)
}

/// A validated element row in `f64`.
#[derive(Clone, Copy, Debug)]
struct Row {
    radius: f64,
    thickness: f64,
    eta: f64,
    aperture: f64,
}

fn validate_element(index: usize, e: &LensElement) -> Result<Row, String> {
    let fields = [e.curvature_radius, e.thickness, e.eta, e.aperture_radius];
    if fields.iter().any(|v| !v.is_finite()) {
        return Err(format!("lens element {index}: non-finite value"));
    }
    if e.thickness < 0.0 {
        return Err(format!("lens element {index}: negative thickness"));
    }
    if e.eta != 0.0 && e.eta < 1.0 {
        return Err(format!(
            "lens element {index}: index of refraction must be 0 (air) or at least 1"
        ));
    }
    if e.aperture_radius <= 0.0 {
        return Err(format!(
            "lens element {index}: aperture radius must be positive"
        ));
    }
    Ok(Row {
        radius: f64::from(e.curvature_radius),
        thickness: f64::from(e.thickness),
        eta: if e.eta == 0.0 { 1.0 } else { f64::from(e.eta) },
        aperture: f64::from(e.aperture_radius),
    })
}

/// An interface positioned in lens space.
#[derive(Clone, Copy, Debug)]
struct Surface {
    /// Signed curvature radius, 0 for planar.
    radius: f64,
    /// z of the vertex (negative).
    z: f64,
    /// Clear aperture radius.
    aperture: f64,
    /// Index of refraction on the scene side.
    eta_front: f64,
    /// Index of refraction on the film side.
    eta_back: f64,
}

impl Surface {
    /// Axial extent `(min z, max z)` of the part of the surface inside its aperture.
    fn z_range(&self) -> (f64, f64) {
        if self.radius == 0.0 {
            return (self.z, self.z);
        }
        let r = self.radius.abs();
        let a = self.aperture.min(r);
        let sag = r - (r * r - a * a).max(0.0).sqrt();
        if self.radius > 0.0 {
            (self.z, self.z + sag)
        } else {
            (self.z - sag, self.z)
        }
    }

    /// Intersects the ray with the surface (the spherical cap on the vertex side
    /// of the sphere). Returns the hit point and an (unoriented) unit normal.
    fn intersect(&self, o: V3, d: V3) -> Option<(V3, V3)> {
        if self.radius == 0.0 {
            if d[2] == 0.0 {
                return None;
            }
            let t = (self.z - o[2]) / d[2];
            if !(t.is_finite() && t > T_EPS) {
                return None;
            }
            return Some((add_scaled(o, d, t), [0.0, 0.0, -1.0]));
        }
        let r = self.radius;
        let centre = [0.0, 0.0, self.z + r];
        let oc = sub(o, centre);
        let b = dot(oc, d);
        let c = dot(oc, oc) - r * r;
        let disc = b * b - c;
        if disc.is_nan() || disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        for t in [-b - root, -b + root] {
            if !(t.is_finite() && t > T_EPS) {
                continue;
            }
            let p = add_scaled(o, d, t);
            // Keep only the hemisphere that contains the vertex.
            if (p[2] - centre[2]) * -r >= 0.0 {
                let n = normalize(sub(p, centre))?;
                return Some((p, n));
            }
        }
        None
    }

    /// Crosses the interface: intersection, optional aperture test, refraction
    /// from `eta_i` into `eta_t`.
    fn cross(&self, o: V3, d: V3, eta_i: f64, eta_t: f64, clip: bool) -> Option<(V3, V3)> {
        let (p, n) = self.intersect(o, d)?;
        if clip && p[0] * p[0] + p[1] * p[1] > self.aperture * self.aperture {
            return None;
        }
        let d_t = refract(d, n, eta_i / eta_t)?;
        Some((p, d_t))
    }
}

/// Refracts unit direction `d` at a surface with unit normal `n` (either
/// orientation) and relative index `eta = eta_i / eta_t`. `None` on total
/// internal reflection.
fn refract(d: V3, n: V3, eta: f64) -> Option<V3> {
    let mut n = n;
    let mut cos_i = -dot(n, d);
    if cos_i < 0.0 {
        n = scale(n, -1.0);
        cos_i = -cos_i;
    }
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    normalize(add_scaled(scale(d, eta), n, eta * cos_i - cos_t))
}

/// Positions the rows in lens space (film at z = 0, elements towards −z).
fn build_surfaces(rows: &[Row]) -> Vec<Surface> {
    let mut surfaces = Vec::with_capacity(rows.len());
    let mut z = -rows.iter().map(|r| r.thickness).sum::<f64>();
    let mut eta_front = 1.0;
    for row in rows {
        surfaces.push(Surface {
            radius: row.radius,
            z,
            aperture: row.aperture,
            eta_front,
            eta_back: row.eta,
        });
        z += row.thickness;
        eta_front = row.eta;
    }
    surfaces
}

/// Traces a lens-space ray from the film side through `surfaces` (last to first).
fn trace_from_film(surfaces: &[Surface], o: V3, d: V3, clip: bool) -> Option<(V3, V3)> {
    let (mut o, mut d) = (o, d);
    for s in surfaces.iter().rev() {
        (o, d) = s.cross(o, d, s.eta_back, s.eta_front, clip)?;
    }
    Some((o, d))
}

/// Traces a lens-space ray from the scene side through `surfaces` (first to last).
fn trace_from_scene(surfaces: &[Surface], o: V3, d: V3, clip: bool) -> Option<(V3, V3)> {
    let (mut o, mut d) = (o, d);
    for s in surfaces {
        (o, d) = s.cross(o, d, s.eta_front, s.eta_back, clip)?;
    }
    Some((o, d))
}

/// Axis-aligned rectangle on the plane of the rear element's vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rect {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Rect {
    fn point(x: f64, y: f64) -> Rect {
        Rect {
            x0: x,
            x1: x,
            y0: y,
            y1: y,
        }
    }

    fn width(&self) -> f64 {
        (self.x1 - self.x0).max(0.0)
    }

    fn height(&self) -> f64 {
        (self.y1 - self.y0).max(0.0)
    }

    fn area(&self) -> f64 {
        self.width() * self.height()
    }

    fn union(&self, o: &Rect) -> Rect {
        Rect {
            x0: self.x0.min(o.x0),
            x1: self.x1.max(o.x1),
            y0: self.y0.min(o.y0),
            y1: self.y1.max(o.y1),
        }
    }

    fn include(hull: &mut Option<Rect>, x: f64, y: f64) {
        let p = Rect::point(x, y);
        *hull = Some(match hull {
            Some(h) => h.union(&p),
            None => p,
        });
    }

    fn expanded(&self, dx: f64, dy: f64) -> Rect {
        Rect {
            x0: self.x0 - dx,
            x1: self.x1 + dx,
            y0: self.y0 - dy,
            y1: self.y1 + dy,
        }
    }

    fn clipped(&self, o: &Rect) -> Rect {
        Rect {
            x0: self.x0.max(o.x0),
            x1: self.x1.min(o.x1),
            y0: self.y0.max(o.y0),
            y1: self.y1.min(o.y1),
        }
    }
}

/// Exit-pupil bound of one radial film segment, for film points `(r, 0, 0)`
/// with `r` in the segment: the rectangle `rect` on the rear-vertex plane,
/// translated along x by `slope * (r - r0)` (it follows the pupil across the
/// segment, which matters when the pupil is small).
#[derive(Clone, Copy, Debug, PartialEq)]
struct SegmentBound {
    rect: Rect,
    r0: f64,
    slope: f64,
}

impl SegmentBound {
    /// The rectangle for film radius `r`.
    fn at(&self, r: f64) -> Rect {
        let shift = self.slope * (r - self.r0);
        Rect {
            x0: self.rect.x0 + shift,
            x1: self.rect.x1 + shift,
            ..self.rect
        }
    }
}

/// Cardinal points of the lens system on the optical axis (lens-space z).
#[derive(Clone, Copy, Debug)]
struct CardinalPoints {
    /// Object-side (scene-side) principal plane.
    principal_object: f64,
    /// Object-side focal length (positive for a converging system).
    focal_object: f64,
    /// Image-side (film-side) principal plane.
    principal_image: f64,
    /// Image-side focal length (positive for a converging system).
    focal_image: f64,
}

/// A camera with a realistic lens system (pbrt-v3 `Camera "realistic"`).
#[derive(Clone, Debug)]
pub struct RealisticCamera {
    /// Lens prescription after focusing (public view, metres).
    elements: Vec<LensElement>,
    /// Lens prescription after focusing (`f64`).
    rows: Vec<Row>,
    /// Interfaces positioned in lens space.
    surfaces: Vec<Surface>,
    /// Index of the surface with the smallest clear aperture.
    limiting_surface: usize,
    /// Physical film size (m).
    film_size: [f64; 2],
    /// Image resolution (pixels).
    resolution: [f64; 2],
    /// Half the film diagonal (m).
    film_half_diagonal: f64,
    /// Exit-pupil bounds on the rear-vertex plane for film points on the +x
    /// axis, one per radial segment; `None` where no light passes.
    pupil_bounds: Vec<Option<SegmentBound>>,
    /// Area of the first (central) bound, used by simple weighting.
    reference_area: f64,
    simple_weighting: bool,
}

impl RealisticCamera {
    /// Builds a camera from a lens prescription (see [`parse_lens_file`]).
    ///
    /// * `aperture_diameter_mm` replaces the diameter of the aperture stop (every
    ///   planar interface with air on both sides); like pbrt-v3 it is clamped to
    ///   the stop's tabulated diameter. Ignored when the lens has no stop.
    /// * `focus_distance` (m, measured from the film) is brought into focus with
    ///   [`focus_thick_lens`](Self::focus_thick_lens), which replaces the last
    ///   element's thickness.
    /// * The film has diagonal `film_diagonal_mm` and the aspect ratio of
    ///   `resolution` (pixels).
    /// * `simple_weighting` selects the ray weight, see
    ///   [`generate_ray`](Self::generate_ray).
    ///
    /// Errors for invalid parameters or elements, a lens system without
    /// positive optical power, a focus distance that cannot be reached, a rear
    /// element that would touch the film, or a lens that passes no light to the
    /// centre of the film.
    pub fn new(
        elements: Vec<LensElement>,
        aperture_diameter_mm: f32,
        focus_distance: f32,
        film_diagonal_mm: f32,
        resolution: [usize; 2],
        simple_weighting: bool,
    ) -> Result<RealisticCamera, String> {
        if elements.is_empty() {
            return Err("lens system has no elements".to_string());
        }
        if !(aperture_diameter_mm.is_finite() && aperture_diameter_mm > 0.0) {
            return Err(format!(
                "aperture diameter must be positive and finite (got {aperture_diameter_mm})"
            ));
        }
        if !(focus_distance.is_finite() && focus_distance > 0.0) {
            return Err(format!(
                "focus distance must be positive and finite (got {focus_distance})"
            ));
        }
        if !(film_diagonal_mm.is_finite() && film_diagonal_mm > 0.0) {
            return Err(format!(
                "film diagonal must be positive and finite (got {film_diagonal_mm})"
            ));
        }
        if resolution[0] == 0 || resolution[1] == 0 {
            return Err(format!(
                "film resolution must be positive (got {}x{})",
                resolution[0], resolution[1]
            ));
        }
        let mut rows = elements
            .iter()
            .enumerate()
            .map(|(i, e)| validate_element(i, e))
            .collect::<Result<Vec<Row>, String>>()?;

        // The aperture stop: planar interfaces with air on both sides.
        let stop_radius = f64::from(aperture_diameter_mm) * 0.5e-3;
        let mut eta_front = 1.0;
        for row in &mut rows {
            if row.radius == 0.0 && eta_front == 1.0 && row.eta == 1.0 {
                row.aperture = row.aperture.min(stop_radius);
            }
            eta_front = row.eta;
        }

        let surfaces = build_surfaces(&rows);
        let limiting_surface = surfaces
            .iter()
            .enumerate()
            .fold((0, f64::INFINITY), |best, (i, s)| {
                if s.aperture < best.1 {
                    (i, s.aperture)
                } else {
                    best
                }
            })
            .0;

        let resolution_f = [resolution[0] as f64, resolution[1] as f64];
        let diagonal = f64::from(film_diagonal_mm) * 1e-3;
        let aspect = resolution_f[1] / resolution_f[0];
        let width = (diagonal * diagonal / (1.0 + aspect * aspect)).sqrt();
        let film_size = [width, width * aspect];
        if !(film_size[0] > 0.0 && film_size[1] > 0.0 && finite3([width, film_size[1], 0.0])) {
            return Err("film extent is degenerate".to_string());
        }

        let mut camera = RealisticCamera {
            elements: Vec::new(),
            rows,
            surfaces,
            limiting_surface,
            film_size,
            resolution: resolution_f,
            film_half_diagonal: 0.5 * diagonal,
            pupil_bounds: Vec::new(),
            reference_area: 0.0,
            simple_weighting,
        };

        let thickness = camera.focus_thickness(f64::from(focus_distance))?;
        if let Some(last) = camera.rows.last_mut() {
            last.thickness = thickness;
        }
        camera.surfaces = build_surfaces(&camera.rows);
        for (i, s) in camera.surfaces.iter().enumerate() {
            if s.z_range().1 >= 0.0 {
                return Err(format!(
                    "lens element {i} reaches the film plane after focusing at {focus_distance} m"
                ));
            }
        }
        camera.elements = camera
            .rows
            .iter()
            .map(|r| LensElement {
                curvature_radius: r.radius as f32,
                thickness: r.thickness as f32,
                eta: r.eta as f32,
                aperture_radius: r.aperture as f32,
            })
            .collect();

        camera.pupil_bounds = (0..PUPIL_SEGMENTS)
            .map(|i| camera.bound_exit_pupil(i))
            .collect();
        camera.reference_area = camera
            .pupil_bounds
            .first()
            .copied()
            .flatten()
            .map_or(0.0, |b| b.rect.area());
        if camera.reference_area.is_nan() || camera.reference_area <= 0.0 {
            return Err("the lens system passes no light to the centre of the film".to_string());
        }
        Ok(camera)
    }

    /// The lens prescription as focused (metres; the stop's aperture already
    /// set from the requested aperture diameter).
    pub fn elements(&self) -> &[LensElement] {
        &self.elements
    }

    /// Physical film size `[width, height]` in metres.
    pub fn film_size(&self) -> [f32; 2] {
        [self.film_size[0] as f32, self.film_size[1] as f32]
    }

    /// Generates a camera ray for raster position `p_raster` (pixels, y down)
    /// and lens sample `u_lens` ∈ [0, 1]².
    ///
    /// Returns the camera-space origin (on the front element), unit direction
    /// (+z forward) and weight, or `None` when the ray is blocked by the lens
    /// system (element rims, aperture stop, total internal reflection), when
    /// the sample lies outside [0, 1]² or when the input is not finite.
    ///
    /// The weight is cos⁴θ of the film-to-pupil direction times, as in
    /// pbrt-v3, the area of the exit-pupil bound that was sampled: with simple
    /// weighting divided by the area of the bound at the film centre (so the
    /// weight is about 1 at the centre), otherwise divided by the squared
    /// distance from the film to the rear element (the radiometric
    /// film-to-pupil factor; pbrt-v3 also multiplies by the shutter interval,
    /// which is the caller's business here).
    pub fn generate_ray(
        &self,
        p_raster: [f32; 2],
        u_lens: [f32; 2],
    ) -> Option<([f32; 3], [f32; 3], f32)> {
        let u = [f64::from(u_lens[0]), f64::from(u_lens[1])];
        if !(u[0] >= 0.0 && u[0] <= 1.0 && u[1] >= 0.0 && u[1] <= 1.0) {
            return None;
        }
        let s = [
            f64::from(p_raster[0]) / self.resolution[0],
            f64::from(p_raster[1]) / self.resolution[1],
        ];
        // The lens inverts the image: flip x so that raster left is scene left.
        let film = [
            -(s[0] - 0.5) * self.film_size[0],
            (s[1] - 0.5) * self.film_size[1],
        ];
        let r = film[0].hypot(film[1]);
        if !r.is_finite() {
            return None;
        }
        let bounds = self.pupil_bound_at(r)?;
        let local = [
            bounds.x0 + u[0] * (bounds.x1 - bounds.x0),
            bounds.y0 + u[1] * (bounds.y1 - bounds.y0),
        ];
        let (cos_phi, sin_phi) = if r > 0.0 {
            (film[0] / r, film[1] / r)
        } else {
            (1.0, 0.0)
        };
        let rear_z = self.surfaces.last()?.z;
        let p_rear = [
            cos_phi * local[0] - sin_phi * local[1],
            sin_phi * local[0] + cos_phi * local[1],
            rear_z,
        ];
        let p_film = [film[0], film[1], 0.0];
        let d = normalize(sub(p_rear, p_film))?;
        let (o_out, d_out) = trace_from_film(&self.surfaces, p_film, d, true)?;

        let cos2 = d[2] * d[2];
        let cos4 = cos2 * cos2;
        let weight = if self.simple_weighting {
            cos4 * bounds.area() / self.reference_area
        } else {
            cos4 * bounds.area() / (rear_z * rear_z)
        };
        let origin = [o_out[0] as f32, o_out[1] as f32, -o_out[2] as f32];
        let dir = [d_out[0], d_out[1], -d_out[2]];
        let dir = normalize(dir)?;
        let dir = [dir[0] as f32, dir[1] as f32, dir[2] as f32];
        let weight = weight as f32;
        if origin.iter().chain(dir.iter()).all(|c| c.is_finite()) && weight.is_finite() {
            Some((origin, dir, weight))
        } else {
            None
        }
    }

    /// The distance from the rear element to the film (m) that focuses the
    /// plane at `focus_distance` (m, from the film), using the thick-lens
    /// approximation of the current lens system (book §6.4.4). Returns NaN
    /// when that is impossible (non-positive or non-finite distance, no
    /// positive optical power, object closer than the lens can focus).
    pub fn focus_thick_lens(&self, focus_distance: f32) -> f32 {
        self.focus_thickness(f64::from(focus_distance))
            .map_or(f32::NAN, |t| t as f32)
    }

    /// Cardinal points from two paraxial rays parallel to the axis, one
    /// entering from the scene side and one from the film side (apertures are
    /// ignored: they do not change the paraxial optics).
    fn cardinal_points(&self) -> Result<CardinalPoints, String> {
        let scale_len = self
            .surfaces
            .iter()
            .filter(|s| s.radius != 0.0)
            .map(|s| s.radius.abs().min(s.aperture))
            .fold(f64::INFINITY, f64::min);
        if !scale_len.is_finite() {
            return Err("lens system has no curved surface (no optical power)".to_string());
        }
        let h = 1e-3 * scale_len;
        let (z_min, z_max) = self
            .surfaces
            .iter()
            .map(Surface::z_range)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |acc, r| {
                (acc.0.min(r.0), acc.1.max(r.1))
            });
        let margin = 1e-3;
        let blocked = "paraxial ray blocked by the lens system (total internal reflection or \
                       missed element)";

        let (o, d) = trace_from_scene(
            &self.surfaces,
            [h, 0.0, z_min - margin],
            [0.0, 0.0, 1.0],
            false,
        )
        .ok_or(blocked)?;
        let (f_image, p_image) =
            axis_crossings(o, d, h).ok_or("lens system has no optical power")?;

        let (o, d) = trace_from_film(
            &self.surfaces,
            [h, 0.0, z_max + margin],
            [0.0, 0.0, -1.0],
            false,
        )
        .ok_or(blocked)?;
        let (f_object, p_object) =
            axis_crossings(o, d, h).ok_or("lens system has no optical power")?;

        Ok(CardinalPoints {
            principal_object: p_object,
            focal_object: p_object - f_object,
            principal_image: p_image,
            focal_image: f_image - p_image,
        })
    }

    /// Rear-element-to-film distance focusing at `distance` (see
    /// [`focus_thick_lens`](Self::focus_thick_lens)).
    fn focus_thickness(&self, distance: f64) -> Result<f64, String> {
        if !(distance.is_finite() && distance > 0.0) {
            return Err(format!(
                "focus distance must be positive and finite (got {distance})"
            ));
        }
        let c = self.cardinal_points()?;
        if !(c.focal_image > 0.0 && c.focal_object > 0.0) {
            return Err("lens system does not converge light (negative focal length)".to_string());
        }
        // Moving the whole lens by `shift` towards the scene (increasing the
        // last thickness by `shift`) keeps the object plane at z = -distance and
        // the film at z = 0. With s and s' the object and image distances from
        // the principal planes, s + s' = l does not depend on the shift, and the
        // Gaussian lens equation f/s + f'/s' = 1 gives
        // s'^2 - (l + f' - f) s' + f' l = 0; the smaller root is the film
        // position near the focal plane.
        let l = distance + c.principal_object - c.principal_image;
        let b = l + c.focal_image - c.focal_object;
        let q = c.focal_image * l;
        let disc = b * b - 4.0 * q;
        if !(l > 0.0 && b > 0.0 && disc >= 0.0) {
            return Err(format!(
                "cannot focus at {distance} m: closer than the lens system's minimum focus distance"
            ));
        }
        let s_image = 2.0 * q / (b + disc.sqrt());
        let shift = s_image + c.principal_image;
        let current = self.rows.last().map_or(0.0, |r| r.thickness);
        let thickness = current + shift;
        if !(thickness.is_finite() && thickness > 0.0) {
            return Err(format!(
                "cannot focus at {distance} m: the rear element would have to move behind the film"
            ));
        }
        Ok(thickness)
    }

    /// The exit-pupil bound for film points at distance `r` from the centre,
    /// expressed for the film point `(r, 0, 0)`.
    fn pupil_bound_at(&self, r: f64) -> Option<Rect> {
        let segment = ((r / self.film_half_diagonal) * PUPIL_SEGMENTS as f64) as usize;
        let bound = (*self.pupil_bounds.get(segment.min(PUPIL_SEGMENTS - 1))?)?;
        Some(bound.at(r))
    }

    /// Whether the ray from film point `(film_x, 0, 0)` towards `rear` on the
    /// rear-vertex plane passes through the whole lens system.
    fn passes(&self, film_x: f64, rear: [f64; 2]) -> bool {
        let Some(last) = self.surfaces.last() else {
            return false;
        };
        let o = [film_x, 0.0, 0.0];
        match normalize([rear[0] - film_x, rear[1], last.z]) {
            Some(d) => trace_from_film(&self.surfaces, o, d, true).is_some(),
            None => false,
        }
    }

    /// A rigorous bound (half plane y ≥ 0) of the rear-plane points of any ray
    /// from film points `(r, 0, 0)`, r ∈ [r0, r1], that hits the rear element
    /// inside its aperture.
    fn rear_plane_box(&self, r0: f64, r1: f64) -> Option<Rect> {
        let rear = self.surfaces.last()?;
        let (lo, hi) = rear.z_range();
        let d = -rear.z;
        // The ray meets the rear surface at distance d_q ∈ [-hi, -lo] from the
        // film and crosses the vertex plane at p = p_film + (q - p_film) t,
        // t = d / d_q.
        let t_range = [d / -lo, d / -hi];
        let a = rear.aperture;
        let mut b = Rect {
            x0: f64::INFINITY,
            x1: f64::NEG_INFINITY,
            y0: 0.0,
            y1: 0.0,
        };
        for r in [r0, r1] {
            for t in t_range {
                for qx in [-a, a] {
                    let x = r + (qx - r) * t;
                    b.x0 = b.x0.min(x);
                    b.x1 = b.x1.max(x);
                }
                b.y1 = b.y1.max(a * t);
            }
        }
        let pad = 1e-9 * (1.0 + a);
        let b = Rect {
            x0: b.x0 - pad,
            x1: b.x1 + pad,
            y0: 0.0,
            y1: b.y1 + pad,
        };
        if b.x0.is_finite() && b.x1.is_finite() && b.y1.is_finite() && b.area() > 0.0 {
            Some(b)
        } else {
            None
        }
    }

    /// Bounding box of the grid points of `region` (sheared coordinates, see
    /// [`SegmentBound`]) that pass, for all `films`.
    fn sample_region(&self, region: &Rect, films: &[f64], r0: f64, slope: f64) -> Option<Rect> {
        let mut hull = None;
        let n = PUPIL_GRID as f64;
        for &fx in films {
            let shift = slope * (fx - r0);
            for iy in 0..PUPIL_GRID {
                let y = region.y0 + (iy as f64 + 0.5) / n * region.height();
                for ix in 0..PUPIL_GRID {
                    let x = region.x0 + (ix as f64 + 0.5) / n * region.width();
                    if self.passes(fx, [x + shift, y]) {
                        Rect::include(&mut hull, x, y);
                    }
                }
            }
        }
        hull
    }

    /// Which sides (−x, +x, +y) of `region` (sheared coordinates) still let
    /// light through for some of `films`; sides lying on `outer` are not tested.
    fn boundary_hits(
        &self,
        region: &Rect,
        outer: &Rect,
        films: &[f64],
        r0: f64,
        slope: f64,
    ) -> [bool; 3] {
        let n = 4 * PUPIL_GRID;
        let mut hits = [false; 3];
        for &fx in films {
            let shift = slope * (fx - r0);
            for i in 0..=n {
                let t = i as f64 / n as f64;
                let y = region.y0 + t * region.height();
                let x = region.x0 + t * region.width() + shift;
                if !hits[0] && region.x0 > outer.x0 && self.passes(fx, [region.x0 + shift, y]) {
                    hits[0] = true;
                }
                if !hits[1] && region.x1 < outer.x1 && self.passes(fx, [region.x1 + shift, y]) {
                    hits[1] = true;
                }
                if !hits[2] && region.y1 < outer.y1 && self.passes(fx, [x, region.y1]) {
                    hits[2] = true;
                }
            }
        }
        hits
    }

    /// x on the rear-vertex plane (y = 0) of the ray from `(film_x, 0, 0)`
    /// where that ray meets the limiting surface; `None` if it is blocked
    /// before.
    fn aim(&self, film_x: f64, x: f64) -> Option<f64> {
        let k = self.limiting_surface;
        let target = self.surfaces.get(k)?;
        let behind = self.surfaces.get(k + 1..)?;
        let rear_z = self.surfaces.last()?.z;
        let d = normalize([x - film_x, 0.0, rear_z])?;
        let (o, d) = trace_from_film(behind, [film_x, 0.0, 0.0], d, true)?;
        target.intersect(o, d).map(|(p, _)| p[0])
    }

    /// Bisection for a root of [`aim`](Self::aim) between `lo` (value `glo`)
    /// and `hi`.
    fn bisect_aim(&self, film_x: f64, mut lo: f64, mut glo: f64, mut hi: f64) -> Option<f64> {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo.min(hi) || mid >= lo.max(hi) {
                break;
            }
            let gm = self.aim(film_x, mid)?;
            if gm == 0.0 {
                return Some(mid);
            }
            if (gm < 0.0) == (glo < 0.0) {
                lo = mid;
                glo = gm;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// Rear-plane x (y = 0) of the ray from `(film_x, 0, 0)` through the centre
    /// of the limiting aperture (the chief ray), searched within `outer`.
    fn chief_x(&self, film_x: f64, outer: &Rect) -> Option<f64> {
        let mut previous: Option<(f64, f64)> = None;
        for j in 0..SEED_SCAN {
            let x = outer.x0 + (outer.x1 - outer.x0) * j as f64 / (SEED_SCAN - 1) as f64;
            let Some(g) = self.aim(film_x, x) else {
                previous = None;
                continue;
            };
            if g == 0.0 {
                return Some(x);
            }
            if let Some((xp, gp)) = previous {
                if gp * g < 0.0 {
                    return self.bisect_aim(film_x, xp, gp, x);
                }
            }
            previous = Some((x, g));
        }
        None
    }

    /// Looks for a rear-plane point on the x axis whose ray from `(film_x, 0, 0)`
    /// passes the lens system: grid points along the axis, then rays through
    /// the centre of the limiting aperture. Used when grid sampling misses a
    /// tiny pupil.
    fn find_seed(&self, film_x: f64, outer: &Rect) -> Option<f64> {
        let mut previous: Option<(f64, f64)> = None;
        for j in 0..SEED_SCAN {
            let x = outer.x0 + (outer.x1 - outer.x0) * j as f64 / (SEED_SCAN - 1) as f64;
            let Some(g) = self.aim(film_x, x) else {
                previous = None;
                continue;
            };
            if self.passes(film_x, [x, 0.0]) {
                return Some(x);
            }
            if let Some((xp, gp)) = previous {
                if gp * g <= 0.0 {
                    if let Some(root) = self.bisect_aim(film_x, xp, gp, x) {
                        if self.passes(film_x, [root, 0.0]) {
                            return Some(root);
                        }
                    }
                }
            }
            previous = Some((x, g));
        }
        None
    }

    /// Computes the exit-pupil bound of radial film segment `index`: a
    /// rectangle on the rear-vertex plane containing every point through which
    /// light reaches film points `(r, 0, 0)` of the segment (`None` if no light
    /// passes). The rectangle follows the chief ray across the segment
    /// ([`SegmentBound`]). Sampling starts on a rigorous bound of the rear
    /// element, is refined around the points that pass, and the result is
    /// grown until its border no longer passes light.
    fn bound_exit_pupil(&self, index: usize) -> Option<SegmentBound> {
        let n = PUPIL_SEGMENTS as f64;
        let r0 = self.film_half_diagonal * index as f64 / n;
        let r1 = self.film_half_diagonal * (index + 1) as f64 / n;
        let plain = self.rear_plane_box(r0, r1)?;
        let span = r1 - r0;
        let slope = match (self.chief_x(r0, &plain), self.chief_x(r1, &plain)) {
            (Some(a), Some(b)) if span > 0.0 => (b - a) / span,
            _ => 0.0,
        };
        let slope = if slope.is_finite() { slope } else { 0.0 };
        // The rigorous box in sheared coordinates.
        let outer = Rect {
            x0: plain.x0 - slope.max(0.0) * span,
            x1: plain.x1 - slope.min(0.0) * span,
            ..plain
        };
        let films: [f64; PUPIL_FILM_STEPS] =
            std::array::from_fn(|k| r0 + span * k as f64 / (PUPIL_FILM_STEPS - 1) as f64);

        let mut hull = self.sample_region(&outer, &films, r0, slope);
        if hull.is_none() {
            for &fx in &films {
                if let Some(x) = self.find_seed(fx, &plain) {
                    Rect::include(&mut hull, x - slope * (fx - r0), 0.0);
                }
            }
        }
        let mut hull = hull?;

        let mut region = outer;
        let g = PUPIL_GRID as f64;
        let mut level = 0;
        loop {
            let mut next = hull
                .expanded(region.width() / g, region.height() / g)
                .clipped(&region);
            next.y0 = 0.0;
            let done = next.area() >= 0.8 * region.area() || level >= PUPIL_MAX_LEVELS;
            region = next;
            if done {
                break;
            }
            level += 1;
            if let Some(h) = self.sample_region(&region, &films, r0, slope) {
                hull = hull.union(&h);
            }
        }

        let dense: [f64; 2 * PUPIL_FILM_STEPS - 1] =
            std::array::from_fn(|k| r0 + span * k as f64 / (2 * PUPIL_FILM_STEPS - 2) as f64);
        for _ in 0..PUPIL_GROW_STEPS {
            let hits = self.boundary_hits(&region, &outer, &dense, r0, slope);
            if !hits.iter().any(|&h| h) {
                break;
            }
            let gx = 0.25 * region.width() + 1e-6 * outer.width();
            let gy = 0.25 * region.height() + 1e-6 * outer.height();
            if hits[0] {
                region.x0 -= gx;
            }
            if hits[1] {
                region.x1 += gx;
            }
            if hits[2] {
                region.y1 += gy;
            }
            region = region.clipped(&outer);
        }

        let mut rect = Rect {
            x0: region.x0,
            x1: region.x1,
            y0: -region.y1,
            y1: region.y1,
        };
        if index == 0 {
            // Keep the central bound centred so that the film centre's central
            // sample is the optical axis.
            let m = rect.x0.abs().max(rect.x1.abs());
            rect.x0 = -m;
            rect.x1 = m;
        }
        (rect.area() > 0.0 && slope.is_finite()).then_some(SegmentBound { rect, r0, slope })
    }
}

/// For a ray that entered parallel to the axis at height `h` and left as
/// `(o, d)`: z of its axis crossing (focal point) and z where it is at height
/// `h` again (principal plane).
fn axis_crossings(o: V3, d: V3, h: f64) -> Option<(f64, f64)> {
    if d[0].is_nan() || d[0].abs() <= 1e-15 {
        return None;
    }
    let focal = o[2] - o[0] * d[2] / d[0];
    let principal = o[2] + (h - o[0]) * d[2] / d[0];
    (focal.is_finite() && principal.is_finite()).then_some((focal, principal))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An equiconvex singlet (n = 1.5, f ≈ 50 mm) without a stop.
    const BICONVEX: &str = "\
# equiconvex singlet
# radius  thickness  eta   diameter
  50.0    3.0        1.5   12.0
 -50.0    48.0       0     12.0
";

    /// The same singlet with a 10 mm aperture stop 2 mm in front of it.
    const BICONVEX_STOP: &str = "\
  0.0     2.0        0     10.0   # aperture stop
  50.0    3.0        1.5   12.0

 -50.0    48.0       1     12.0
";

    /// A made-up retrofocus wide angle (f ≈ 27 mm): negative meniscus,
    /// positive element, stop, negative element, positive element.
    const WIDE: &str = "\
# radius  thickness  eta    diameter
  40.0    2.0        1.6    40.0
  14.0   20.0        0      24.0
  40.0    5.0        1.7    20.0
 -40.0    3.0        0      20.0
   0.0    3.0        0      10.0   # stop
 -30.0    1.5        1.65   12.0
  60.0    1.0        0      14.0
  35.0    5.0        1.7    16.0
 -35.0   30.0        0      16.0
";

    const RES: [usize; 2] = [300, 200];
    const CENTRE: [f32; 2] = [150.0, 100.0];

    fn camera(table: &str, aperture_mm: f32, focus: f32) -> RealisticCamera {
        let elements = parse_lens_file(table).expect("lens table parses");
        RealisticCamera::new(elements, aperture_mm, focus, 35.0, RES, true).expect("camera builds")
    }

    type Ray = ([f32; 3], [f32; 3], f32);

    /// Rays from one raster position through an n×n grid of lens samples.
    fn rays(cam: &RealisticCamera, raster: [f32; 2], n: usize) -> Vec<Ray> {
        let mut out = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let u = [(i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32];
                out.extend(cam.generate_ray(raster, u));
            }
        }
        out
    }

    /// RMS radius of the rays' crossings of the camera-space plane z = `z`.
    fn spread_at(rays: &[Ray], z: f64) -> f64 {
        let pts: Vec<[f64; 2]> = rays
            .iter()
            .map(|(o, d, _)| {
                let t = (z - f64::from(o[2])) / f64::from(d[2]);
                [
                    f64::from(o[0]) + t * f64::from(d[0]),
                    f64::from(o[1]) + t * f64::from(d[1]),
                ]
            })
            .collect();
        let n = pts.len() as f64;
        let c = [
            pts.iter().map(|p| p[0]).sum::<f64>() / n,
            pts.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        let var = pts
            .iter()
            .map(|p| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2))
            .sum::<f64>()
            / n;
        var.sqrt()
    }

    fn assert_valid_ray(ray: &Ray) {
        let (o, d, w) = ray;
        assert!(o.iter().chain(d.iter()).all(|c| c.is_finite()), "{ray:?}");
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-5, "direction not unit: {ray:?}");
        assert!(d[2] > 0.0, "ray must go forward: {ray:?}");
        assert!(o[2] > 0.0, "origin must be in front of the film: {ray:?}");
        assert!(w.is_finite() && *w > 0.0, "bad weight: {ray:?}");
    }

    #[test]
    fn parses_table_in_metres() {
        let e = parse_lens_file(BICONVEX_STOP).unwrap();
        assert_eq!(e.len(), 3);
        assert_eq!(e[0].curvature_radius, 0.0);
        assert_eq!(e[0].eta, 1.0);
        assert!((e[0].aperture_radius - 0.005).abs() < 1e-9);
        assert!((e[1].curvature_radius - 0.05).abs() < 1e-9);
        assert!((e[1].thickness - 0.003).abs() < 1e-9);
        assert_eq!(e[1].eta, 1.5);
        assert!((e[1].aperture_radius - 0.006).abs() < 1e-9);
        assert!((e[2].curvature_radius + 0.05).abs() < 1e-9);
        assert!((e[2].thickness - 0.048).abs() < 1e-9);
        let crlf = parse_lens_file("\u{feff}# c\r\n 1 2 0 4\r\n\r\n-1 2 1.5 4 # x\r\n").unwrap();
        assert_eq!(crlf.len(), 2);
    }

    #[test]
    fn parse_errors_report_line_numbers() {
        let cases = [
            ("1 2 1.5 4\n# ok\n1 2 3\n", "line 3"),
            ("1 2 1.5 4 5\n", "line 1"),
            ("\n\n1 2 x 4\n", "line 3"),
            ("1 2 1.5 4\n1 nan 1 4\n", "line 2"),
            ("1 2 1.5 inf\n", "line 1"),
            ("1 -2 1.5 4\n", "line 1"),
            ("1 2 0.5 4\n", "line 1"),
            ("1 2 -1 4\n", "line 1"),
            ("1 2 1.5 0\n", "line 1"),
            ("1 2 1.5 4\n 7 # 1 2 3\n", "line 2"),
        ];
        for (text, line) in cases {
            let err = parse_lens_file(text).expect_err(text);
            assert!(err.contains(line), "{text:?}: {err}");
        }
        assert!(parse_lens_file("").is_err());
        assert!(parse_lens_file("# only a comment\n\n").is_err());
    }

    #[test]
    fn film_centre_ray_goes_along_the_axis() {
        for cam in [camera(BICONVEX, 10.0, 1.0), camera(WIDE, 10.0, 3.0)] {
            let (o, d, w) = cam.generate_ray(CENTRE, [0.5, 0.5]).expect("centre ray");
            assert!(o[0].abs() < 1e-9 && o[1].abs() < 1e-9, "{o:?}");
            assert!(d[0].abs() < 1e-7 && d[1].abs() < 1e-7 && (d[2] - 1.0).abs() < 1e-7);
            assert!(
                (w - 1.0).abs() < 1e-6,
                "simple weight at the centre is 1, got {w}"
            );
        }
    }

    #[test]
    fn singlet_focuses_at_the_focus_distance() {
        for (table, focus) in [
            (BICONVEX_STOP, 0.5f32),
            (BICONVEX_STOP, 1.0),
            (BICONVEX_STOP, 5.0),
        ] {
            let aperture_mm = 2.0;
            let cam = camera(table, aperture_mm, focus);
            for raster in [CENTRE, [160.0, 105.0]] {
                let r = rays(&cam, raster, 32);
                assert!(r.len() > 500, "too few rays: {}", r.len());
                let d = f64::from(focus);
                let at_focus = spread_at(&r, d);
                let aperture = f64::from(aperture_mm) * 1e-3;
                assert!(
                    at_focus < 0.05 * aperture,
                    "focus {focus}, raster {raster:?}: spread {at_focus} vs aperture {aperture}"
                );
                // On the axis (no field curvature), clearly worse in front of
                // and behind the focus plane.
                if raster == CENTRE {
                    assert!(spread_at(&r, 0.7 * d) > 3.0 * at_focus);
                    assert!(spread_at(&r, 1.5 * d) > 3.0 * at_focus);
                }
            }
        }
        // Without a stop, at full aperture (f/4) spherical aberration shows but
        // the rays still converge at the focus plane to a small fraction of
        // the 12 mm aperture.
        let cam = camera(BICONVEX, 10.0, 2.0);
        let r = rays(&cam, CENTRE, 32);
        let at_focus = spread_at(&r, 2.0);
        assert!(at_focus < 0.25 * 0.012, "{at_focus}");
        assert!(spread_at(&r, 4.0) > at_focus);
    }

    #[test]
    fn best_focus_approaches_focus_distance_for_small_apertures() {
        let focus = 1.0f32;
        let cam = camera(BICONVEX_STOP, 1.0, focus);
        let r = rays(&cam, CENTRE, 24);
        let (mut best_z, mut best) = (0.0, f64::INFINITY);
        for k in 0..=400 {
            let z = 0.8 + 0.4 * f64::from(k) / 400.0;
            let s = spread_at(&r, z);
            if s < best {
                (best_z, best) = (z, s);
            }
        }
        assert!((best_z - 1.0).abs() < 0.02, "best focus at {best_z}");
    }

    #[test]
    fn focus_thick_lens_behaviour() {
        let cam = camera(BICONVEX, 10.0, 1.0);
        let t = cam.elements().last().unwrap().thickness;
        // Idempotent: refocusing the focused lens keeps the film where it is.
        assert!((cam.focus_thick_lens(1.0) - t).abs() < 1e-7);
        // Nearer objects need a longer film distance; far ones tend to the
        // back focal distance (f ≈ 50.5 mm for this singlet).
        let near = cam.focus_thick_lens(0.3);
        let far = cam.focus_thick_lens(1e6);
        assert!(near > t && t > far, "{near} {t} {far}");
        assert!((far - 0.0495).abs() < 0.002, "back focal distance {far}");
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY, 0.1] {
            assert!(cam.focus_thick_lens(bad).is_nan(), "{bad}");
        }
    }

    #[test]
    fn tiny_aperture_still_produces_rays() {
        for aperture_mm in [1e-3f32, 1e-5] {
            let cam = camera(BICONVEX_STOP, aperture_mm, 1.0);
            assert!(cam.elements()[0].aperture_radius < 1e-6);
            for raster in [
                CENTRE,
                [0.0, 0.0],
                [299.0, 199.0],
                [300.0, 100.0],
                [75.0, 50.0],
            ] {
                let r = rays(&cam, raster, 100);
                // The bounds follow the tiny pupil, so most samples pass.
                assert!(
                    r.len() > 1000,
                    "{} of 10000 rays at {raster:?} with a {aperture_mm} mm stop",
                    r.len()
                );
                // Effectively a pinhole: all rays from one film point are parallel.
                let d0 = r[0].1;
                for ray in &r {
                    assert_valid_ray(ray);
                    let cos = d0[0] * ray.1[0] + d0[1] * ray.1[1] + d0[2] * ray.1[2];
                    assert!(cos > 1.0 - 1e-6, "{cos}");
                }
            }
        }
    }

    #[test]
    fn samples_outside_the_pupil_are_rejected() {
        let cam = camera(BICONVEX_STOP, 10.0, 1.0);
        for u in [[-0.1, 0.5], [0.5, 1.1], [f32::NAN, 0.5], [2.0, 2.0]] {
            assert!(cam.generate_ray(CENTRE, u).is_none(), "{u:?}");
        }
        for p in [[f32::NAN, 1.0], [f32::INFINITY, 1.0]] {
            assert!(cam.generate_ray(p, [0.5, 0.5]).is_none());
        }
        // The pupil is round, its bound square: the corners of the bound are
        // blocked by the stop, the centre passes.
        for u in [[0.0, 0.0], [1.0, 0.0], [0.02, 0.98], [1.0, 1.0]] {
            assert!(cam.generate_ray(CENTRE, u).is_none(), "{u:?}");
        }
        assert!(cam.generate_ray(CENTRE, [0.5, 0.5]).is_some());
        // A fraction of the bound close to π/4 passes at the centre.
        let passed = rays(&cam, CENTRE, 50).len() as f64 / 2500.0;
        assert!(passed > 0.6 && passed < 0.8, "{passed}");
    }

    #[test]
    fn exit_pupil_bounds_are_conservative() {
        for (table, aperture, focus) in [(BICONVEX_STOP, 10.0, 1.0), (WIDE, 10.0, 3.0)] {
            let cam = camera(table, aperture, focus);
            let h = cam.film_half_diagonal;
            for segment in [0usize, 5, 31, 50, 63] {
                let n = PUPIL_SEGMENTS as f64;
                for frac in [0.13, 0.61, 0.97] {
                    let r = h * (segment as f64 + frac) / n;
                    let bound = cam.pupil_bound_at(r).expect("light passes");
                    let outer = cam.rear_plane_box(r, r).unwrap();
                    let m = 200;
                    for i in 0..=m {
                        for j in 0..=m {
                            let x = outer.x0 + outer.width() * f64::from(i) / f64::from(m);
                            let y = outer.y1 * (2.0 * f64::from(j) / f64::from(m) - 1.0);
                            let inside =
                                x >= bound.x0 && x <= bound.x1 && y >= bound.y0 && y <= bound.y1;
                            if !inside {
                                assert!(
                                    !cam.passes(r, [x, y]),
                                    "segment {segment}, r {r}: ({x}, {y}) passes outside {bound:?}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn wide_angle_lens_covers_the_whole_film() {
        let cam = camera(WIDE, 10.0, 3.0);
        let mut corner = 0.0f32;
        for iy in 0..=10 {
            for ix in 0..=12 {
                let raster = [300.0 * ix as f32 / 12.0, 200.0 * iy as f32 / 10.0];
                let r = rays(&cam, raster, 12);
                assert!(!r.is_empty(), "no ray at {raster:?}");
                r.iter().for_each(assert_valid_ray);
                if ix == 0 && iy == 0 {
                    corner = r[0].2;
                    // Top-left of the image looks left and up.
                    assert!(r[0].1[0] < -0.3 && r[0].1[1] > 0.2, "{:?}", r[0]);
                }
            }
        }
        // cos⁴ fall-off (and pupil shrinkage) towards the corners.
        assert!(corner < 0.9, "{corner}");
        // The field of view is wide: the corner chief ray is > 30° off axis.
        let (_, d, _) = cam.generate_ray([0.0, 0.0], [0.5, 0.5]).unwrap();
        assert!(d[2] < 30f32.to_radians().cos(), "{d:?}");
    }

    #[test]
    fn image_orientation_and_film_extent() {
        let cam = camera(BICONVEX, 10.0, 1.0);
        let [w, h] = cam.film_size();
        assert!((w - 0.035 / (1.0f32 + (2.0f32 / 3.0).powi(2)).sqrt()).abs() < 1e-7);
        assert!((h / w - 2.0 / 3.0).abs() < 1e-6);
        // Raster right → scene right (+x); raster down → scene down (−y).
        let (_, right, _) = cam.generate_ray([250.0, 100.0], [0.5, 0.5]).unwrap();
        let (_, down, _) = cam.generate_ray([150.0, 180.0], [0.5, 0.5]).unwrap();
        assert!(right[0] > 0.05 && right[1].abs() < 1e-6, "{right:?}");
        assert!(down[1] < -0.05 && down[0].abs() < 1e-6, "{down:?}");
    }

    #[test]
    fn weighting_modes() {
        let simple = camera(WIDE, 10.0, 3.0);
        let elements = parse_lens_file(WIDE).unwrap();
        let full = RealisticCamera::new(elements, 10.0, 3.0, 35.0, RES, false).unwrap();
        let rear = f64::from(full.elements().last().unwrap().thickness);
        let ratio = (simple.reference_area / (rear * rear)) as f32;
        for raster in [CENTRE, [10.0, 20.0], [280.0, 150.0]] {
            let (_, _, ws) = simple.generate_ray(raster, [0.5, 0.5]).unwrap();
            let (_, _, wf) = full.generate_ray(raster, [0.5, 0.5]).unwrap();
            assert!((wf / ws - ratio).abs() < 1e-4 * ratio, "{wf} {ws} {ratio}");
        }
    }

    #[test]
    fn refraction_and_total_internal_reflection() {
        let n = [0.0, 0.0, -1.0];
        // Normal incidence is undeviated.
        let d = refract([0.0, 0.0, 1.0], n, 1.0 / 1.5).unwrap();
        assert!((d[2] - 1.0).abs() < 1e-12);
        // Snell's law: sin θt = sin θi / 1.5.
        let s = 0.5f64;
        let d = refract([s, 0.0, (1.0 - s * s).sqrt()], n, 1.0 / 1.5).unwrap();
        assert!((d[0] - s / 1.5).abs() < 1e-12);
        // Glass to air beyond the critical angle (41.8° for 1.5) reflects totally.
        let s = 0.8f64;
        assert!(refract([s, 0.0, (1.0 - s * s).sqrt()], n, 1.5).is_none());
    }

    #[test]
    fn planar_glass_is_not_the_stop() {
        // A 5 mm glass plate in front of the singlet: its planar faces refract
        // and are not affected by the aperture diameter.
        let table = format!("0 5 1.5 20\n0 2 0 20\n{BICONVEX}");
        let cam = camera(&table, 1.0, 1.0);
        assert!((cam.elements()[0].aperture_radius - 0.01).abs() < 1e-9);
        assert!((cam.elements()[1].aperture_radius - 0.01).abs() < 1e-9);
        let r = rays(&cam, CENTRE, 16);
        assert!(!r.is_empty());
        assert!(spread_at(&r, 1.0) < 0.3 * 0.012);
    }

    #[test]
    fn stop_diameter_is_clamped_to_the_table() {
        let cam = camera(BICONVEX_STOP, 50.0, 1.0);
        assert!((cam.elements()[0].aperture_radius - 0.005).abs() < 1e-9);
        let cam = camera(BICONVEX_STOP, 4.0, 1.0);
        assert!((cam.elements()[0].aperture_radius - 0.002).abs() < 1e-9);
    }

    #[test]
    fn invalid_cameras_are_errors() {
        let e = parse_lens_file(BICONVEX).unwrap();
        let new = |el: Vec<LensElement>, ap: f32, focus: f32, diag: f32, res: [usize; 2]| {
            RealisticCamera::new(el, ap, focus, diag, res, true)
        };
        assert!(new(Vec::new(), 1.0, 1.0, 35.0, RES).is_err());
        assert!(new(e.clone(), 0.0, 1.0, 35.0, RES).is_err());
        assert!(new(e.clone(), f32::NAN, 1.0, 35.0, RES).is_err());
        assert!(new(e.clone(), 1.0, -1.0, 35.0, RES).is_err());
        assert!(new(e.clone(), 1.0, f32::INFINITY, 35.0, RES).is_err());
        assert!(new(e.clone(), 1.0, 1.0, 0.0, RES).is_err());
        assert!(new(e.clone(), 1.0, 1.0, 35.0, [0, 10]).is_err());
        // Closer than the minimum focus distance (about 4 f).
        assert!(new(e.clone(), 1.0, 0.1, 35.0, RES).is_err());
        let mut bad = e.clone();
        bad[0].eta = f32::NAN;
        assert!(new(bad, 1.0, 1.0, 35.0, RES).is_err());
        let mut bad = e.clone();
        bad[1].aperture_radius = 0.0;
        assert!(new(bad, 1.0, 1.0, 35.0, RES).is_err());
        // A biconcave lens cannot form a real image.
        let diverging = parse_lens_file("-50 3 1.5 12\n50 40 0 12\n").unwrap();
        assert!(new(diverging, 1.0, 1.0, 35.0, RES).is_err());
        // Only planar interfaces: no optical power.
        let flat = parse_lens_file("0 3 1.5 12\n0 40 0 12\n").unwrap();
        assert!(new(flat, 1.0, 1.0, 35.0, RES).is_err());
        // A lens whose stop is entirely blocked by a tiny field aperture is fine
        // as long as light reaches the centre; one without any light is not.
        let blocked = parse_lens_file("50 3 1.5 12\n-50 48 0 12\n").unwrap();
        assert!(new(blocked, 1.0, 1.0, 35.0, [1, 1]).is_ok());
    }

    #[test]
    fn hostile_inputs_do_not_panic() {
        let cam = camera(WIDE, 10.0, 3.0);
        for p in [
            [-1e30, 5.0],
            [1e30, 1e30],
            [f32::MAX, f32::MIN],
            [-0.0, 0.0],
            [1e6, -1e6],
        ] {
            for u in [[0.0, 0.0], [1.0, 1.0], [0.5, 0.5], [0.3, 0.9]] {
                if let Some(ray) = cam.generate_ray(p, u) {
                    let (o, d, w) = ray;
                    assert!(o.iter().chain(d.iter()).all(|c| c.is_finite()) && w.is_finite());
                }
            }
        }
        // Strange but well-formed tables either build or return an error.
        let tables = [
            "1 0 1.5 4\n",
            "0.1 0 1.5 4\n-0.1 0 1 4\n",
            "10 1 1.5 100\n-10 1 1 100\n",
            "50 3 100 12\n-50 48 0 12\n",
            "1e-30 1 1.5 1\n-1e-30 1 1 1\n",
            "1e30 1 1.5 1\n-1e30 1 1 1\n",
            "50 0 1.5 12\n0 0 0 1\n-50 0 0 12\n",
        ];
        for t in tables {
            let e = parse_lens_file(t).unwrap();
            if let Ok(cam) = RealisticCamera::new(e, 1.0, 1.0, 35.0, [64, 64], false) {
                for u in [[0.5, 0.5], [0.1, 0.7]] {
                    let _ = cam.generate_ray([3.0, 60.0], u);
                    let _ = cam.generate_ray([32.0, 32.0], u);
                }
            }
        }
    }
}
