//! The few Embree 3 calls the BVH benchmark needs, declared by hand (Debian's
//! `libembree-dev` ships only the C headers; a bindings crate would pull bindgen and libclang
//! into the build for six functions). Built only with `--features embree`.
//!
//! The layouts below follow `embree3/rtcore_ray.h` and `rtcore_common.h` of Embree 3.13 with
//! `RTC_MAX_INSTANCE_LEVEL_COUNT == 1` and `RTC_MIN_WIDTH == 0` (Debian's build).

use caustica::geometry::Ray;
use std::ffi::c_void;

#[repr(C)]
struct Opaque {
    _p: [u8; 0],
}

#[repr(C)]
struct IntersectContext {
    flags: u32,
    filter: *const c_void,
    inst_id: [u32; 1],
}

#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RtcRay {
    org: [f32; 3],
    tnear: f32,
    dir: [f32; 3],
    time: f32,
    tfar: f32,
    mask: u32,
    id: u32,
    flags: u32,
}

#[repr(C, align(16))]
#[derive(Clone, Copy)]
struct RtcHit {
    ng: [f32; 3],
    u: f32,
    v: f32,
    prim_id: u32,
    geom_id: u32,
    inst_id: [u32; 1],
}

#[repr(C, align(16))]
struct RtcRayHit {
    ray: RtcRay,
    hit: RtcHit,
}

const INVALID_ID: u32 = u32::MAX;
const GEOMETRY_TYPE_TRIANGLE: u32 = 0;
const BUFFER_TYPE_INDEX: u32 = 0;
const BUFFER_TYPE_VERTEX: u32 = 1;
const FORMAT_UINT3: u32 = 0x5003;
const FORMAT_FLOAT3: u32 = 0x9003;
const BUILD_QUALITY_HIGH: u32 = 2;

#[link(name = "embree3")]
extern "C" {
    fn rtcNewDevice(config: *const u8) -> *mut Opaque;
    fn rtcReleaseDevice(device: *mut Opaque);
    fn rtcNewScene(device: *mut Opaque) -> *mut Opaque;
    fn rtcSetSceneBuildQuality(scene: *mut Opaque, quality: u32);
    fn rtcReleaseScene(scene: *mut Opaque);
    fn rtcNewGeometry(device: *mut Opaque, ty: u32) -> *mut Opaque;
    fn rtcSetNewGeometryBuffer(
        geometry: *mut Opaque,
        ty: u32,
        slot: u32,
        format: u32,
        byte_stride: usize,
        count: usize,
    ) -> *mut c_void;
    fn rtcCommitGeometry(geometry: *mut Opaque);
    fn rtcAttachGeometry(scene: *mut Opaque, geometry: *mut Opaque) -> u32;
    fn rtcReleaseGeometry(geometry: *mut Opaque);
    fn rtcCommitScene(scene: *mut Opaque);
    fn rtcIntersect1(scene: *mut Opaque, ctx: *mut IntersectContext, rayhit: *mut RtcRayHit);
    fn rtcOccluded1(scene: *mut Opaque, ctx: *mut IntersectContext, ray: *mut RtcRay);
}

/// One triangle mesh in an Embree scene, built at high quality.
pub struct Scene {
    device: *mut Opaque,
    scene: *mut Opaque,
}

impl Scene {
    /// The scene of one mesh: `p` vertices, `indices` three per triangle. `threads` sets
    /// Embree's thread count (for the build; tracing here is one ray at a time).
    pub fn new(p: &[[f32; 3]], indices: &[u32], threads: usize) -> Scene {
        let config = format!("threads={threads}\0");
        // SAFETY: the calls follow Embree's API contract: the device and scene outlive the
        // geometry; the buffers are allocated by Embree with the stated format and count and
        // filled within their length (vertex buffers get the documented 16 bytes of padding
        // by allocating one vertex more) before the commit.
        unsafe {
            let device = rtcNewDevice(config.as_ptr());
            assert!(!device.is_null(), "rtcNewDevice failed");
            let scene = rtcNewScene(device);
            rtcSetSceneBuildQuality(scene, BUILD_QUALITY_HIGH);
            let geom = rtcNewGeometry(device, GEOMETRY_TYPE_TRIANGLE);
            let vb = rtcSetNewGeometryBuffer(
                geom,
                BUFFER_TYPE_VERTEX,
                0,
                FORMAT_FLOAT3,
                12,
                p.len() + 1,
            ) as *mut [f32; 3];
            std::ptr::copy_nonoverlapping(p.as_ptr(), vb, p.len());
            let n_tris = indices.len() / 3;
            let ib = rtcSetNewGeometryBuffer(geom, BUFFER_TYPE_INDEX, 0, FORMAT_UINT3, 12, n_tris)
                as *mut u32;
            std::ptr::copy_nonoverlapping(indices.as_ptr(), ib, n_tris * 3);
            rtcCommitGeometry(geom);
            rtcAttachGeometry(scene, geom);
            rtcReleaseGeometry(geom);
            rtcCommitScene(scene);
            Scene { device, scene }
        }
    }

    fn rtc_ray(ray: &Ray, t_max: f32) -> RtcRay {
        RtcRay {
            org: [ray.o.x, ray.o.y, ray.o.z],
            tnear: 0.0,
            dir: [ray.d.x, ray.d.y, ray.d.z],
            time: 0.0,
            tfar: t_max,
            mask: u32::MAX,
            id: 0,
            flags: 0,
        }
    }

    fn context() -> IntersectContext {
        IntersectContext {
            flags: 0, // RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT
            filter: std::ptr::null(),
            inst_id: [INVALID_ID],
        }
    }

    /// The closest hit's distance along the ray, if any.
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let mut rh = RtcRayHit {
            ray: Self::rtc_ray(ray, ray.t_max),
            hit: RtcHit {
                ng: [0.0; 3],
                u: 0.0,
                v: 0.0,
                prim_id: INVALID_ID,
                geom_id: INVALID_ID,
                inst_id: [INVALID_ID],
            },
        };
        let mut ctx = Self::context();
        // SAFETY: the scene is committed; ctx and rh are valid, aligned and live for the call.
        unsafe { rtcIntersect1(self.scene, &mut ctx, &mut rh) };
        (rh.hit.geom_id != INVALID_ID).then_some(rh.ray.tfar)
    }

    /// Whether anything lies on the ray within (0, t_max).
    pub fn occluded(&self, ray: &Ray) -> bool {
        let mut r = Self::rtc_ray(ray, ray.t_max);
        let mut ctx = Self::context();
        // SAFETY: as for `intersect`; Embree sets tfar to -inf on a hit.
        unsafe { rtcOccluded1(self.scene, &mut ctx, &mut r) };
        r.tfar == f32::NEG_INFINITY
    }
}

impl Drop for Scene {
    fn drop(&mut self) {
        // SAFETY: releases the references this value holds, once.
        unsafe {
            rtcReleaseScene(self.scene);
            rtcReleaseDevice(self.device);
        }
    }
}
