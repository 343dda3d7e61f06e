//! Four-lane `f64` arithmetic for batched law kernels: plain arrays whose
//! element-wise operations LLVM turns into vector instructions (two SSE2
//! registers, or one AVX register inside a function compiled with AVX).
//! Each lane performs exactly the IEEE operations of the scalar code, in the
//! same order (nalgebra's dot is (x x' + y y') + z z', its cross the textbook
//! formula), so a batched kernel written with these types gives bit-identical
//! results to the scalar one.

use nalgebra::Vector3;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Four `f64` lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct F4(pub [f64; 4]);

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                let (a, b) = (self.0, o.0);
                F4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
        impl $tr<f64> for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: f64) -> F4 {
                self.$f(F4::splat(o))
            }
        }
    };
}
lanewise!(Add, add, +);
lanewise!(Sub, sub, -);
lanewise!(Mul, mul, *);
lanewise!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        let a = self.0;
        F4([-a[0], -a[1], -a[2], -a[3]])
    }
}

impl F4 {
    /// All lanes `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> F4 {
        F4([x; 4])
    }
    /// Lanes from a function of the lane index.
    #[inline(always)]
    pub fn from_fn(f: impl FnMut(usize) -> f64) -> F4 {
        F4(std::array::from_fn(f))
    }
    /// Lane-wise `|x|`.
    #[inline(always)]
    pub fn abs(self) -> F4 {
        let a = self.0;
        F4([a[0].abs(), a[1].abs(), a[2].abs(), a[3].abs()])
    }
    /// Lane-wise square root (correctly rounded, as `f64::sqrt`).
    #[inline(always)]
    pub fn sqrt(self) -> F4 {
        let a = self.0;
        F4([a[0].sqrt(), a[1].sqrt(), a[2].sqrt(), a[3].sqrt()])
    }
    /// Lane-wise `f64::max(x, m)` (`m` where x is NaN).
    #[inline(always)]
    pub fn max_f64(self, m: f64) -> F4 {
        let a = self.0;
        F4([a[0].max(m), a[1].max(m), a[2].max(m), a[3].max(m)])
    }
    /// Lane-wise `f64::min`.
    #[inline(always)]
    pub fn min(self, o: F4) -> F4 {
        let (a, b) = (self.0, o.0);
        F4([
            a[0].min(b[0]),
            a[1].min(b[1]),
            a[2].min(b[2]),
            a[3].min(b[3]),
        ])
    }
    /// Lane `l` of `yes` where bit `l` of `mask` is set, else of `self`.
    #[inline(always)]
    pub fn select(self, mask: u8, yes: F4) -> F4 {
        let (a, b) = (self.0, yes.0);
        let m = |l: u8| mask >> l & 1 != 0;
        F4([
            if m(0) { b[0] } else { a[0] },
            if m(1) { b[1] } else { a[1] },
            if m(2) { b[2] } else { a[2] },
            if m(3) { b[3] } else { a[3] },
        ])
    }
    /// Lane-wise `1 / x` (a true division).
    #[inline(always)]
    pub fn recip(self) -> F4 {
        F4::splat(1.0) / self
    }
    /// Lane-wise `self <= o`, as a bit per lane (lane 0 in bit 0).
    #[inline(always)]
    pub fn le_mask(self, o: F4) -> u8 {
        let (a, b) = (self.0, o.0);
        (a[0] <= b[0]) as u8
            | ((a[1] <= b[1]) as u8) << 1
            | ((a[2] <= b[2]) as u8) << 2
            | ((a[3] <= b[3]) as u8) << 3
    }
    /// Lane-wise `self >= o`, as a bit per lane.
    #[inline(always)]
    pub fn ge_mask(self, o: F4) -> u8 {
        o.le_mask(self)
    }
    /// Lane-wise `self < o`, as a bit per lane (false for NaN).
    #[inline(always)]
    pub fn lt_mask(self, o: F4) -> u8 {
        let (a, b) = (self.0, o.0);
        (a[0] < b[0]) as u8
            | ((a[1] < b[1]) as u8) << 1
            | ((a[2] < b[2]) as u8) << 2
            | ((a[3] < b[3]) as u8) << 3
    }
    /// Lane-wise `self > o`, as a bit per lane (false for NaN).
    #[inline(always)]
    pub fn gt_mask(self, o: F4) -> u8 {
        o.lt_mask(self)
    }
}

/// Four 3-vectors, one per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V4 {
    /// x components.
    pub x: F4,
    /// y components.
    pub y: F4,
    /// z components.
    pub z: F4,
}

impl V4 {
    /// Lanes from four vectors.
    #[inline(always)]
    pub fn gather(v: [&Vector3<f64>; 4]) -> V4 {
        V4 {
            x: F4([v[0].x, v[1].x, v[2].x, v[3].x]),
            y: F4([v[0].y, v[1].y, v[2].y, v[3].y]),
            z: F4([v[0].z, v[1].z, v[2].z, v[3].z]),
        }
    }
    /// Lane `l` as a vector.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> Vector3<f64> {
        Vector3::new(self.x.0[l], self.y.0[l], self.z.0[l])
    }
    /// (x x' + y y') + z z', as nalgebra's dot.
    #[inline(always)]
    pub fn dot(&self, o: &V4) -> F4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// The cross product, as nalgebra's.
    #[inline(always)]
    pub fn cross(&self, b: &V4) -> V4 {
        V4 {
            x: self.y * b.z - self.z * b.y,
            y: self.z * b.x - self.x * b.z,
            z: self.x * b.y - self.y * b.x,
        }
    }
    /// Set lane `l` to `v`.
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, v: &Vector3<f64>) {
        self.x.0[l] = v.x;
        self.y.0[l] = v.y;
        self.z.0[l] = v.z;
    }
    /// Lane `l` of `yes` where bit `l` of `mask` is set, else of `self`.
    #[inline(always)]
    pub fn select(&self, mask: u8, yes: &V4) -> V4 {
        V4 {
            x: self.x.select(mask, yes.x),
            y: self.y.select(mask, yes.y),
            z: self.z.select(mask, yes.z),
        }
    }
    /// Each lane scaled by its own factor.
    #[inline(always)]
    pub fn scale(&self, s: F4) -> V4 {
        V4 {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
}

impl Add for V4 {
    type Output = V4;
    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        V4 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl Sub for V4 {
    type Output = V4;
    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        V4 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl Neg for V4 {
    type Output = V4;
    #[inline(always)]
    fn neg(self) -> V4 {
        V4 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}
