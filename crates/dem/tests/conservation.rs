//! Conservation laws: momentum with contacts only, energy without dissipation.

mod common;

use carve_dem::{
    ContactLaw, ContactParams, DampingModel, RollingModel, TangentialModel, WorldConfig,
};
use common::*;
use glam::DVec3;

fn no_gravity(law: ContactLaw, dt: f64) -> WorldConfig {
    WorldConfig::default()
        .with_gravity(DVec3::ZERO)
        .with_dt(dt)
        .with_law(law)
}

/// With gravity and walls off, a colliding cloud (friction, damping, no rolling
/// resistance) conserves total linear and angular momentum to round-off.
#[test]
fn colliding_cloud_conserves_momentum() {
    let law = ContactLaw::default().with_rolling(RollingModel::None);
    let p = ContactParams::paper_particle().with_friction(0.5);
    let ps = cloud(6, 2.05 * R, 0.5, 7);
    let mut w = world(no_gravity(law, 1e-5), p, ps, vec![]);
    let p0 = w.particles().linear_momentum();
    let l0 = w.particles().angular_momentum();
    let mut contacts = 0;
    for _ in 0..3_000 {
        contacts += w.step().unwrap().pair_contacts;
    }
    assert!(
        contacts > 1_000,
        "the cloud must actually collide ({contacts} contact-steps)"
    );
    let p1 = w.particles().linear_momentum();
    let l1 = w.particles().angular_momentum();
    let scale_p = 216.0 * M * 0.5;
    let scale_l = scale_p * 0.1;
    assert!(
        (p1 - p0).length() < 1e-12 * scale_p,
        "linear momentum drift {:e}",
        (p1 - p0).length()
    );
    assert!(
        (l1 - l0).length() < 1e-11 * scale_l,
        "angular momentum drift {:e}",
        (l1 - l0).length()
    );
    // And the kinetic energy went down: the contacts dissipate.
    assert!(w.particles().kinetic_energy() < 0.9 * 0.5 * 216.0 * M * 0.25);
}

/// Rolling resistance takes angular momentum away (it resists spin) but linear momentum
/// is still conserved.
#[test]
fn rolling_resistance_conserves_linear_momentum_only() {
    let law = ContactLaw::default().with_rolling(RollingModel::PaperThreshold);
    let p = ContactParams::paper_particle()
        .with_friction(0.5)
        .with_mu_roll(0.05);
    let ps = cloud(5, 2.05 * R, 0.5, 11);
    let mut w = world(no_gravity(law, 1e-5), p, ps, vec![]);
    let p0 = w.particles().linear_momentum();
    w.run(3_000).unwrap();
    assert!((w.particles().linear_momentum() - p0).length() < 1e-12 * 125.0 * M * 0.5);
}

/// With damping and friction off, total energy (kinetic + spring) stays within a bound
/// set by the step: semi-implicit Euler is symplectic, so the error stays bounded
/// instead of drifting.
#[test]
fn energy_is_conserved_without_dissipation() {
    let law = ContactLaw::default()
        .with_damping(DampingModel::None)
        .with_tangential(TangentialModel::None)
        .with_rolling(RollingModel::None);
    let p = ContactParams::paper_particle()
        .with_friction(0.0)
        .with_eta_n(0.0)
        .with_eta_s(0.0);
    // Contact time π √(m_eff / k_n) ≈ 2.5e-4 s; 1e-6 s resolves it with 250 steps.
    let ps = cloud(5, 2.05 * R, 0.5, 3);
    let mut w = world(no_gravity(law, 1e-6), p, ps, vec![]);
    let e0 = w.particles().kinetic_energy() + w.elastic_energy();
    let mut worst: f64 = 0.0;
    let mut contacts = 0;
    for _ in 0..20 {
        for _ in 0..1_000 {
            contacts += w.step().unwrap().pair_contacts;
        }
        let e = w.particles().kinetic_energy() + w.elastic_energy();
        worst = worst.max(((e - e0) / e0).abs());
    }
    assert!(contacts > 2_000, "must collide: {contacts}");
    assert!(worst < 2e-3, "relative energy error {worst:e}");
}

/// The same cloud with Table 2's damping loses energy monotonically (no contact can
/// create energy).
#[test]
fn damped_contacts_only_dissipate() {
    let p = ContactParams::paper_particle();
    let ps = cloud(5, 2.05 * R, 0.5, 5);
    let mut w = world(no_gravity(ContactLaw::default(), 1e-5), p, ps, vec![]);
    let mut last = w.particles().kinetic_energy() + w.elastic_energy();
    for _ in 0..50 {
        w.run(40).unwrap();
        let e = w.particles().kinetic_energy() + w.elastic_energy();
        assert!(
            e <= last * (1.0 + 1e-9),
            "energy rose from {last:e} to {e:e}"
        );
        last = e;
    }
}
