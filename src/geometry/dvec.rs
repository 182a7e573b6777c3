//! Double-precision three-vectors as plain `[f64; 3]` arrays, for the shapes and the lens
//! system that refine hits or trace in f64 (curves, cones and friends, NURBS, realistic camera).

/// A double-precision three-vector.
pub type V3 = [f64; 3];

/// Widens an f32 triple.
#[inline]
pub fn to64(a: [f32; 3]) -> V3 {
    [a[0] as f64, a[1] as f64, a[2] as f64]
}

/// Rounds to an f32 triple.
#[inline]
pub fn to32(a: V3) -> [f32; 3] {
    [a[0] as f32, a[1] as f32, a[2] as f32]
}

/// True when every component is finite.
#[inline]
pub fn finite3(a: V3) -> bool {
    a.iter().all(|c| c.is_finite())
}

/// a + b.
#[inline]
pub fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// a − b.
#[inline]
pub fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// a·s.
#[inline]
pub fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// a + d·t.
#[inline]
pub fn add_scaled(a: V3, d: V3, t: f64) -> V3 {
    [a[0] + d[0] * t, a[1] + d[1] * t, a[2] + d[2] * t]
}

/// Dot product.
#[inline]
pub fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product.
#[inline]
pub fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean length.
#[inline]
pub fn length(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// The unit vector along `a`, or None when its length is zero or not finite.
#[inline]
pub fn normalize(a: V3) -> Option<V3> {
    let l = length(a);
    (l > 0.0 && l.is_finite()).then(|| scale(a, 1.0 / l))
}
