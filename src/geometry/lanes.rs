//! Three-component vectors over a generic lane type, so that the scalar triangle test and
//! the four-wide SIMD one share one formula and round identically.
//!
//! With `T = f32` a [`V3`] is one vector; with `T = glam::Vec4` it is four vectors stored
//! structure-of-arrays (x of four triangles, then y, then z). Every operation is written out
//! in a fixed order, with no fused multiply-add, so both instantiations give bit-identical
//! results lane by lane.

use std::ops::{Add, Mul, Sub};

/// Arithmetic a lane type needs: IEEE single precision, element-wise.
pub(crate) trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self>
{
}
impl<T: Copy + Add<Output = T> + Sub<Output = T> + Mul<Output = T>> Lane for T {}

/// A 3-vector whose components are lanes (one `f32`, or four in a `Vec4`).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct V3<T> {
    pub x: T,
    pub y: T,
    pub z: T,
}

impl<T: Lane> V3<T> {
    #[inline(always)]
    pub fn new(x: T, y: T, z: T) -> Self {
        V3 { x, y, z }
    }

    #[inline(always)]
    pub fn sub(self, o: Self) -> Self {
        V3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }

    /// `self · o`, summed as `(x + y) + z`.
    #[inline(always)]
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// `self × o`.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        V3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
}

impl From<glam::Vec3> for V3<f32> {
    #[inline(always)]
    fn from(v: glam::Vec3) -> Self {
        V3::new(v.x, v.y, v.z)
    }
}

impl From<V3<f32>> for glam::Vec3 {
    #[inline(always)]
    fn from(v: V3<f32>) -> Self {
        glam::Vec3::new(v.x, v.y, v.z)
    }
}

impl V3<glam::Vec4> {
    /// The same vector in all four lanes.
    #[inline(always)]
    pub fn splat(v: glam::Vec3) -> Self {
        V3::new(
            glam::Vec4::splat(v.x),
            glam::Vec4::splat(v.y),
            glam::Vec4::splat(v.z),
        )
    }
}
