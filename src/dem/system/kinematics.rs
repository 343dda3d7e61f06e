//! Pair kinematics: what the laws see of a sphere pair or a sphere-wall
//! pair at the current step, one pair at a time or four in SIMD lanes (the
//! same operations lane by lane, so the same bits).

use crate::dem::laws::{
    PairKind, PairKinematics, PairKinematics4,
    simd::{F4, V4},
};
use crate::dem::state::ParticleState;
use crate::dem::walls::Wall;
use crate::space::PeriodicBox;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// The velocity gradient L of a deforming periodic cell (None: the box is
/// fixed). A pair's relative velocity then has the affine part L d of its
/// branch vector d on top of the peculiar velocities the particles carry,
/// which is also what makes images across a face move with the cell.
pub(super) type Flow<'a> = Option<&'a Matrix3<f64>>;

/// L d, written out in a fixed order ((l0 dx + l1 dy) + l2 dz per row) so
/// that the SIMD lanes of [`sphere_pair4_d`] give the same bits.
#[inline(always)]
pub(super) fn affine_velocity(l: &Matrix3<f64>, d: &Vector3<f64>) -> Vector3<f64> {
    let row = |r: usize| l[(r, 0)] * d.x + l[(r, 1)] * d.y + l[(r, 2)] * d.z;
    Vector3::new(row(0), row(1), row(2))
}

/// Kinematics of the sphere pair (i, j) with the minimum image.
#[inline(always)]
pub(super) fn sphere_pair(
    st: &ParticleState,
    bx: &PeriodicBox,
    flow: Flow<'_>,
    i: usize,
    j: usize,
    dt: f64,
) -> PairKinematics {
    let x1 = st.position[i];
    let d = bx.delta_wrapped(&x1, &st.position[j]);
    sphere_pair_d(st, flow, i, j, x1, d, dt)
}

/// [`sphere_pair`] with the minimum-image separation `d` = x2 - x1 given.
#[inline(always)]
pub(super) fn sphere_pair_d(
    st: &ParticleState,
    flow: Flow<'_>,
    i: usize,
    j: usize,
    x1: Vector3<f64>,
    d: Vector3<f64>,
    dt: f64,
) -> PairKinematics {
    let dist = d.norm();
    let normal = if dist > 0.0 {
        d * (1.0 / dist)
    } else {
        Vector3::z()
    };
    let (r1, r2) = (st.radius[i], st.radius[j]);
    let (v1, v2) = (st.velocity[i], st.velocity[j]);
    let gap = dist - r1 - r2;
    let (l1, l2) = (r1 + 0.5 * gap, r2 + 0.5 * gap);
    let (w1, w2) = (st.angular_velocity[i], st.angular_velocity[j]);
    // The spin terms use the branch vectors of the mid-step configuration
    // d - (v2 - v1) dt/2: with the half-step velocities this makes V_c dt the
    // displacement of a rigid motion to second order (the end-of-step branch
    // leaves an O((w dt)^2) tangential error per step, which accumulates to
    // O(w dt) over a large rotation and spoils objectivity).
    // With b1 = l1 n_mid, b2 = -l2 n_mid:
    // (v2 + w2 x b2) - (v1 + w1 x b1) = (v2 - v1) - (l1 w1 + l2 w2) x n_mid.
    let mut dv = v2 - v1;
    if let Some(l) = flow {
        dv += affine_velocity(l, &d);
    }
    let d_mid = d - dv * (0.5 * dt);
    let n_mid = d_mid * (1.0 / d_mid.norm().max(f64::MIN_POSITIVE));
    let rel_velocity = dv - (w1 * l1 + w2 * l2).cross(&n_mid);
    let (m1, m2) = (st.mass[i], st.mass[j]);
    PairKinematics {
        kind: PairKind::SphereSphere,
        normal,
        distance: dist,
        gap,
        r1,
        r2,
        lever1: l1,
        lever2: l2,
        rel_velocity,
        w1,
        w2,
        q1: st.orientation[i],
        q2: st.orientation[j],
        x1,
        x2: x1 + d,
        m_eff: m1 * m2 / (m1 + m2),
        dt,
    }
}

/// [`sphere_pair`] of four pairs in SIMD lanes, with the minimum-image
/// separations given (the same operations lane by lane, so the same bits);
/// `None` when some pair has coincident centres.
#[inline(always)]
pub(super) fn sphere_pair4_d(
    st: &ParticleState,
    flow: Flow<'_>,
    ij: [(usize, usize); 4],
    dl: [&Vector3<f64>; 4],
    dt: f64,
) -> Option<PairKinematics4> {
    let [(i0, j0), (i1, j1), (i2, j2), (i3, j3)] = ij;
    let (v, w, r, m) = (&st.velocity, &st.angular_velocity, &st.radius, &st.mass);
    let d = V4::gather(dl);
    let dist = d.dot(&d).sqrt();
    if dist.gt_mask(F4::splat(0.0)) != 0xF {
        return None;
    }
    let one = F4::splat(1.0);
    let normal = d.scale(one / dist);
    let r1 = F4([r[i0], r[i1], r[i2], r[i3]]);
    let r2 = F4([r[j0], r[j1], r[j2], r[j3]]);
    let gap = dist - r1 - r2;
    let half = F4::splat(0.5);
    let (l1, l2) = (r1 + half * gap, r2 + half * gap);
    let v1 = V4::gather([&v[i0], &v[i1], &v[i2], &v[i3]]);
    let v2 = V4::gather([&v[j0], &v[j1], &v[j2], &v[j3]]);
    let w1 = V4::gather([&w[i0], &w[i1], &w[i2], &w[i3]]);
    let w2 = V4::gather([&w[j0], &w[j1], &w[j2], &w[j3]]);
    // as in `sphere_pair_d`
    let mut dv = v2 - v1;
    if let Some(l) = flow {
        let row = |r: usize| {
            F4::splat(l[(r, 0)]) * d.x + F4::splat(l[(r, 1)]) * d.y + F4::splat(l[(r, 2)]) * d.z
        };
        dv = dv
            + V4 {
                x: row(0),
                y: row(1),
                z: row(2),
            };
    }
    let d_mid = d - dv.scale(F4::splat(0.5 * dt));
    let n_mid = d_mid.scale(one / d_mid.dot(&d_mid).sqrt().max_f64(f64::MIN_POSITIVE));
    let rel_velocity = dv - (w1.scale(l1) + w2.scale(l2)).cross(&n_mid);
    Some(PairKinematics4 {
        normal,
        distance: dist,
        gap,
        r1,
        r2,
        lever1: l1,
        lever2: l2,
        rel_velocity,
        w1,
        w2,
        m_eff: {
            let m1 = F4([m[i0], m[i1], m[i2], m[i3]]);
            let m2 = F4([m[j0], m[j1], m[j2], m[j3]]);
            m1 * m2 / (m1 + m2)
        },
        dt: F4::splat(dt),
    })
}

/// A [`PairKinematics4`] of zeros.
#[inline(always)]
pub(super) fn zero_kinematics4() -> PairKinematics4 {
    let z = F4::splat(0.0);
    let zv = V4 { x: z, y: z, z };
    PairKinematics4 {
        normal: zv,
        distance: z,
        gap: z,
        r1: z,
        r2: z,
        lever1: z,
        lever2: z,
        rel_velocity: zv,
        w1: zv,
        w2: zv,
        m_eff: z,
        dt: z,
    }
}

/// Lane `sl` of `src` into lane `dl` of `dst`.
#[inline(always)]
pub(super) fn copy_lane(dst: &mut PairKinematics4, dl: usize, src: &PairKinematics4, sl: usize) {
    macro_rules! f4 {
        ($($f:ident),*) => { $( dst.$f.0[dl] = src.$f.0[sl]; )* };
    }
    macro_rules! v4 {
        ($($f:ident),*) => { $(
            dst.$f.x.0[dl] = src.$f.x.0[sl];
            dst.$f.y.0[dl] = src.$f.y.0[sl];
            dst.$f.z.0[dl] = src.$f.z.0[sl];
        )* };
    }
    f4!(distance, gap, r1, r2, lever1, lever2, m_eff, dt);
    v4!(normal, rel_velocity, w1, w2);
}

/// Kinematics of sphere i against wall w, at distance `dist` from it
/// ([`Wall::distance`]); `v1`, `w1`: its velocity and angular velocity.
/// For a wall normal to z (zero x and y components of its vectors) the
/// same bits as the z-only formulas.
#[inline(always)]
pub(super) fn sphere_wall(
    st: &ParticleState,
    w: &Wall,
    i: usize,
    dist: f64,
    v1: Vector3<f64>,
    w1: Vector3<f64>,
    dt: f64,
) -> PairKinematics {
    let x1 = st.position[i];
    let r1 = st.radius[i];
    let normal = w.normal;
    let gap = dist - r1;
    let l1 = r1 + 0.5 * gap;
    let rel_velocity = w.velocity - (v1 + w1.cross(&(normal * l1)));
    PairKinematics {
        kind: PairKind::SphereWall,
        normal,
        distance: dist,
        gap,
        r1,
        r2: 0.0,
        lever1: l1,
        lever2: 0.5 * gap,
        rel_velocity,
        w1,
        w2: Vector3::zeros(),
        q1: st.orientation[i],
        q2: UnitQuaternion::identity(),
        x1,
        x2: x1 + normal * dist,
        m_eff: st.mass[i],
        dt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dem::laws::PairKinematics4;

    /// Every field of four pair kinematics as IEEE bits, lane by lane.
    fn bits(k: &PairKinematics4) -> Vec<u64> {
        let f = |x: &F4| x.0.map(f64::to_bits).to_vec();
        let v = |x: &V4| [f(&x.x), f(&x.y), f(&x.z)].concat();
        [
            v(&k.normal),
            f(&k.distance),
            f(&k.gap),
            f(&k.r1),
            f(&k.r2),
            f(&k.lever1),
            f(&k.lever2),
            v(&k.rel_velocity),
            v(&k.w1),
            v(&k.w2),
            f(&k.m_eff),
            f(&k.dt),
        ]
        .concat()
    }

    /// The four SIMD lanes of `sphere_pair4_d` give the bits of four
    /// scalar `sphere_pair_d` calls: overlapping, touching and separated
    /// pairs, unequal radii and masses, spinning spheres, a pair across a
    /// periodic face.
    #[test]
    fn four_lanes_are_four_scalar_pairs_bit_for_bit() {
        let bx = PeriodicBox::orthorhombic([1.0, 1.0, 1.0], [true, true, false]);
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut next = move || rng.random::<f64>();
        let n = 8;
        let mut st = ParticleState::default();
        for k in 0..n {
            let r = 0.02 + 0.01 * next();
            st.position.push(Vector3::new(next(), next(), next()) * 0.1);
            st.velocity
                .push(Vector3::new(next() - 0.5, next() - 0.5, next() - 0.5));
            st.angular_velocity
                .push(Vector3::new(next(), -next(), next()) * 20.0);
            st.orientation.push(UnitQuaternion::from_euler_angles(
                next(),
                next(),
                k as f64 * 0.1,
            ));
            st.radius.push(r);
            st.mass.push(2.0e3 * r * r * r * (1.0 + next()));
        }
        // one pair across the x face
        st.position[7].x = 0.99;
        let pairs = [(0, 1), (2, 5), (3, 4), (6, 7)];
        let ds: Vec<Vector3<f64>> = pairs
            .iter()
            .map(|&(i, j)| bx.delta_wrapped(&st.position[i], &st.position[j]))
            .collect();
        let dt = 1e-4;
        let four = sphere_pair4_d(&st, None, pairs, [&ds[0], &ds[1], &ds[2], &ds[3]], dt)
            .expect("no coincident centres");
        let scalar: Vec<PairKinematics> = pairs
            .iter()
            .zip(&ds)
            .map(|(&(i, j), d)| sphere_pair_d(&st, None, i, j, st.position[i], *d, dt))
            .collect();
        assert!(scalar.iter().any(|k| k.gap < 0.0) && scalar.iter().any(|k| k.gap > 0.0));
        assert!(ds[3].norm() < 0.2, "pair (6, 7) is near through the x face");
        let lanes = PairKinematics4::from_lanes(&[scalar[0], scalar[1], scalar[2], scalar[3]]);
        assert_eq!(bits(&four), bits(&lanes));
        // and a pair with coincident centres is refused, not divided by 0
        let zero = Vector3::zeros();
        assert!(sphere_pair4_d(&st, None, pairs, [&ds[0], &zero, &ds[2], &ds[3]], dt).is_none());
    }
}
