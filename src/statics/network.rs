//! The bonded network linearised about its initial configuration: which
//! body moves how (free, held by the bottom platen, driven by the top
//! platen, or left out as floppy), and its elements (bonds, and every pair
//! close enough to touch during the load, with the linear contact).
//!
//! Bodies are the spheres `0..n` followed by the walls. Normals, levers and
//! gaps are those of the initial state, as the explicit laws compute them
//! (minimum image across the periodic sides, contact point in the middle
//! of the gap), and stay fixed: the solve is small-strain.

use super::StaticsError;
use super::linear_bond::{BondSpring, LinearBond};
use crate::dem::System;
use crate::dem::laws::{LinearContact, PairKind};
use crate::experiment::setup::Member;
use crate::space::CellList;
use crate::space::PeriodicBox;
use nalgebra::Vector3;

/// How a body moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Motion {
    /// Six unknowns starting at this degree of freedom (u then theta).
    Free(usize),
    /// Held at zero (the bottom platen, its grip spheres and wall).
    Fixed,
    /// Moved by the top platen: u = (0, 0, -delta), no rotation.
    Platen,
    /// Floppy: in no bonded cluster held by a platen; carries no load and
    /// is left out of the solve with all its pairs.
    Excluded,
}

/// The kinematics of a pair, fixed at the initial state.
#[derive(Debug, Clone, Copy)]
pub struct Link {
    /// Body 1.
    pub a: usize,
    /// Body 2 (a sphere or a wall).
    pub b: usize,
    /// Unit normal from body 1 to body 2.
    pub normal: Vector3<f64>,
    /// x_c - x_a = lever_a n, m.
    pub lever_a: f64,
    /// x_c - x_b = -lever_b n, m.
    pub lever_b: f64,
    /// Initial gap, m (negative in overlap).
    pub gap: f64,
}

/// One bond.
#[derive(Debug, Clone, Copy)]
pub struct BondElement {
    /// Its index in the system's bond list.
    pub bond: usize,
    /// Geometry.
    pub link: Link,
    /// Springs and strength constants.
    pub spring: BondSpring,
}

/// One pair that may touch: a linear contact, active only in compression.
#[derive(Debug, Clone, Copy)]
pub struct ContactElement {
    /// Geometry; `link.gap` is the initial gap (0 for touching pairs).
    pub link: Link,
    /// kn, N/m.
    pub kn: f64,
    /// ks, N/m.
    pub ks: f64,
    /// Whether the pair is also bonded (the contact in parallel).
    pub bonded: bool,
}

/// Spheres by role in the solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SphereCounts {
    /// In bonded clusters that join both platens.
    pub load_bearing: usize,
    /// In bonded clusters held by one platen only (kept: they move with it
    /// and their contacts may carry load).
    pub dangling: usize,
    /// Gripped by a platen (prescribed).
    pub gripped: usize,
    /// Floppy: rattlers and clusters held by no platen (left out).
    pub floppy: usize,
}

/// Settings of the linearisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetworkOptions {
    /// Pairs with |gap| below this times R are touching: gap taken as 0
    /// (SHS contacts sit at |gap| < 1e-9 d).
    pub touch_tolerance: f64,
    /// Pairs (and sphere-wall pairs) with a gap below this times R get a
    /// contact element; farther pairs are checked after the solve.
    pub contact_range: f64,
}

impl Default for NetworkOptions {
    fn default() -> Self {
        Self {
            touch_tolerance: 1e-6,
            contact_range: 0.25,
        }
    }
}

/// The linearised network.
#[derive(Debug, Clone)]
pub struct Network {
    /// Motion of every body (spheres, then walls).
    pub motion: Vec<Motion>,
    /// Unknowns (6 per free sphere).
    pub dofs: usize,
    /// Bonds between bodies that are not both excluded or both held alike.
    pub bonds: Vec<BondElement>,
    /// Candidate contacts (sphere-sphere, then sphere-wall).
    pub contacts: Vec<ContactElement>,
    /// External force and torque on the free unknowns (the system's
    /// constant loads), N and N m.
    pub external: Vec<f64>,
    /// Coulomb coefficient of the contacts.
    pub friction: f64,
    /// Spheres by role.
    pub spheres: SphereCounts,
    /// Pairs (sphere-sphere within one radius, sphere-wall within two)
    /// beyond `contact_range`: not modelled, checked after the solve.
    pub far_pairs: Vec<Link>,
    /// Reference radius (largest sphere), m.
    pub radius: f64,
    /// Number of spheres.
    pub n_spheres: usize,
}

/// The root of `i` in a union-find forest (with path halving).
pub(super) fn root(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn link_between(bx: &PeriodicBox, x: &[Vector3<f64>], r: &[f64], a: usize, b: usize) -> Link {
    let d = bx.delta(&x[a], &x[b]);
    let dist = d.norm();
    let normal = if dist > 0.0 { d / dist } else { Vector3::z() };
    let gap = dist - r[a] - r[b];
    Link {
        a,
        b,
        normal,
        lever_a: r[a] + 0.5 * gap,
        lever_b: r[b] + 0.5 * gap,
        gap,
    }
}

impl Network {
    /// Linearise `sim` with platen membership `member` (the specimen's:
    /// bottom grips held, top grips driven). Walls at rest are held, moving
    /// walls follow the top platen. Touch seating has no grips: then a
    /// cluster counts as held by a platen when one of its spheres touches
    /// that platen's wall.
    pub fn new<B: LinearBond>(
        sim: &System<LinearContact, B>,
        member: &[Member],
        opts: &NetworkOptions,
    ) -> Result<Self, StaticsError> {
        let st = sim.state();
        let n = st.position.len();
        if member.len() != n {
            return Err(StaticsError::Input(format!(
                "{} platen memberships for {n} spheres",
                member.len()
            )));
        }
        let bx = sim.periodic_box();
        let walls = sim.walls();
        let x = &st.position;
        let rad = &st.radius;
        let r_ref = rad.iter().copied().fold(0.0, f64::max);
        let tol = opts.touch_tolerance * r_ref;
        for w in walls {
            if w.velocity.z > 0.0 {
                return Err(StaticsError::Input(
                    "a wall moving up: the static solve drives the top platen down".into(),
                ));
            }
        }
        let wall_motion: Vec<Motion> = walls
            .iter()
            .map(|w| {
                if w.velocity.z == 0.0 {
                    Motion::Fixed
                } else {
                    Motion::Platen
                }
            })
            .collect();

        // bonded clusters and the platens that hold them
        let bond_pairs: Vec<(usize, usize, usize)> = sim
            .bonds()
            .enumerate()
            .filter(|(_, b)| b.intact)
            .map(|(k, b)| (k, b.i as usize, b.j as usize))
            .collect();
        let mut parent: Vec<usize> = (0..n).collect();
        for &(_, i, j) in &bond_pairs {
            let (a, b) = (root(&mut parent, i), root(&mut parent, j));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
        let mut held_bottom = vec![false; n];
        let mut held_top = vec![false; n];
        let gripped = member.iter().any(|&m| m != Member::Free);
        for i in 0..n {
            let c = root(&mut parent, i);
            match member[i] {
                Member::Bottom => held_bottom[c] = true,
                Member::Top => held_top[c] = true,
                Member::Free if !gripped => {
                    for (w, m) in walls.iter().zip(&wall_motion) {
                        if w.distance(&x[i]) - rad[i] < tol {
                            match m {
                                Motion::Platen => held_top[c] = true,
                                _ => held_bottom[c] = true,
                            }
                        }
                    }
                }
                Member::Free => {}
            }
        }
        let mut motion = Vec::with_capacity(n + walls.len());
        let mut spheres = SphereCounts::default();
        let mut dofs = 0;
        for (i, &mi) in member.iter().enumerate() {
            let c = root(&mut parent, i);
            let m = match mi {
                Member::Bottom => {
                    spheres.gripped += 1;
                    Motion::Fixed
                }
                Member::Top => {
                    spheres.gripped += 1;
                    Motion::Platen
                }
                Member::Free => {
                    let (b, t) = (held_bottom[c], held_top[c]);
                    // with grips a cluster held by one platen is rigidly
                    // fixed to it; with walls only it would float
                    let keep = (b && t) || (gripped && (b || t));
                    if b && t {
                        spheres.load_bearing += 1;
                    } else if keep {
                        spheres.dangling += 1;
                    } else {
                        spheres.floppy += 1;
                    }
                    if keep {
                        dofs += 6;
                        Motion::Free(dofs - 6)
                    } else {
                        Motion::Excluded
                    }
                }
            };
            motion.push(m);
        }
        motion.extend(wall_motion.iter().copied());

        let modelled = |a: usize, b: usize| {
            let (ma, mb) = (motion[a], motion[b]);
            !matches!(ma, Motion::Excluded)
                && !matches!(mb, Motion::Excluded)
                && (matches!(ma, Motion::Free(_)) || matches!(mb, Motion::Free(_)) || ma != mb)
        };

        let bond_law = sim.bond_law();
        let states: Vec<&B::State> = sim.bonds().map(|b| &b.state).collect();
        let mut bonds = Vec::new();
        let mut bonded = std::collections::HashSet::new();
        for &(k, i, j) in &bond_pairs {
            bonded.insert((i.min(j), i.max(j)));
            if !modelled(i, j) {
                continue;
            }
            bonds.push(BondElement {
                bond: k,
                link: link_between(bx, x, rad, i, j),
                spring: bond_law.spring(states[k]),
            });
        }

        let law = sim.contact_law();
        let range = opts.contact_range * r_ref;
        let far_range = r_ref; // pairs up to one radius apart are checked after the solve
        let cut = 2.0 * r_ref + far_range;
        let (zlo, zhi) = x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.z), a.1.max(p.z))
        });
        let mut cells = CellList::new(bx, cut, [0.0, 0.0, zlo], [0.0, 0.0, zhi]);
        cells.rebuild(x);
        let mut contacts = Vec::new();
        let mut far_pairs = Vec::new();
        for i in 0..n {
            cells.for_each_near(&x[i], |j| {
                if j <= i || !modelled(i, j) {
                    return;
                }
                let mut link = link_between(bx, x, rad, i, j);
                if link.gap >= far_range {
                    return;
                }
                if link.gap >= range {
                    far_pairs.push(link);
                    return;
                }
                if link.gap.abs() < tol {
                    link.gap = 0.0;
                }
                let kn = law.kn(PairKind::SphereSphere, rad[i], rad[j]);
                contacts.push(ContactElement {
                    link,
                    kn,
                    ks: kn / law.kappa,
                    bonded: bonded.contains(&(i, j)),
                });
            });
        }
        for (w_idx, w) in walls.iter().enumerate() {
            let b = n + w_idx;
            for i in 0..n {
                if !modelled(i, b) {
                    continue;
                }
                let dist = w.distance(&x[i]);
                let mut gap = dist - rad[i];
                if gap >= 2.0 * far_range {
                    continue;
                }
                if gap.abs() < tol {
                    gap = 0.0;
                }
                let link = Link {
                    a: i,
                    b,
                    normal: Vector3::new(0.0, 0.0, w.normal.z),
                    lever_a: rad[i] + 0.5 * gap,
                    lever_b: 0.5 * gap,
                    gap,
                };
                if gap >= range {
                    far_pairs.push(link);
                    continue;
                }
                let kn = law.kn(PairKind::SphereWall, rad[i], 0.0);
                contacts.push(ContactElement {
                    link,
                    kn,
                    ks: kn / law.kappa,
                    bonded: false,
                });
            }
        }

        let mut external = vec![0.0; dofs];
        for (i, &mi) in motion.iter().take(n).enumerate() {
            if let Motion::Free(d) = mi {
                for c in 0..3 {
                    external[d + c] = st.external_force[i][c];
                    external[d + 3 + c] = st.external_torque[i][c];
                }
            }
        }
        Ok(Self {
            motion,
            dofs,
            bonds,
            contacts,
            external,
            friction: law.friction,
            spheres,
            far_pairs,
            radius: r_ref,
            n_spheres: n,
        })
    }
}
