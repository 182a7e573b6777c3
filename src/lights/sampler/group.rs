//! The pieces of one flat emitter chosen as one light. A quad area light is two triangles,
//! two lights to pbrt-v3; their bounds are the same box (for an axis-aligned quad, exactly:
//! each triangle's box is the quad's), so their importance at a point hardly differs and
//! the light sampler would spend a choice weighing one against the other. Adjacent coplanar
//! triangles of one mesh with the same emission (at most [`GROUP_MAX`]) form a *group*: the
//! light sampler chooses among groups by their importance, and a member by its area, with
//! what is left of the same random number. The probability of a light is its group's times
//! its share of the group's area; the estimator stays unbiased whatever the grouping.

use super::LightBounds;
use crate::accel::Geometry;
use crate::geometry::{Bounds3, Vec3};
use crate::lights::{AreaShape, Light};
use crate::spectrum::Rgb;

/// Most triangles in a group: a quad, or a small fan of adjacent ones (a large flat
/// emitter of many triangles keeps its pieces apart, so that the importance tells near ones
/// from far ones).
pub(super) const GROUP_MAX: usize = 4;

/// Every light's group (lights in no group of several are a group of one).
#[derive(Clone, Debug)]
pub struct Groups {
    /// for every light: its group and its share of the group's area (1 alone)
    of: Vec<(u32, f32)>,
    /// the lights of every group, group by group
    members: Vec<u32>,
    /// the running sum of the shares at the end of every member (1 at a group's last)
    cdf: Vec<f32>,
    /// group `g`'s members are `members[start[g]..start[g + 1]]`
    start: Vec<u32>,
}

/// A group being gathered: its first piece (whose mesh, emission and plane the others
/// share), its box and vertex indices.
struct Open {
    first: Piece,
    origin: Vec3,
    bounds: Bounds3,
    vertices: Vec<usize>,
    lights: Vec<(u32, f32)>,
}

/// A light that may join a group: a triangle with one oriented normal, some area and
/// emission.
#[derive(Clone, Copy)]
struct Piece {
    mesh: u32,
    tri: u32,
    normal: Vec3,
    l: Rgb,
    two_sided: bool,
    area: f32,
}

impl Piece {
    fn of(light: &Light) -> Option<Piece> {
        match *light {
            Light::Area {
                shape:
                    AreaShape::Triangle {
                        mesh,
                        tri,
                        normal: Some(normal),
                    },
                l,
                two_sided,
                area,
            } if area > 0.0 && area.is_finite() && l.max_component() > 0.0 => Some(Piece {
                mesh,
                tri,
                normal,
                l,
                two_sided,
                area,
            }),
            _ => None,
        }
    }
}

impl Open {
    /// Whether `c` may join: the same mesh and emission, room left, a shared vertex, and its
    /// corners on the group's plane.
    fn admits(&self, geo: &Geometry, c: &Piece) -> bool {
        let f = &self.first;
        if c.mesh != f.mesh
            || c.l != f.l
            || c.two_sided != f.two_sided
            || self.lights.len() >= GROUP_MAX
            || c.normal.dot(f.normal) < 1.0 - 1e-5
        {
            return false;
        }
        let m = &geo.meshes[c.mesh as usize];
        if !m
            .tri(c.tri as usize)
            .iter()
            .any(|v| self.vertices.contains(v))
        {
            return false;
        }
        let ps = m.positions(c.tri as usize);
        let b = ps.iter().fold(self.bounds, |b, &p| b.union_point(p));
        let tolerance = 1e-5 * b.diagonal().length();
        ps.iter()
            .all(|&p| f.normal.dot(p - self.origin).abs() <= tolerance)
    }

    fn add(&mut self, geo: &Geometry, light: u32, c: &Piece) {
        let m = &geo.meshes[c.mesh as usize];
        self.vertices.extend(m.tri(c.tri as usize));
        for p in m.positions(c.tri as usize) {
            self.bounds = self.bounds.union_point(p);
        }
        self.lights.push((light, c.area));
    }

    fn start(geo: &Geometry, light: u32, c: &Piece) -> Open {
        let origin = geo.meshes[c.mesh as usize].positions(c.tri as usize)[0];
        let mut open = Open {
            first: *c,
            origin,
            bounds: Bounds3::point(origin),
            vertices: Vec::new(),
            lights: Vec::new(),
        };
        open.add(geo, light, c);
        open
    }
}

impl Groups {
    /// The groups of `lights` (in the lights' order: a group gathers consecutive lights),
    /// or None when every light would be alone.
    pub fn find(lights: &[Light], geo: &Geometry) -> Option<Groups> {
        let mut groups = Groups {
            of: vec![(0, 1.0); lights.len()],
            members: Vec::with_capacity(lights.len()),
            cdf: Vec::with_capacity(lights.len()),
            start: vec![0],
        };
        let mut open: Option<Open> = None;
        for (i, light) in lights.iter().enumerate() {
            let piece = Piece::of(light);
            if let (Some(o), Some(c)) = (&mut open, &piece) {
                if o.admits(geo, c) {
                    o.add(geo, i as u32, c);
                    continue;
                }
            }
            if let Some(o) = open.take() {
                groups.close(&o.lights);
            }
            match &piece {
                Some(c) => open = Some(Open::start(geo, i as u32, c)),
                None => groups.close(&[(i as u32, 1.0)]),
            }
        }
        if let Some(o) = open.take() {
            groups.close(&o.lights);
        }
        (groups.len() < lights.len()).then_some(groups)
    }

    /// Appends a group of (light, area).
    fn close(&mut self, lights: &[(u32, f32)]) {
        let g = self.len() as u32;
        let total: f32 = lights.iter().map(|&(_, a)| a).sum();
        let mut acc = 0.0;
        for (k, &(light, area)) in lights.iter().enumerate() {
            let share = if lights.len() == 1 { 1.0 } else { area / total };
            acc += share;
            self.of[light as usize] = (g, share);
            self.members.push(light);
            self.cdf.push(if k + 1 == lights.len() { 1.0 } else { acc });
        }
        self.start.push(self.members.len() as u32);
    }

    /// Number of groups.
    pub fn len(&self) -> usize {
        self.start.len() - 1
    }

    /// Whether there are no groups (no lights).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The lights of group `g`.
    pub fn members(&self, g: usize) -> &[u32] {
        &self.members[self.start[g] as usize..self.start[g + 1] as usize]
    }

    /// Each group's bounds: its lights' together.
    pub fn bounds(&self, lights: &[Option<LightBounds>]) -> Vec<Option<LightBounds>> {
        (0..self.len())
            .map(|g| {
                let mut it = self.members(g).iter().map(|&l| lights[l as usize]);
                let first = it.next().flatten();
                it.fold(first, |acc, b| match (acc, b) {
                    (Some(a), Some(b)) => Some(a.union(&b)),
                    _ => None,
                })
            })
            .collect()
    }

    /// Each group's sum of `values` (one per light).
    pub fn sums(&self, values: &[f32]) -> Vec<f32> {
        (0..self.len())
            .map(|g| self.members(g).iter().map(|&l| values[l as usize]).sum())
            .collect()
    }

    /// Light `light`'s group and its share of it.
    #[inline]
    pub fn of(&self, light: usize) -> Option<(usize, f32)> {
        self.of.get(light).map(|&(g, s)| (g as usize, s))
    }

    /// The member of group `g` that `u ∈ [0, 1)` chooses in proportion to area, and its
    /// share (as [`Self::of`] gives it).
    #[inline]
    pub fn member(&self, g: usize, u: f32) -> (usize, f32) {
        let (a, b) = (self.start[g] as usize, self.start[g + 1] as usize);
        let mut k = a;
        while k + 1 < b && u >= self.cdf[k] {
            k += 1;
        }
        let light = self.members[k] as usize;
        (light, self.of[light].1)
    }
}
