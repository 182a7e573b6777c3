//! 4×4 affine/projective transforms with their inverses, in pbrt's conventions
//! (column vectors, `Translate` fills the last column, `Rotate` is right-handed about its axis).

use super::{gamma, vec3, Bounds3, Ray, Vec3};
use std::ops::Mul;

/// A row-major 4×4 matrix of `f64`.
pub type Mat4 = [[f64; 4]; 4];

const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// A transform and its inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// The matrix.
    pub m: Mat4,
    /// Its inverse.
    pub m_inv: Mat4,
}

impl Default for Transform {
    fn default() -> Self {
        Transform::IDENTITY
    }
}

fn mat_mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut r = [[0.0; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

fn transpose(a: &Mat4) -> Mat4 {
    let mut r = [[0.0; 4]; 4];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[j][i];
        }
    }
    r
}

/// Inverse by Gauss–Jordan elimination with full pivoting; `None` when singular.
pub fn invert(m: &Mat4) -> Option<Mat4> {
    let mut a = *m;
    let mut inv = IDENTITY;
    for col in 0..4 {
        // Partial pivoting on the column.
        let mut piv = col;
        let mut best = a[col][col].abs();
        for (r, row) in a.iter().enumerate().skip(col + 1) {
            if row[col].abs() > best {
                best = row[col].abs();
                piv = r;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return None;
        }
        a.swap(col, piv);
        inv.swap(col, piv);
        let d = 1.0 / a[col][col];
        for j in 0..4 {
            a[col][j] *= d;
            inv[col][j] *= d;
        }
        for r in 0..4 {
            if r != col {
                let f = a[r][col];
                if f != 0.0 {
                    for j in 0..4 {
                        a[r][j] -= f * a[col][j];
                        inv[r][j] -= f * inv[col][j];
                    }
                }
            }
        }
    }
    if inv.iter().flatten().all(|v| v.is_finite()) {
        Some(inv)
    } else {
        None
    }
}

impl Transform {
    /// The identity.
    pub const IDENTITY: Transform = Transform {
        m: IDENTITY,
        m_inv: IDENTITY,
    };

    /// From a matrix; `None` if it is singular.
    pub fn from_matrix(m: Mat4) -> Option<Transform> {
        invert(&m).map(|m_inv| Transform { m, m_inv })
    }

    /// From a matrix and a known inverse.
    pub fn from_pair(m: Mat4, m_inv: Mat4) -> Transform {
        Transform { m, m_inv }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Transform {
        Transform {
            m: self.m_inv,
            m_inv: self.m,
        }
    }

    /// True for the identity.
    pub fn is_identity(&self) -> bool {
        self.m == IDENTITY
    }

    /// Translation by `d`.
    pub fn translate(d: Vec3) -> Transform {
        let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
        Transform {
            m: [
                [1.0, 0.0, 0.0, x],
                [0.0, 1.0, 0.0, y],
                [0.0, 0.0, 1.0, z],
                [0.0, 0.0, 0.0, 1.0],
            ],
            m_inv: [
                [1.0, 0.0, 0.0, -x],
                [0.0, 1.0, 0.0, -y],
                [0.0, 0.0, 1.0, -z],
                [0.0, 0.0, 0.0, 1.0],
            ],
        }
    }

    /// Non-uniform scale; `None` if a factor is zero.
    pub fn scale(x: f64, y: f64, z: f64) -> Option<Transform> {
        if x == 0.0 || y == 0.0 || z == 0.0 {
            return None;
        }
        Some(Transform {
            m: [
                [x, 0.0, 0.0, 0.0],
                [0.0, y, 0.0, 0.0],
                [0.0, 0.0, z, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ],
            m_inv: [
                [1.0 / x, 0.0, 0.0, 0.0],
                [0.0, 1.0 / y, 0.0, 0.0],
                [0.0, 0.0, 1.0 / z, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ],
        })
    }

    /// Rotation by `theta_deg` degrees about `axis` (need not be unit; `None` if zero).
    pub fn rotate(theta_deg: f64, axis: [f64; 3]) -> Option<Transform> {
        let len = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        if len == 0.0 || !len.is_finite() {
            return None;
        }
        let (ax, ay, az) = (axis[0] / len, axis[1] / len, axis[2] / len);
        let (s, c) = theta_deg.to_radians().sin_cos();
        let mut m = IDENTITY;
        m[0][0] = ax * ax + (1.0 - ax * ax) * c;
        m[0][1] = ax * ay * (1.0 - c) - az * s;
        m[0][2] = ax * az * (1.0 - c) + ay * s;
        m[1][0] = ax * ay * (1.0 - c) + az * s;
        m[1][1] = ay * ay + (1.0 - ay * ay) * c;
        m[1][2] = ay * az * (1.0 - c) - ax * s;
        m[2][0] = ax * az * (1.0 - c) - ay * s;
        m[2][1] = ay * az * (1.0 - c) + ax * s;
        m[2][2] = az * az + (1.0 - az * az) * c;
        Some(Transform {
            m,
            m_inv: transpose(&m),
        })
    }

    /// pbrt's `LookAt`: the world-to-camera transform of a camera at `pos` looking at `look`
    /// with `up` roughly up. `None` when `up` is parallel to the view direction or pos == look.
    pub fn look_at(pos: [f64; 3], look: [f64; 3], up: [f64; 3]) -> Option<Transform> {
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let norm = |a: [f64; 3]| {
            let l = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if l == 0.0 || !l.is_finite() {
                None
            } else {
                Some([a[0] / l, a[1] / l, a[2] / l])
            }
        };
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let dir = norm(sub(look, pos))?;
        let right = norm(cross(norm(up)?, dir))?;
        let new_up = cross(dir, right);
        let camera_to_world = [
            [right[0], new_up[0], dir[0], pos[0]],
            [right[1], new_up[1], dir[1], pos[1]],
            [right[2], new_up[2], dir[2], pos[2]],
            [0.0, 0.0, 0.0, 1.0],
        ];
        let world_to_camera = invert(&camera_to_world)?;
        Some(Transform {
            m: world_to_camera,
            m_inv: camera_to_world,
        })
    }

    /// pbrt's perspective projection: camera space to screen space for a field of view
    /// `fov_deg` (of the shorter image axis), near `n` and far `f`.
    pub fn perspective(fov_deg: f64, n: f64, f: f64) -> Option<Transform> {
        let persp = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, f / (f - n), -f * n / (f - n)],
            [0.0, 0.0, 1.0, 0.0],
        ];
        let inv_tan = 1.0 / (fov_deg.to_radians() / 2.0).tan();
        let s = Transform::scale(inv_tan, inv_tan, 1.0)?;
        Some(s * Transform::from_matrix(persp)?)
    }

    /// True when the transform flips handedness (negative determinant of the 3×3 part).
    pub fn swaps_handedness(&self) -> bool {
        let m = &self.m;
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        det < 0.0
    }

    /// Transform a point (with the homogeneous divide).
    #[inline]
    pub fn point(&self, p: Vec3) -> Vec3 {
        let m = &self.m;
        let (x, y, z) = (p.x as f64, p.y as f64, p.z as f64);
        let xp = m[0][0] * x + m[0][1] * y + m[0][2] * z + m[0][3];
        let yp = m[1][0] * x + m[1][1] * y + m[1][2] * z + m[1][3];
        let zp = m[2][0] * x + m[2][1] * y + m[2][2] * z + m[2][3];
        let wp = m[3][0] * x + m[3][1] * y + m[3][2] * z + m[3][3];
        if wp == 1.0 {
            vec3(xp as f32, yp as f32, zp as f32)
        } else {
            vec3((xp / wp) as f32, (yp / wp) as f32, (zp / wp) as f32)
        }
    }

    /// Transform a point and return a conservative bound on the absolute rounding error of
    /// the f32 result (affine transforms only; pbrt-v3 §3.9.3).
    #[inline]
    pub fn point_with_error(&self, p: Vec3) -> (Vec3, Vec3) {
        let m = &self.m;
        let r = self.point(p);
        let (x, y, z) = (p.x.abs() as f64, p.y.abs() as f64, p.z.abs() as f64);
        let g = gamma(3) as f64;
        let e = |i: usize| {
            (g * (m[i][0].abs() * x + m[i][1].abs() * y + m[i][2].abs() * z + m[i][3].abs())) as f32
        };
        (r, vec3(e(0), e(1), e(2)))
    }

    /// Transform a point that already carries an absolute error bound.
    #[inline]
    pub fn point_with_error_in(&self, p: Vec3, p_err: Vec3) -> (Vec3, Vec3) {
        let (r, e0) = self.point_with_error(p);
        let m = &self.m;
        let g = (gamma(3) + 1.0) as f64;
        let (x, y, z) = (p_err.x as f64, p_err.y as f64, p_err.z as f64);
        let e = |i: usize| (g * (m[i][0].abs() * x + m[i][1].abs() * y + m[i][2].abs() * z)) as f32;
        (r, e0 + vec3(e(0), e(1), e(2)))
    }

    /// Transform a direction.
    #[inline]
    pub fn vector(&self, v: Vec3) -> Vec3 {
        let m = &self.m;
        let (x, y, z) = (v.x as f64, v.y as f64, v.z as f64);
        vec3(
            (m[0][0] * x + m[0][1] * y + m[0][2] * z) as f32,
            (m[1][0] * x + m[1][1] * y + m[1][2] * z) as f32,
            (m[2][0] * x + m[2][1] * y + m[2][2] * z) as f32,
        )
    }

    /// Transform a normal (by the inverse transpose). Not normalised.
    #[inline]
    pub fn normal(&self, n: Vec3) -> Vec3 {
        let mi = &self.m_inv;
        let (x, y, z) = (n.x as f64, n.y as f64, n.z as f64);
        vec3(
            (mi[0][0] * x + mi[1][0] * y + mi[2][0] * z) as f32,
            (mi[0][1] * x + mi[1][1] * y + mi[2][1] * z) as f32,
            (mi[0][2] * x + mi[1][2] * y + mi[2][2] * z) as f32,
        )
    }

    /// Transform a ray (origin and direction; t_max unchanged).
    #[inline]
    pub fn ray(&self, r: &Ray) -> Ray {
        Ray::new(self.point(r.o), self.vector(r.d), r.t_max).at_time(r.time)
    }

    /// Bounds of the transformed box (all eight corners).
    pub fn bounds(&self, b: &Bounds3) -> Bounds3 {
        let mut out = Bounds3::EMPTY;
        for i in 0..8 {
            let c = vec3(
                if i & 1 == 0 { b.min.x } else { b.max.x },
                if i & 2 == 0 { b.min.y } else { b.max.y },
                if i & 4 == 0 { b.min.z } else { b.max.z },
            );
            let (p, e) = self.point_with_error(c);
            out = out.union_point(p - e).union_point(p + e);
        }
        out
    }
}

impl Mul for Transform {
    type Output = Transform;
    fn mul(self, o: Transform) -> Transform {
        Transform {
            m: mat_mul(&self.m, &o.m),
            m_inv: mat_mul(&o.m_inv, &self.m_inv),
        }
    }
}

/// Matrix from 16 values in pbrt's `Transform`/`ConcatTransform` order (column-major:
/// the translation is in elements 12, 13, 14).
pub fn matrix_from_pbrt(v: &[f64; 16]) -> Mat4 {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, e) in row.iter_mut().enumerate() {
            *e = v[j * 4 + i];
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-5
    }

    #[test]
    fn translate_scale_rotate_compose() {
        let t = Transform::translate(vec3(1.0, 2.0, 3.0));
        assert!(close(t.point(vec3(0.0, 0.0, 0.0)), vec3(1.0, 2.0, 3.0)));
        assert!(close(t.vector(vec3(1.0, 0.0, 0.0)), vec3(1.0, 0.0, 0.0)));
        let r = Transform::rotate(90.0, [0.0, 0.0, 1.0]).unwrap();
        assert!(close(r.point(vec3(1.0, 0.0, 0.0)), vec3(0.0, 1.0, 0.0)));
        let s = Transform::scale(2.0, 3.0, 4.0).unwrap();
        let c = t * r * s;
        let p = vec3(1.0, 1.0, 1.0);
        assert!(close(c.point(p), t.point(r.point(s.point(p)))));
        assert!(close(c.inverse().point(c.point(p)), p));
        assert!(Transform::scale(0.0, 1.0, 1.0).is_none());
        assert!(Transform::scale(-1.0, 1.0, 1.0).unwrap().swaps_handedness());
        assert!(!c.swaps_handedness());
    }

    #[test]
    fn normals_stay_perpendicular() {
        let s = Transform::scale(1.0, 5.0, 1.0).unwrap()
            * Transform::rotate(30.0, [1.0, 1.0, 0.0]).unwrap();
        let (a, b) = (vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0));
        let n = a.cross(b);
        let nt = s.normal(n);
        assert!(nt.dot(s.vector(a)).abs() < 1e-5);
        assert!(nt.dot(s.vector(b)).abs() < 1e-5);
    }

    #[test]
    fn look_at_maps_eye_to_origin_and_view_to_z() {
        let t = Transform::look_at([1.0, 2.0, 3.0], [1.0, 2.0, 10.0], [0.0, 1.0, 0.0]).unwrap();
        assert!(close(t.point(vec3(1.0, 2.0, 3.0)), Vec3::ZERO));
        assert!(close(t.vector(vec3(0.0, 0.0, 1.0)), vec3(0.0, 0.0, 1.0)));
        // right = up × dir: for a view along +z with +y up, camera +x is world +x.
        assert!(close(t.vector(vec3(1.0, 0.0, 0.0)), vec3(1.0, 0.0, 0.0)));
        assert!(Transform::look_at([0.0; 3], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]).is_none());
    }

    #[test]
    fn pbrt_matrix_order() {
        let mut v = [0.0; 16];
        v[0] = 1.0;
        v[5] = 1.0;
        v[10] = 1.0;
        v[15] = 1.0;
        v[12] = 7.0;
        let t = Transform::from_matrix(matrix_from_pbrt(&v)).unwrap();
        assert!(close(t.point(Vec3::ZERO), vec3(7.0, 0.0, 0.0)));
    }

    #[test]
    fn singular_has_no_inverse() {
        let m = [[0.0; 4]; 4];
        assert!(Transform::from_matrix(m).is_none());
    }
}
