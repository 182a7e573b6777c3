//! Transforms that move during the shutter interval, as pbrt-v3 animates them: the start and
//! end matrices are each decomposed into a translation T, a rotation R (a quaternion) and a
//! remaining scale/shear S (M = T R S, R from the polar decomposition of M's linear part),
//! and a time t between the two keyframe times interpolates T and S linearly and R by
//! spherical linear interpolation along the shorter arc. Before the start time the start
//! transform holds, after the end time the end one.

use super::transform::{invert, Mat4, Transform};
use super::{Bounds3, Vec3};

/// A unit quaternion (x, y, z, w).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Quat([f64; 4]);

impl Quat {
    fn dot(&self, o: &Quat) -> f64 {
        (0..4).map(|i| self.0[i] * o.0[i]).sum()
    }

    fn neg(&self) -> Quat {
        Quat(self.0.map(|v| -v))
    }

    fn normalized(&self) -> Quat {
        let l = self.dot(self).sqrt();
        if l > 0.0 {
            Quat(self.0.map(|v| v / l))
        } else {
            Quat([0.0, 0.0, 0.0, 1.0])
        }
    }

    /// The rotation of an orthonormal 3×3 matrix (upper left of `m`).
    fn from_matrix(m: &Mat4) -> Quat {
        let trace = m[0][0] + m[1][1] + m[2][2];
        let q = if trace > 0.0 {
            let s = (trace + 1.0).sqrt();
            let w = s / 2.0;
            let s = 0.5 / s;
            [
                (m[2][1] - m[1][2]) * s,
                (m[0][2] - m[2][0]) * s,
                (m[1][0] - m[0][1]) * s,
                w,
            ]
        } else {
            // The largest diagonal element decides which component is computed first.
            let i = if m[1][1] > m[0][0] {
                if m[2][2] > m[1][1] {
                    2
                } else {
                    1
                }
            } else if m[2][2] > m[0][0] {
                2
            } else {
                0
            };
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            let mut s = ((m[i][i] - (m[j][j] + m[k][k])) + 1.0).sqrt();
            let mut q = [0.0; 4];
            q[i] = s * 0.5;
            if s != 0.0 {
                s = 0.5 / s;
            }
            q[3] = (m[k][j] - m[j][k]) * s;
            q[j] = (m[j][i] + m[i][j]) * s;
            q[k] = (m[k][i] + m[i][k]) * s;
            q
        };
        Quat(q).normalized()
    }

    /// The rotation matrix (a 4×4 with no translation).
    fn to_matrix(self) -> Mat4 {
        let [x, y, z, w] = self.0;
        [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - z * w),
                2.0 * (x * z + y * w),
                0.0,
            ],
            [
                2.0 * (x * y + z * w),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - x * w),
                0.0,
            ],
            [
                2.0 * (x * z - y * w),
                2.0 * (y * z + x * w),
                1.0 - 2.0 * (x * x + y * y),
                0.0,
            ],
            [0.0, 0.0, 0.0, 1.0],
        ]
    }

    /// Spherical linear interpolation (linear and renormalised for nearly equal rotations).
    fn slerp(t: f64, a: &Quat, b: &Quat) -> Quat {
        let c = a.dot(b);
        if c > 0.9995 {
            return Quat([0, 1, 2, 3].map(|i| (1.0 - t) * a.0[i] + t * b.0[i])).normalized();
        }
        let theta = c.clamp(-1.0, 1.0).acos();
        let thetap = theta * t;
        // The part of b orthogonal to a.
        let perp = Quat([0, 1, 2, 3].map(|i| b.0[i] - a.0[i] * c)).normalized();
        let (s, co) = thetap.sin_cos();
        Quat([0, 1, 2, 3].map(|i| a.0[i] * co + perp.0[i] * s))
    }
}

fn mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut r = [[0.0; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// One keyframe split as M = T R S.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Decomposed {
    t: [f64; 3],
    r: Quat,
    s: Mat4,
}

/// Splits an affine matrix into translation, rotation and scale (pbrt-v3's method: the
/// rotation is the limit of averaging the linear part with its inverse transpose).
fn decompose(m: &Mat4) -> Decomposed {
    let t = [m[0][3], m[1][3], m[2][3]];
    let mut lin = *m;
    for row in lin.iter_mut().take(3) {
        row[3] = 0.0;
    }
    lin[3] = [0.0, 0.0, 0.0, 1.0];
    let mut r = lin;
    for _ in 0..100 {
        let Some(inv) = invert(&r) else { break };
        let mut next = [[0.0; 4]; 4];
        let mut norm = 0.0f64;
        for i in 0..4 {
            for j in 0..4 {
                // Average with the inverse transpose.
                next[i][j] = 0.5 * (r[i][j] + inv[j][i]);
            }
        }
        for i in 0..3 {
            let d: f64 = (0..3).map(|j| (r[i][j] - next[i][j]).abs()).sum();
            norm = norm.max(d);
        }
        r = next;
        if norm <= 1e-4 {
            break;
        }
    }
    let q = Quat::from_matrix(&r);
    let s = match invert(&q.to_matrix()) {
        Some(rinv) => mul(&rinv, &lin),
        None => lin,
    };
    Decomposed { t, r: q, s }
}

/// A transform keyed at two times (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct AnimatedTransform {
    start: Transform,
    end: Transform,
    start_time: f32,
    end_time: f32,
    keys: [Decomposed; 2],
}

impl AnimatedTransform {
    /// `start` at `start_time`, `end` at `end_time`.
    pub fn new(start: Transform, start_time: f32, end: Transform, end_time: f32) -> Self {
        let k0 = decompose(&start.m);
        let mut k1 = decompose(&end.m);
        if k0.r.dot(&k1.r) < 0.0 {
            k1.r = k1.r.neg();
        }
        AnimatedTransform {
            start,
            end,
            start_time,
            end_time,
            keys: [k0, k1],
        }
    }

    /// True when the two keyframes differ.
    pub fn is_animated(&self) -> bool {
        self.start != self.end
    }

    /// The transform at `time`.
    pub fn at(&self, time: f32) -> Transform {
        if !self.is_animated() || time <= self.start_time || self.end_time <= self.start_time {
            return self.start;
        }
        if time >= self.end_time {
            return self.end;
        }
        let dt = ((time - self.start_time) / (self.end_time - self.start_time)) as f64;
        let [a, b] = &self.keys;
        let lerp = |x: f64, y: f64| (1.0 - dt) * x + dt * y;
        let r = Quat::slerp(dt, &a.r, &b.r).to_matrix();
        let mut s = [[0.0; 4]; 4];
        for (i, row) in s.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = lerp(a.s[i][j], b.s[i][j]);
            }
        }
        let mut m = mul(&r, &s);
        for (i, row) in m.iter_mut().take(3).enumerate() {
            row[3] = lerp(a.t[i], b.t[i]);
        }
        Transform::from_matrix(m).unwrap_or(self.start)
    }

    /// A box containing `b` transformed at every time of the motion: the boxes of `b`'s
    /// corners at 129 times, grown by the longest step any corner makes between two of
    /// those times (a corner's path between two sample times stays within half a step's
    /// arc of its ends, and the arcs of the sampled motions are close to their chords).
    pub fn motion_bounds(&self, b: &Bounds3) -> Bounds3 {
        if !self.is_animated() {
            return self.start.bounds(b);
        }
        let n = 128;
        let corners: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { b.min.x } else { b.max.x },
                    if i & 2 == 0 { b.min.y } else { b.max.y },
                    if i & 4 == 0 { b.min.z } else { b.max.z },
                )
            })
            .collect();
        let mut out = Bounds3::EMPTY;
        let mut prev: Option<Vec<Vec3>> = None;
        let mut step = 0.0f32;
        for k in 0..=n {
            let t = self.start_time + (self.end_time - self.start_time) * k as f32 / n as f32;
            let m = self.at(t);
            let now: Vec<Vec3> = corners.iter().map(|c| m.point(*c)).collect();
            for (i, p) in now.iter().enumerate() {
                out = out.union_point(*p);
                if let Some(pr) = &prev {
                    step = step.max(pr[i].distance(*p));
                }
            }
            prev = Some(now);
        }
        let pad = Vec3::splat(0.75 * step);
        Bounds3::new(out.min - pad, out.max + pad)
    }

    /// The keyframe times.
    pub fn times(&self) -> (f32, f32) {
        (self.start_time, self.end_time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::vec3;

    fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
        (a - b).length() <= tol
    }

    #[test]
    fn translation_interpolates_linearly_and_clamps() {
        let a = AnimatedTransform::new(
            Transform::IDENTITY,
            0.0,
            Transform::translate(vec3(2.0, 0.0, -4.0)),
            1.0,
        );
        assert!(close(
            a.at(0.25).point(Vec3::ZERO),
            vec3(0.5, 0.0, -1.0),
            1e-6
        ));
        assert!(close(a.at(-1.0).point(Vec3::ZERO), Vec3::ZERO, 1e-6));
        assert!(close(
            a.at(3.0).point(Vec3::ZERO),
            vec3(2.0, 0.0, -4.0),
            1e-6
        ));
    }

    #[test]
    fn rotation_interpolates_along_the_arc() {
        // 0° to 90° about z: at t = 1/3 the x axis has turned by 30°, keeping its length.
        let r90 = Transform::rotate(90.0, [0.0, 0.0, 1.0]).unwrap();
        let a = AnimatedTransform::new(Transform::IDENTITY, 0.0, r90, 1.0);
        let x = a.at(1.0 / 3.0).point(vec3(1.0, 0.0, 0.0));
        let want = vec3(30f32.to_radians().cos(), 30f32.to_radians().sin(), 0.0);
        assert!(close(x, want, 1e-5), "{x:?}");
        // Rotation with scale and translation: each part is interpolated separately.
        let m1 = Transform::translate(vec3(0.0, 0.0, 2.0))
            * r90
            * Transform::scale(3.0, 3.0, 3.0).unwrap();
        let a = AnimatedTransform::new(Transform::IDENTITY, 0.0, m1, 2.0);
        let p = a.at(1.0).point(vec3(1.0, 0.0, 0.0));
        let want = vec3(45f32.to_radians().cos(), 45f32.to_radians().sin(), 0.0) * 2.0
            + vec3(0.0, 0.0, 1.0);
        assert!(close(p, want, 1e-4), "{p:?} vs {want:?}");
        // The keyframes themselves come back exactly.
        assert!(close(
            a.at(2.0).point(vec3(1.0, 2.0, 3.0)),
            m1.point(vec3(1.0, 2.0, 3.0)),
            1e-5
        ));
    }

    #[test]
    fn shortest_arc_between_rotations() {
        // 350° about z is −10°: halfway is −5°, not 175°.
        let a = AnimatedTransform::new(
            Transform::IDENTITY,
            0.0,
            Transform::rotate(350.0, [0.0, 0.0, 1.0]).unwrap(),
            1.0,
        );
        let x = a.at(0.5).point(vec3(1.0, 0.0, 0.0));
        assert!(close(
            x,
            vec3(5f32.to_radians().cos(), -(5f32.to_radians().sin()), 0.0),
            1e-5
        ));
    }

    #[test]
    fn motion_bounds_contain_the_moving_box() {
        let m1 = Transform::translate(vec3(1.0, 2.0, 0.0))
            * Transform::rotate(170.0, [0.3, 1.0, 0.2]).unwrap();
        let a = AnimatedTransform::new(Transform::IDENTITY, 0.0, m1, 1.0);
        let b = Bounds3::new(vec3(-1.0, -0.5, -0.2), vec3(1.0, 0.5, 0.2));
        let mb = a.motion_bounds(&b);
        for k in 0..=1000 {
            let m = a.at(k as f32 / 1000.0);
            for i in 0..8 {
                let c = vec3(
                    if i & 1 == 0 { b.min.x } else { b.max.x },
                    if i & 2 == 0 { b.min.y } else { b.max.y },
                    if i & 4 == 0 { b.min.z } else { b.max.z },
                );
                let p = m.point(c);
                assert!(
                    mb.inside(p),
                    "{p:?} outside {mb:?} at t = {}",
                    k as f32 / 1000.0
                );
            }
        }
    }
}
