//! Velocity Verlet for translation and rotation: the first half kick and
//! the drift (one pass over the particles, scalar [`drift_one`] and four
//! lanes [`drift4`] side by side, the same operations in the same order),
//! and the second half kick ([`second_half_kick`], run by the particle pass
//! right after a particle's loads are complete). Prescribed motion keeps its
//! velocity; its work is booked half at each kick.

use super::System;
use super::chunks::{CHUNK, Partial, fold_partials};
use super::kinematics::affine_velocity;
use crate::dem::laws::{
    BondLaw, ContactLaw,
    simd::{F4, V4},
};
use crate::space::PeriodicBox;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rayon::prelude::*;

/// q <- exp(dth) q: the rotation by the vector `dth` (rad) applied after `q`,
/// with the small-angle series for the half angle; renormalised (first-order
/// Newton step, no square root) so round-off cannot accumulate.
#[inline(always)]
fn rotate_by(q: &UnitQuaternion<f64>, dth: &Vector3<f64>) -> UnitQuaternion<f64> {
    let a2 = dth.norm_squared();
    if a2 == 0.0 {
        return *q;
    }
    // exp(dth/2) = (cos(a/2), sin(a/2)/a dth); series below a = 1e-2
    // (truncation ~a^6/1e5 < 1e-17), no square root or division.
    let (c, s_over_a) = if a2 < 1e-4 {
        (
            1.0 - a2 * 0.125 * (1.0 - a2 * (1.0 / 48.0)),
            0.5 * (1.0 - a2 * (1.0 / 24.0) * (1.0 - a2 * (1.0 / 80.0))),
        )
    } else {
        let a = a2.sqrt();
        let (s, c) = (0.5 * a).sin_cos();
        (c, s / a)
    };
    let v = dth * s_over_a;
    let r = nalgebra::Quaternion::new(c, v.x, v.y, v.z);
    let mut out = UnitQuaternion::new_unchecked(r * q.quaternion());
    out.renormalize_fast();
    out
}

/// Inputs of the first half kick and drift.
struct DriftCtx<'a> {
    force: &'a [Vector3<f64>],
    torque: &'a [Vector3<f64>],
    hm: &'a [f64],
    hi: &'a [f64],
    ft: &'a [bool],
    fr: &'a [bool],
    ef: &'a [Vector3<f64>],
    et: &'a [Vector3<f64>],
    external: bool,
    /// Positions at the last neighbour build.
    reference: &'a [Vector3<f64>],
    bx: PeriodicBox,
    dt: f64,
    /// A deforming cell's velocity gradient, and the box of the last
    /// neighbour build (the reference positions are carried from it to `bx`
    /// by their fractional coordinates).
    cell: Option<(Matrix3<f64>, PeriodicBox)>,
}

/// First half kick and drift of particle `i`; its work of external loads and
/// prescribed motion into `work`. Returns its squared displacement since the
/// last neighbour build.
#[inline(always)]
fn drift_one(
    c: &DriftCtx<'_>,
    i: usize,
    x: &mut Vector3<f64>,
    v: &mut Vector3<f64>,
    w: &mut Vector3<f64>,
    q: &mut UnitQuaternion<f64>,
    work: &mut f64,
) -> f64 {
    let (dt, bx) = (c.dt, &c.bx);
    if !c.ft[i] {
        *v += c.force[i] * c.hm[i];
    }
    if !c.fr[i] {
        *w += c.torque[i] * c.hi[i];
    }
    let mut dx = *v * dt;
    let dth = *w * dt;
    let disp2 = if let Some((l, ref_box)) = &c.cell {
        // the cell carries the particle and its reference position
        dx += affine_velocity(l, x) * dt;
        *x = bx.wrap_near(*x + dx);
        let r = bx.cartesian(&ref_box.fractional(&c.reference[i]));
        bx.delta_wrapped(&r, x).norm_squared()
    } else {
        *x = bx.wrap_near(*x + dx);
        bx.delta_wrapped(&c.reference[i], x).norm_squared()
    };
    *q = rotate_by(q, &dth);
    // work of external loads; prescribed motion: the constraint
    // balances the other forces (half now, half after the new forces)
    let mut wk = if c.external {
        c.ef[i].dot(&dx) + c.et[i].dot(&dth)
    } else {
        0.0
    };
    if c.ft[i] {
        wk -= 0.5 * c.force[i].dot(&dx);
    }
    if c.fr[i] {
        wk -= 0.5 * c.torque[i].dot(&dth);
    }
    *work = wk;
    disp2
}

/// [`drift_one`] of particles `i..i + 4` in SIMD lanes (the same operations
/// lane by lane, so the same bits), squared displacements max-ed into `m`.
/// Only for the common case (a fixed orthorhombic box, no external load,
/// no prescribed motion, a wrap by at most one box length, a rotation
/// inside the series of [`rotate_by`]); returns false, having written
/// nothing, otherwise.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn drift4(
    c: &DriftCtx<'_>,
    i: usize,
    x: &mut [Vector3<f64>],
    v: &mut [Vector3<f64>],
    w: &mut [Vector3<f64>],
    q: &mut [UnitQuaternion<f64>],
    work: &mut [f64],
    m: &mut F4,
) -> bool {
    let r = i..i + 4;
    if c.cell.is_some() || c.external || c.ft[r.clone()].iter().chain(&c.fr[r]).any(|&b| b) {
        return false;
    }
    let g = |s: &[Vector3<f64>]| V4::gather([&s[0], &s[1], &s[2], &s[3]]);
    let gi = |s: &[Vector3<f64>]| V4::gather([&s[i], &s[i + 1], &s[i + 2], &s[i + 3]]);
    let si = |s: &[f64]| F4([s[i], s[i + 1], s[i + 2], s[i + 3]]);
    let dt = F4::splat(c.dt);
    let vn = g(v) + gi(c.force).scale(si(c.hm));
    let wn = g(w) + gi(c.torque).scale(si(c.hi));
    let dx = vn.scale(dt);
    let dth = wn.scale(dt);
    // `PeriodicBox::wrap_near`, then `delta_wrapped` from the reference
    let mut xn = g(x) + dx;
    let mut d = xn - gi(c.reference);
    let mut ok = true;
    for (a, (xa, da)) in [
        (&mut xn.x, &mut d.x),
        (&mut xn.y, &mut d.y),
        (&mut xn.z, &mut d.z),
    ]
    .into_iter()
    .enumerate()
    {
        if c.bx.periodic[a] {
            let l = c.bx.lengths[a];
            let p = xa.0;
            let pw = F4::from_fn(|k| {
                if p[k] >= l {
                    p[k] - l
                } else if p[k] < 0.0 {
                    p[k] + l
                } else {
                    p[k]
                }
            });
            ok &= pw.ge_mask(F4::splat(0.0)) & pw.lt_mask(F4::splat(l)) == 0xF;
            *xa = pw;
            // (the separation from the wrapped position)
            let rf = [
                c.reference[i],
                c.reference[i + 1],
                c.reference[i + 2],
                c.reference[i + 3],
            ];
            let h = 0.5 * l;
            *da = F4::from_fn(|k| {
                let e = pw.0[k] - rf[k][a];
                if e > h {
                    e - l
                } else if e < -h {
                    e + l
                } else {
                    e
                }
            });
        }
    }
    // `rotate_by`, series branch (a2 == 0 keeps q)
    let a2 = dth.dot(&dth);
    let series = a2.lt_mask(F4::splat(1e-4));
    if !ok || series != 0xF {
        return false;
    }
    let one = F4::splat(1.0);
    let cw = one - a2 * 0.125 * (one - a2 * (1.0 / 48.0));
    let soa = F4::splat(0.5) * (one - a2 * (1.0 / 24.0) * (one - a2 * (1.0 / 80.0)));
    let u = dth.scale(soa);
    let (r0, r1, r2, r3) = (u.x, u.y, u.z, cw);
    let qf = |f: fn(&UnitQuaternion<f64>) -> f64| F4([f(&q[0]), f(&q[1]), f(&q[2]), f(&q[3])]);
    let (q0, q1, q2, q3) = (qf(|q| q.i), qf(|q| q.j), qf(|q| q.k), qf(|q| q.w));
    let nw = r3 * q3 - r0 * q0 - r1 * q1 - r2 * q2;
    let ni = r3 * q0 + r0 * q3 + r1 * q2 - r2 * q1;
    let nj = r3 * q1 - r0 * q2 + r1 * q3 + r2 * q0;
    let nk = r3 * q2 + r0 * q1 - r1 * q0 + r2 * q3;
    // `renormalize_fast`: |q|^2 as nalgebra's dot of four, (c0² + c2²) + (c1² + c3²)
    let sq = (ni * ni + nk * nk) + (nj * nj + nw * nw);
    let fac = F4::splat(0.5) * (F4::splat(3.0) - sq);
    let (ni, nj, nk, nw) = (ni * fac, nj * fac, nk * fac, nw * fac);
    let d2 = d.dot(&d);
    *m = F4::from_fn(|k| m.0[k].max(d2.0[k]));
    let moved = a2.gt_mask(F4::splat(0.0));
    for k in 0..4 {
        v[k] = vn.lane(k);
        w[k] = wn.lane(k);
        x[k] = xn.lane(k);
        if moved >> k & 1 != 0 {
            q[k] = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                nw.0[k], ni.0[k], nj.0[k], nk.0[k],
            ));
        }
        work[k] = 0.0;
    }
    true
}

/// The first half kick and drift of one chunk of particles (`base`: the
/// index of its first), four at a time where [`drift4`] takes them.
/// Returns the largest squared displacement since the last neighbour build.
#[inline(always)]
fn drift_chunk(
    c: &DriftCtx<'_>,
    base: usize,
    x: &mut [Vector3<f64>],
    v: &mut [Vector3<f64>],
    w: &mut [Vector3<f64>],
    q: &mut [UnitQuaternion<f64>],
    work: &mut [f64],
) -> f64 {
    let n = x.len();
    let mut m = 0.0f64;
    let mut m4 = F4::splat(0.0);
    let mut ii = 0;
    while ii < n {
        let e = ii + 4;
        if e > n
            || !drift4(
                c,
                base + ii,
                &mut x[ii..e],
                &mut v[ii..e],
                &mut w[ii..e],
                &mut q[ii..e],
                &mut work[ii..e],
                &mut m4,
            )
        {
            for k in ii..e.min(n) {
                let d2 = drift_one(
                    c,
                    base + k,
                    &mut x[k],
                    &mut v[k],
                    &mut w[k],
                    &mut q[k],
                    &mut work[k],
                );
                m = m.max(d2);
            }
        }
        ii = e;
    }
    // (max is exact, so any order gives the same bits)
    m.max(m4.0[0]).max(m4.0[1]).max(m4.0[2]).max(m4.0[3])
}

/// [`drift_chunk`] compiled with AVX (as [`pair_leaf_avx`](super::pairs::pair_leaf_avx)).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn drift_chunk_avx(
    c: &DriftCtx<'_>,
    base: usize,
    x: &mut [Vector3<f64>],
    v: &mut [Vector3<f64>],
    w: &mut [Vector3<f64>],
    q: &mut [UnitQuaternion<f64>],
    work: &mut [f64],
) -> f64 {
    drift_chunk(c, base, x, v, w, q, work)
}

/// Second half kick of a particle with its new loads `f`, `t` (its
/// velocities `v`, `w`; kick factors `hm` = (dt/2)/m, `hi` = (dt/2)/I):
/// prescribed motion keeps its velocity, and the work its constraint does
/// against the loads (the other half) goes into `work`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn second_half_kick(
    fixed_translation: bool,
    fixed_rotation: bool,
    hm: f64,
    hi: f64,
    dt: f64,
    f: &Vector3<f64>,
    t: &Vector3<f64>,
    v: &mut Vector3<f64>,
    w: &mut Vector3<f64>,
    work: &mut f64,
) {
    if fixed_translation {
        *work -= 0.5 * f.dot(&(*v * dt));
    } else {
        *v += f * hm;
    }
    if fixed_rotation {
        *work -= 0.5 * t.dot(&(*w * dt));
    } else {
        *w += t * hi;
    }
}

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// The kick factors (dt/2)/m and (dt/2)/I for the half step `h`.
    pub(super) fn refresh_kick_factors(&mut self, h: f64) {
        self.scratch.kick_h = h;
        let st = &self.state;
        self.scratch.h_over_mass.clear();
        self.scratch
            .h_over_mass
            .extend(st.mass.iter().map(|m| h / m));
        self.scratch.h_over_inertia.clear();
        self.scratch
            .h_over_inertia
            .extend(st.inertia.iter().map(|i| h / i));
    }

    /// First half kick and drift of every particle (parallel, by chunks),
    /// with the work of external loads and prescribed motion per particle.
    /// Returns the largest squared displacement since the last neighbour
    /// build, reduced in the same pass.
    pub(super) fn drift(&mut self) -> f64 {
        let st = &mut self.state;
        let ctx = DriftCtx {
            force: &st.force,
            torque: &st.torque,
            hm: &self.scratch.h_over_mass,
            hi: &self.scratch.h_over_inertia,
            ft: &st.fixed_translation,
            fr: &st.fixed_rotation,
            ef: &st.external_force,
            et: &st.external_torque,
            external: self.scratch.external_loads,
            reference: self.neighbors.reference(),
            bx: self.bx,
            dt: self.dt,
            cell: self
                .cell
                .map(|m| (m.velocity_gradient, *self.neighbors.reference_box())),
        };
        st.position
            .par_chunks_mut(CHUNK)
            .zip(st.velocity.par_chunks_mut(CHUNK))
            .zip(st.angular_velocity.par_chunks_mut(CHUNK))
            .zip(st.orientation.par_chunks_mut(CHUNK))
            .zip(self.scratch.work_buf.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((((xc, vc), wc), qc), workc))| {
                let base = c * CHUNK;
                #[cfg(target_arch = "x86_64")]
                if std::arch::is_x86_feature_detected!("avx") {
                    // SAFETY: the CPU has AVX (checked just above).
                    let m = unsafe { drift_chunk_avx(&ctx, base, xc, vc, wc, qc, workc) };
                    return Partial {
                        max_disp2: m,
                        ..Default::default()
                    };
                }
                Partial {
                    max_disp2: drift_chunk(&ctx, base, xc, vc, wc, qc, workc),
                    ..Default::default()
                }
            })
            .collect_into_vec(&mut self.scratch.partials);
        fold_partials(&self.scratch.partials).max_disp2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drift4_is_drift_one_bit_for_bit() {
        // a small LCG: positions near the periodic faces (some cross them),
        // a few zero and a few large rotations, a few fixed particles
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let n = 203;
        let bx = PeriodicBox {
            lengths: [1.0, 0.8, 1.2],
            periodic: [true, true, false],
            tilt: [0.0; 3],
        };
        let v3 = |r: &mut dyn FnMut() -> f64, s: f64| Vector3::new(r() * s, r() * s, r() * s);
        let mut x: Vec<_> = (0..n)
            .map(|_| {
                let mut p = v3(&mut rnd, 2e-3);
                for a in 0..3 {
                    if rnd() > 0.0 {
                        p[a] += bx.lengths[a] * (rnd() + 0.5).floor().max(0.0);
                    }
                    p[a] = bx.wrap(p)[a];
                }
                p
            })
            .collect();
        let reference: Vec<_> = x.iter().map(|p| bx.wrap(p + v3(&mut rnd, 1e-3))).collect();
        let mut v: Vec<_> = (0..n).map(|_| v3(&mut rnd, 1.0)).collect();
        let mut w: Vec<_> = (0..n)
            .map(|k| match k % 17 {
                0 => Vector3::zeros(),
                1 => v3(&mut rnd, 1e3),
                _ => v3(&mut rnd, 10.0),
            })
            .collect();
        let mut q: Vec<_> = (0..n)
            .map(|_| UnitQuaternion::from_scaled_axis(v3(&mut rnd, 3.0)))
            .collect();
        let force: Vec<_> = (0..n).map(|_| v3(&mut rnd, 1e-3)).collect();
        let torque: Vec<_> = (0..n).map(|_| v3(&mut rnd, 1e-6)).collect();
        let hm: Vec<_> = (0..n).map(|_| 0.3 + rnd()).collect();
        let hi: Vec<_> = (0..n).map(|_| 20.0 + rnd()).collect();
        let ft: Vec<_> = (0..n).map(|k| k % 29 == 3).collect();
        let fr: Vec<_> = (0..n).map(|k| k % 31 == 5).collect();
        let zeros = vec![Vector3::zeros(); n];
        let c = DriftCtx {
            force: &force,
            torque: &torque,
            hm: &hm,
            hi: &hi,
            ft: &ft,
            fr: &fr,
            ef: &zeros,
            et: &zeros,
            external: false,
            reference: &reference,
            bx,
            dt: 1e-4,
            cell: None,
        };
        let (mut x1, mut v1, mut w1, mut q1) = (x.clone(), v.clone(), w.clone(), q.clone());
        let mut work1 = vec![1.0; n];
        let mut m1 = 0.0f64;
        for k in 0..n {
            let d2 = drift_one(
                &c,
                k,
                &mut x1[k],
                &mut v1[k],
                &mut w1[k],
                &mut q1[k],
                &mut work1[k],
            );
            m1 = m1.max(d2);
        }
        // the lanes take a regular group
        let (mut x4, mut v4, mut w4, mut q4) = (x.clone(), v.clone(), w.clone(), q.clone());
        let mut m4 = F4::splat(0.0);
        let r = 8..12;
        assert!(drift4(
            &c,
            8,
            &mut x4[r.clone()],
            &mut v4[r.clone()],
            &mut w4[r.clone()],
            &mut q4[r.clone()],
            &mut [0.0; 4],
            &mut m4
        ));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx") {
            let (mut x4, mut v4, mut w4, mut q4) = (x.clone(), v.clone(), w.clone(), q.clone());
            let mut work = vec![1.0; n];
            // SAFETY: the CPU has AVX (checked just above).
            let m =
                unsafe { drift_chunk_avx(&c, 0, &mut x4, &mut v4, &mut w4, &mut q4, &mut work) };
            assert_eq!(m.to_bits(), m1.to_bits());
            assert_eq!(x4, x1);
            assert_eq!(q4, q1);
        }
        let mut work = vec![1.0; n];
        let m = drift_chunk(&c, 0, &mut x, &mut v, &mut w, &mut q, &mut work);
        let bits = |a: &[Vector3<f64>]| {
            a.iter()
                .flat_map(|p| p.iter().map(|c| c.to_bits()))
                .collect::<Vec<_>>()
        };
        let qbits = |a: &[UnitQuaternion<f64>]| {
            a.iter()
                .flat_map(|p| p.coords.iter().map(|c| c.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&x), bits(&x1));
        assert_eq!(bits(&v), bits(&v1));
        assert_eq!(bits(&w), bits(&w1));
        assert_eq!(qbits(&q), qbits(&q1));
        assert_eq!(work, work1);
        assert_eq!(m.to_bits(), m1.to_bits());
    }

    #[test]
    fn rotate_by_matches_exponential_map() {
        let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, -0.2, 0.9));
        for dth in [
            Vector3::new(1e-3, -2e-3, 4e-3),
            Vector3::new(0.2, 0.1, -0.3),
            Vector3::zeros(),
        ] {
            let want = UnitQuaternion::from_scaled_axis(dth) * q0;
            assert!(rotate_by(&q0, &dth).angle_to(&want) < 1e-14);
        }
    }
}
