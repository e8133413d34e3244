//! What the pair pass reads of a partner, packed one particle to a cache line.
//!
//! The pair pass visits each owner's partners in list order; every partner costs a read
//! of its position, radius, velocity and material, and in the particle arrays
//! ([`crate::Particles`], one array per quantity) those are four cache lines per
//! partner, mostly missed (`docs/bench/README.md`, "the partners packed"). The copy
//! here holds them in one line. After a pair pass that computed pairs, the particle pass
//! writes the entry of each particle it moves; a pair pass with nothing to compute, and
//! every change of the particles outside a step (by hand, a restored state), mark the
//! copy stale, and the next pair pass that computes packs it afresh.

use glam::DVec3;

use crate::material::MaterialId;
use crate::par::*;
use crate::world::World;

use super::CHUNK;

/// One particle as the pair pass reads it: 64 bytes, aligned to a cache line.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub(crate) struct Kin {
    /// Position (m).
    pub x: DVec3,
    /// Radius (m).
    pub r: f64,
    /// Velocity (m/s).
    pub v: DVec3,
    /// Material index.
    pub mat: MaterialId,
    /// Whether every component of the angular velocity is +0 exactly (its bits are
    /// zero), so that the spin term of the relative velocity is `DVec3::ZERO.cross(n)`,
    /// the same bits as from the angular velocity itself.
    pub still: bool,
}

impl Kin {
    /// The entry of a particle at `x` (m) with radius `r` (m), velocity `v` (m/s),
    /// angular velocity `w` (rad/s) and material `mat`.
    #[inline(always)]
    pub(crate) fn of(x: DVec3, r: f64, v: DVec3, w: DVec3, mat: MaterialId) -> Kin {
        Kin {
            x,
            r,
            v,
            mat,
            still: (w.x.to_bits() | w.y.to_bits() | w.z.to_bits()) == 0,
        }
    }

    /// Whether two entries hold the same bits.
    #[cfg(debug_assertions)]
    fn same(&self, o: &Kin) -> bool {
        let bits = |k: &Kin| [k.x.x, k.x.y, k.x.z, k.r, k.v.x, k.v.y, k.v.z].map(f64::to_bits);
        bits(self) == bits(o) && self.mat == o.mat && self.still == o.still
    }
}

/// The packed copy of the particles, and whether it matches them.
#[derive(Clone, Debug)]
pub(crate) struct KinCopy {
    /// One entry per particle (a world's particle count never changes).
    pub items: Vec<Kin>,
    /// False after any change of the particles outside a step (and before the first):
    /// the next pair pass packs the copy afresh.
    pub fresh: bool,
}

impl KinCopy {
    /// A stale copy for `n` particles.
    pub(crate) fn stale(n: usize) -> KinCopy {
        KinCopy {
            items: vec![Kin::default(); n],
            fresh: false,
        }
    }
}

impl World {
    /// Makes the packed copy match the particles, packing it afresh when it is stale.
    pub(crate) fn refresh_kinematics(&mut self) {
        let p = &self.particles;
        let copy = &mut self.work.kin;
        if copy.fresh {
            // The particle pass kept it: in the crate's own tests, check that it did (every
            // particle of a small world at every step; a large one's in turn, about 4,096
            // a step, so that the check does not set the tests' time).
            #[cfg(debug_assertions)]
            let (n, stride) = (p.len(), (p.len() / 4096).max(1));
            #[cfg(debug_assertions)]
            for i in (self.steps as usize % stride..n).step_by(stride) {
                let k = Kin::of(
                    p.position[i],
                    p.radius[i],
                    p.velocity[i],
                    p.angular_velocity[i],
                    p.material[i],
                );
                debug_assert!(copy.items[i].same(&k), "packed kinematics of {i} stale");
            }
            return;
        }
        let (pos, rad, vel, omega, mat) = (
            &p.position[..],
            &p.radius[..],
            &p.velocity[..],
            &p.angular_velocity[..],
            &p.material[..],
        );
        copy.items
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, ks)| {
                for (l, k) in ks.iter_mut().enumerate() {
                    let i = c * CHUNK + l;
                    *k = Kin::of(pos[i], rad[i], vel[i], omega[i], mat[i]);
                }
            });
        copy.fresh = true;
    }
}

/// Asks the processor to bring the cache line of `item` close, ahead of a read that the
/// loop will make a few items later: a hint, which changes no result. The pair pass
/// reads its partners, and the particle pass its lower pairs' forces, in an order the
/// processor cannot guess from the addresses alone.
#[inline(always)]
pub(crate) fn prefetch<T>(item: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch loads nothing the program reads and cannot fault (the address
    // is a reference's besides); SSE is part of the x86-64 baseline.
    #[allow(unsafe_code, unused_unsafe)]
    unsafe {
        use core::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>((item as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = item;
}

#[cfg(test)]
pub(super) mod tests {
    use glam::DVec3;
    use proptest::prelude::*;

    use super::Kin;
    use crate::contact::{
        ContactLaw, FrictionCapNormal, RollingModel, TangentialModel, TangentialState,
    };
    use crate::{
        ContactParams, MaterialTable, ParticleSpec, Particles, PlaneWall, SleepConfig, World,
        WorldConfig,
    };

    /// 80 spheres stacked in a box, each layer pressing a little into the one below,
    /// under a law that lets them turn: pairs touch, some particles spin.
    fn pile() -> World {
        pile_under(
            ContactLaw::default().with_rolling(RollingModel::None),
            0.4,
            SleepConfig::default(),
        )
    }

    /// The pile of [`pile`] under `law`, with particle friction `mu` and sleeping
    /// `sleep`: the odd layers sit a fifth of a radius off the even ones, so the pile
    /// slumps, and contacts are made and broken as it does.
    pub(in crate::stage) fn pile_under(law: ContactLaw, mu: f64, sleep: SleepConfig) -> World {
        let cfg = WorldConfig {
            law,
            sleep,
            ..WorldConfig::default()
        };
        pile_in(cfg, mu, false)
    }

    /// [`pile_under`] under the configuration `cfg` (its law, sleeping, skin …), with
    /// every third particle of a second material when `mixed` (its pairs stiffer and
    /// with less friction), so that neighbouring pairs differ.
    pub(in crate::stage) fn pile_in(cfg: WorldConfig, mu: f64, mixed: bool) -> World {
        let r = 7e-3;
        let mut m = MaterialTable::new();
        let snow = m.add("snow");
        let base = ContactParams::paper_particle().with_friction(mu);
        m.set_pair(snow, snow, base).unwrap();
        // The one-material pile has one material in its table, as it always had.
        let ice = mixed.then(|| {
            let ice = m.add("ice");
            let stiffer = |f: f64| ContactParams {
                k_n: 1.5 * base.k_n,
                ..base.with_friction(f * mu)
            };
            m.set_pair(snow, ice, stiffer(0.8)).unwrap();
            m.set_pair(ice, ice, stiffer(0.6)).unwrap();
            ice
        });
        let mut ps = Particles::new();
        for k in 0..5 {
            for j in 0..4 {
                for i in 0..4 {
                    let x = DVec3::new(
                        r + i as f64 * 2.05 * r + 0.2 * r * (k % 2) as f64,
                        r + j as f64 * 2.05 * r,
                        r + k as f64 * 1.999 * r,
                    );
                    let mat = match ice {
                        Some(ice) if ps.len() % 3 == 2 => ice,
                        _ => snow,
                    };
                    ps.push(ParticleSpec::at_rest(x, r, 1.1e-4, mat)).unwrap();
                }
            }
        }
        let l = 4.0 * 2.05 * r + 0.2 * r + r;
        let walls = vec![
            PlaneWall::new(DVec3::ZERO, DVec3::Z, snow).unwrap(),
            PlaneWall::new(DVec3::ZERO, DVec3::X, snow).unwrap(),
            PlaneWall::new(DVec3::new(l, 0.0, 0.0), -DVec3::X, snow).unwrap(),
            PlaneWall::new(DVec3::ZERO, DVec3::Y, snow).unwrap(),
            PlaneWall::new(DVec3::new(0.0, l, 0.0), -DVec3::Y, snow).unwrap(),
        ];
        World::new(cfg, m, ps, walls, vec![]).unwrap()
    }

    /// The shipped carving bed's kind of law: the cap on spring and dashpot under the
    /// paper's rolling threshold, which with μ_r far above μ exerts no pair torque.
    pub(in crate::stage) fn carving_law() -> ContactLaw {
        ContactLaw::default()
            .with_tangential(TangentialModel::HistoryTotalCap)
            .with_rolling(RollingModel::PaperThreshold)
    }

    /// What the first world of [`slump_side_by_side`] went through.
    pub(in crate::stage) struct Slump {
        /// Entries that stopped touching between two steps of one list.
        pub broke: usize,
        /// The most pairs touching at once.
        pub most: usize,
        /// The most contacts sliding at once.
        pub slid: usize,
    }

    /// Steps `a` and `b` together `steps` times, each step's pair count and largest
    /// overlap ratio the same bits in both, and tells what `a` went through.
    pub(in crate::stage) fn slump_side_by_side(
        a: &mut World,
        b: &mut World,
        steps: usize,
    ) -> Slump {
        let mut seen = Slump {
            broke: 0,
            most: 0,
            slid: 0,
        };
        for _ in 0..steps {
            let builds = |w: &World| (w.work.list.builds, w.work.list.partial_builds);
            let (before, b0) = (a.work.list.touching.clone(), builds(a));
            let (sa, sb) = (a.step().unwrap(), b.step().unwrap());
            assert_eq!(sa.pair_contacts, sb.pair_contacts);
            assert_eq!(
                sa.max_overlap_ratio.to_bits(),
                sb.max_overlap_ratio.to_bits()
            );
            seen.most = seen.most.max(sa.pair_contacts);
            let sliding = a.work.list.history.iter().filter(|h| h.sliding).count();
            seen.slid = seen.slid.max(sliding);
            if builds(a) == b0 {
                let after = &a.work.list.touching;
                seen.broke += before
                    .iter()
                    .zip(after)
                    .filter(|(x, y)| **x && !**y)
                    .count();
            }
        }
        seen
    }

    pub(in crate::stage) fn bits(w: &World) -> Vec<u64> {
        let p = w.particles();
        p.position
            .iter()
            .chain(&p.velocity)
            .chain(&p.angular_velocity)
            .flat_map(|v| v.to_array())
            .map(f64::to_bits)
            .collect()
    }

    /// The copy the particle pass keeps gives the same run, bit for bit, as one packed
    /// afresh before every step, through changes by hand and a restored state; in the
    /// crate's debug builds `refresh_kinematics` also checks the kept copy against the
    /// particles at every step.
    #[test]
    fn kept_copy_runs_as_a_copy_packed_every_step() {
        let (mut kept, mut packed) = (pile(), pile());
        let mut saved = None;
        let mut contacts = 0;
        for step in 0..1200 {
            for (w, repack) in [(&mut kept, false), (&mut packed, true)] {
                if repack {
                    w.work.kin.fresh = false;
                }
                match step {
                    400 => saved = Some(w.state()),
                    600 => {
                        let p = w.particles_mut();
                        p.velocity[3] = DVec3::new(0.1, 0.0, 0.2);
                        p.angular_velocity[5] = DVec3::new(0.0, 30.0, 0.0);
                    }
                    900 => w.restore(saved.as_ref().unwrap()).unwrap(),
                    _ => {}
                }
                let st = w.step().unwrap();
                if !repack {
                    contacts += st.pair_contacts;
                }
            }
        }
        assert!(contacts > 10_000, "pairs touched: {contacts}");
        let p = kept.particles();
        let spinning = p
            .angular_velocity
            .iter()
            .filter(|w| **w != DVec3::ZERO)
            .count();
        assert!(spinning > 0, "some particles turn");
        assert_eq!(bits(&kept), bits(&packed));
    }

    /// The spin term of two particles that do not turn, made from zeros, has the bits
    /// that the angular velocities would give; a −0 component is not "still".
    #[test]
    fn still_means_plus_zero_and_its_spin_term_is_exact() {
        let k = Kin::of(DVec3::ONE, 1.0, DVec3::ONE, DVec3::ZERO, 3);
        assert_eq!((k.still, k.mat), (true, 3));
        let k = Kin::of(DVec3::ONE, 1.0, DVec3::ONE, DVec3::new(0.0, -0.0, 0.0), 3);
        assert!(!k.still);
        for n in [
            DVec3::new(0.6, -0.8, 0.0),
            DVec3::new(-0.48, 0.6, -0.64),
            DVec3::new(0.0, 0.0, -1.0),
        ] {
            let (li, lj) = (6.9e-3, 7.0e-3);
            let from_omegas = (li * DVec3::ZERO + lj * DVec3::ZERO).cross(n);
            let from_zeros = DVec3::ZERO.cross(n);
            assert_eq!(
                from_omegas.to_array().map(f64::to_bits),
                from_zeros.to_array().map(f64::to_bits)
            );
        }
    }

    proptest! {
        /// Where `never_torques` says so, the law's torque is zero for any contact, any
        /// history, sticking, slipping or pulling; the cap on the spring alone, whose
        /// dashpot may exceed μ F_n, is never assumed torque-free.
        #[test]
        fn never_torques_only_where_the_torque_is_zero(
            mu in 0.01f64..1.0,
            roll_factor in 2.0f64..200.0,
            n in prop::array::uniform3(-1.0f64..1.0),
            xi in prop::array::uniform3(-1e-3f64..1e-3),
            v in prop::array::uniform3(-3.0f64..3.0),
            delta in 1e-7f64..1e-3,
            lever in 1e-4f64..7e-3,
            steps in 1usize..20,
        ) {
            let n = DVec3::from_array(n);
            prop_assume!(n.length() > 0.1);
            let n = n.normalize();
            let p = ContactParams { mu_roll: roll_factor * mu, ..ContactParams::paper_particle().with_friction(mu) };
            let v = DVec3::from_array(v);
            for cap in [FrictionCapNormal::Compressive, FrictionCapNormal::Absolute] {
                let law = ContactLaw::default()
                    .with_tangential(TangentialModel::HistoryTotalCap)
                    .with_cap_normal(cap);
                prop_assert!(law.never_torques(&p));
                let mut state = TangentialState { xi: DVec3::from_array(xi), sliding: false };
                for _ in 0..steps {
                    let cf = law.force(&p, &mut state, n, delta, v, 1e-5);
                    prop_assert_eq!(law.torque(&cf, n, lever, p.mu_roll), DVec3::ZERO);
                }
            }
            let law = ContactLaw::default().with_tangential(TangentialModel::HistoryTotalCap);
            let spring_cap = ContactLaw::default();
            prop_assert!(!spring_cap.never_torques(&p));
            let thin = ContactParams { mu_roll: 1.5 * mu, ..p };
            prop_assert!(!law.never_torques(&thin));
        }
    }
}
