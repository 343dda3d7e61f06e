//! The particle pass, after the pair pass: per particle its wall contacts,
//! the loads from pairs of other chunks (from their slots, in CSR order),
//! its wall and external loads, local damping, then the second half kick
//! with the work of prescribed motion and the finite check. The wall forces
//! and the walls' dissipation and largest overlap are reduced in the same
//! pass (fixed chunks of particles).

use super::chunks::{CHUNK, MAX_WALLS, Partial, fold_partials};
use super::integrate::second_half_kick;
use super::kinematics::sphere_wall;
use super::pairs::PairTotals;
use super::{Slot, System};
use crate::dem::laws::{BondLaw, ContactLaw, PairForce};
use crate::dem::neighbor::Csr;
use crate::dem::state::ParticleState;
use crate::dem::walls::Wall;
use nalgebra::Vector3;
use rayon::prelude::*;

/// Shared inputs of the particle pass.
struct ParticleCtx<'a, C> {
    /// The state without velocities, forces and torques (moved out for the
    /// pass).
    st: &'a ParticleState,
    cl: &'a C,
    walls: &'a [Wall],
    /// Wall slots per particle.
    stride: usize,
    dt: f64,
    /// Local damping coefficient (0: off).
    alpha: f64,
    // plain slices (not `&Vec`s): the loop keeps their pointers in
    // registers instead of reloading them through the Vec per term
    bond_out: &'a [PairForce],
    contact_out: &'a [Slot],
    bond_csr: &'a Csr,
    contact_csr: &'a Csr,
    external_force: &'a [Vector3<f64>],
    external_torque: &'a [Vector3<f64>],
    /// Some particle has an external load.
    external: bool,
    h_over_mass: &'a [f64],
    h_over_inertia: &'a [f64],
    /// Also the second half kick, the work and the finite check.
    kick: bool,
}

/// The contacts of particle `i` (velocities `v`, `w`) with the walls, into
/// its wall slots (`states`, `out`, `live`, one per wall); dissipation,
/// largest overlap and the force on each wall of the live ones added up.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_contacts<C: ContactLaw>(
    ctx: &ParticleCtx<'_, C>,
    i: usize,
    v: Vector3<f64>,
    w: Vector3<f64>,
    states: &mut [C::State],
    out: &mut [Slot],
    live: &mut [bool],
    diss: &mut f64,
    max_ov: &mut f64,
    wall_force: &mut [Vector3<f64>; MAX_WALLS],
) {
    let (st, cl) = (ctx.st, ctx.cl);
    for (wk, ((wall, s), (out, live))) in ctx
        .walls
        .iter()
        .zip(states.iter_mut())
        .zip(out.iter_mut().zip(live.iter_mut()))
        .enumerate()
    {
        let r1 = st.radius[i];
        let dist = wall.distance(&st.position[i]);
        let far = dist >= r1 + cl.range(r1, 0.0);
        if far && !*live {
            continue;
        }
        let k = sphere_wall(st, wall, i, dist, v, w, ctx.dt);
        let o = cl.evaluate(s, &k);
        *out = Slot {
            force: o.force,
            energy: o.energy,
            dissipated: o.dissipated,
            overlap_ratio: (-k.gap).max(0.0) / k.r1,
        };
        *live = !far || o.dissipated != 0.0;
        if *live {
            *diss += out.dissipated;
            *max_ov = max_ov.max(out.overlap_ratio);
            wall_force[wk] += out.force.force;
        }
    }
}

/// Cundall's local damping of one particle's loads `fi`, `ti` (velocities
/// `v`, `w`): each component reduced by alpha |F| sign(v); its dissipation
/// into `diss`. A sphere whose translation (rotation) is prescribed gets no
/// damping force (torque): nothing to damp, and a platen's reaction is read
/// from the loads on its gripped spheres, where a damping term would read
/// as stress.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn local_damping(
    alpha: f64,
    dt: f64,
    v: Vector3<f64>,
    w: Vector3<f64>,
    (fixed_translation, fixed_rotation): (bool, bool),
    fi: &mut Vector3<f64>,
    ti: &mut Vector3<f64>,
    diss: &mut f64,
) {
    let alpha_f = if fixed_translation { 0.0 } else { alpha };
    let alpha_t = if fixed_rotation { 0.0 } else { alpha };
    for a in 0..3 {
        let df = alpha_f * fi[a].abs();
        let dtq = alpha_t * ti[a].abs();
        fi[a] -= df * v[a].signum() * (v[a] != 0.0) as u8 as f64;
        ti[a] -= dtq * w[a].signum() * (w[a] != 0.0) as u8 as f64;
        *diss += (df * v[a].abs() + dtq * w[a].abs()) * dt;
    }
}

/// The particle pass over one chunk `c` of particles: forces `fc`, torques
/// `tc` (as the pair pass left them), velocities `vc`, `wc`, work `workc`
/// (the first half kick's), wall slots `wsc`, `woc`, `wlc`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn particle_chunk<C: ContactLaw>(
    ctx: &ParticleCtx<'_, C>,
    c: usize,
    fc: &mut [Vector3<f64>],
    tc: &mut [Vector3<f64>],
    vc: &mut [Vector3<f64>],
    wc: &mut [Vector3<f64>],
    workc: &mut [f64],
    wsc: &mut [C::State],
    woc: &mut [Slot],
    wlc: &mut [bool],
) -> Partial {
    let st = ctx.st;
    let (nw, stride, dt) = (ctx.walls.len(), ctx.stride, ctx.dt);
    let mut p = Partial::default();
    // in registers (not in `p`, which lives in memory)
    let (mut diss, mut max_ov) = (0.0f64, 0.0f64);
    let finite = |v: &Vector3<f64>| v.x.is_finite() && v.y.is_finite() && v.z.is_finite();
    for (ii, (((f, t), v), w)) in fc
        .iter_mut()
        .zip(tc.iter_mut())
        .zip(vc.iter_mut())
        .zip(wc.iter_mut())
        .enumerate()
    {
        let i = c * CHUNK + ii;
        let wr = ii * stride..ii * stride + nw;
        let (wss, wos, wls) = (&mut wsc[wr.clone()], &mut woc[wr.clone()], &mut wlc[wr]);
        wall_contacts(
            ctx,
            i,
            *v,
            *w,
            wss,
            wos,
            wls,
            &mut diss,
            &mut max_ov,
            &mut p.wall_force,
        );
        // the pair pass accumulated all but the loads from
        // earlier chunks (as body 2), added here from their slots
        let (mut fi, mut ti) = (*f, *t);
        for &k in ctx.bond_csr.of(i) {
            let b = &ctx.bond_out[k as usize];
            fi += b.force;
            ti += b.torque2;
        }
        for &k in ctx.contact_csr.of(i) {
            let c = &ctx.contact_out[k as usize].force;
            fi += c.force;
            ti += c.torque2;
        }
        for (slot, live) in wos[..nw].iter().zip(&wls[..nw]) {
            if *live {
                fi -= slot.force.force;
                ti += slot.force.torque1;
            }
        }
        if ctx.external {
            fi += ctx.external_force[i];
            ti += ctx.external_torque[i];
        }
        if ctx.alpha > 0.0 {
            let fixed = (st.fixed_translation[i], st.fixed_rotation[i]);
            local_damping(ctx.alpha, dt, *v, *w, fixed, &mut fi, &mut ti, &mut diss);
        }
        *f = fi;
        *t = ti;
        if ctx.kick {
            let work = &mut workc[ii];
            second_half_kick(
                st.fixed_translation[i],
                st.fixed_rotation[i],
                ctx.h_over_mass[i],
                ctx.h_over_inertia[i],
                dt,
                &fi,
                &ti,
                v,
                w,
                work,
            );
            p.work += *work;
            p.non_finite |= !(finite(&st.position[i]) && finite(v) && finite(w));
        }
    }
    p.dissipated = diss;
    p.max_overlap = max_ov;
    p
}

impl<C: ContactLaw, B: BondLaw> System<C, B> {
    /// The particle pass over `force` and `torque` (the state's, moved out,
    /// as the pair pass left them); with `kick` also the second half kick.
    /// The totals of the step (the pair pass's `pairs` added) go into
    /// `forces_totals`, the wall forces into `wall_forces`.
    pub(super) fn particle_pass(
        &mut self,
        force: &mut [Vector3<f64>],
        torque: &mut [Vector3<f64>],
        kick: bool,
        pairs: &PairTotals,
    ) {
        let stride = self.wall_stride();
        let mut velocity = std::mem::take(&mut self.state.velocity);
        let mut omega = std::mem::take(&mut self.state.angular_velocity);
        let ctx = ParticleCtx {
            st: &self.state,
            cl: &self.contact_law,
            walls: &self.walls,
            stride,
            dt: self.dt,
            alpha: self.solver.local_damping,
            bond_out: &self.scratch.bond_out,
            contact_out: &self.scratch.contact_out,
            bond_csr: &self.scratch.bond_csr,
            contact_csr: &self.scratch.contact_csr,
            external_force: &self.state.external_force,
            external_torque: &self.state.external_torque,
            external: self.scratch.external_loads,
            h_over_mass: &self.scratch.h_over_mass,
            h_over_inertia: &self.scratch.h_over_inertia,
            kick,
        };
        force
            .par_chunks_mut(CHUNK)
            .zip(torque.par_chunks_mut(CHUNK))
            .zip(velocity.par_chunks_mut(CHUNK))
            .zip(omega.par_chunks_mut(CHUNK))
            .zip(self.scratch.work_buf.par_chunks_mut(CHUNK))
            .zip(self.wall_states.par_chunks_mut(CHUNK * stride))
            .zip(self.scratch.wall_out.par_chunks_mut(CHUNK * stride))
            .zip(self.wall_live.par_chunks_mut(CHUNK * stride))
            .enumerate()
            .map(|(c, (((((((fc, tc), vc), wc), workc), wsc), woc), wlc))| {
                particle_chunk(&ctx, c, fc, tc, vc, wc, workc, wsc, woc, wlc)
            })
            .collect_into_vec(&mut self.scratch.partials);
        self.state.velocity = velocity;
        self.state.angular_velocity = omega;
        let mut tw = fold_partials(&self.scratch.partials);
        tw.dissipated += pairs.dissipated;
        tw.max_overlap = tw.max_overlap.max(pairs.max_overlap);
        for (w, wf) in self.wall_forces.iter_mut().enumerate() {
            *wf = tw.wall_force[w];
        }
        self.scratch.forces_totals = tw;
    }
}
