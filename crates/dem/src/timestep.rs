//! The stable time step of the explicit scheme.
//!
//! For one contact seen as a damped oscillator of mass m, stiffness k and dashpot η
//! (ω = √(k/m), ζ = η / (2√(k m))), the semi-implicit Euler step used by the world is
//! stable when h ω < 2(√(1+ζ²) − ζ) (from the eigenvalues of its one-step map; see
//! `docs/dem-integration.md`). Damping at or above critical, as in Table 2, makes this
//! bound much tighter than the undamped 2/ω. The tangential spring acts on the contact
//! point, whose effective mass also includes the spheres' rotational inertia
//! (1/m_t = Σ (1/m + l²/I)). A particle in several contacts at once sees a stiffer
//! system; the world multiplies the single-contact bound by a safety factor.

/// Largest stable step (s) of one damped contact oscillator.
pub fn oscillator_limit(k: f64, eta: f64, mass: f64) -> f64 {
    let omega = (k / mass).sqrt();
    let zeta = eta / (2.0 * (k * mass).sqrt());
    2.0 * ((1.0 + zeta * zeta).sqrt() - zeta) / omega
}

/// The contact that limits the step, and its numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct StepLimit {
    /// Stable step including the safety factor (s).
    pub dt: f64,
    /// Single-contact limit before the safety factor (s).
    pub single_contact: f64,
    /// The safety factor applied.
    pub safety: f64,
    /// What limits it, in words with the numbers.
    pub reason: String,
}

/// One candidate contact: a stiffness, dashpot and effective mass.
#[derive(Clone, Debug)]
pub(crate) struct Candidate {
    pub k: f64,
    pub eta: f64,
    pub mass: f64,
    pub label: String,
}

/// The smallest limit over the candidates, times `safety`.
pub(crate) fn limit(candidates: &[Candidate], safety: f64) -> StepLimit {
    let mut best = StepLimit {
        dt: f64::INFINITY,
        single_contact: f64::INFINITY,
        safety,
        reason: "no contacts possible".into(),
    };
    for c in candidates {
        let h = oscillator_limit(c.k, c.eta, c.mass);
        if h < best.single_contact {
            best = StepLimit {
                dt: h * safety,
                single_contact: h,
                safety,
                reason: format!(
                    "{}: k = {:.4e} N/m, eta = {:.4e} N s/m, effective mass {:.4e} kg, single-contact limit {:.4e} s, safety factor {}",
                    c.label, c.k, c.eta, c.mass, h, safety
                ),
            };
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound must match the eigenvalues of the one-step map of a damped oscillator
    /// integrated by semi-implicit Euler: just below it the map contracts, just above it
    /// an eigenvalue leaves the unit disc.
    #[test]
    fn limit_matches_eigenvalues_of_the_step_map() {
        for &(k, eta, m) in &[
            (8910.0, 1.9, 5.5e-5),
            (3180.0, 1.14, 1.57e-5),
            (1.0, 0.0, 1.0),
        ] {
            let h = oscillator_limit(k, eta, m);
            let spectral_radius = |h: f64| {
                // x' = x + h v', v' = v + h(-k x - eta v)/m
                let a = [
                    [1.0 - h * h * k / m, h * (1.0 - h * eta / m)],
                    [-h * k / m, 1.0 - h * eta / m],
                ];
                let tr = a[0][0] + a[1][1];
                let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
                let disc = tr * tr / 4.0 - det;
                if disc >= 0.0 {
                    (tr / 2.0).abs() + disc.sqrt()
                } else {
                    det.sqrt()
                }
            };
            assert!(spectral_radius(h * 0.999) <= 1.0 + 1e-12, "k={k}");
            assert!(spectral_radius(h * 1.001) > 1.0, "k={k}");
        }
    }

    #[test]
    fn undamped_limit_is_two_over_omega() {
        let h = oscillator_limit(4.0, 0.0, 1.0);
        assert!((h - 1.0).abs() < 1e-15);
    }
}
