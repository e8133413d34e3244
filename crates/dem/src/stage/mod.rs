//! One time step, as a pipeline of named stages, each in its own file:
//!
//! 1. [`neighbours`]: refresh the neighbour list when it is stale (a particle moved more
//!    than half the skin, or the state was changed by hand) and read the wake requests
//!    of the last step;
//! 2. [`bodies`]: particle–mesh contacts of the particles near each body (parallel over
//!    candidates, summed onto each body in particle-index order);
//! 3. [`pairs`]: every touching pair once, from its owner's side, with its history
//!    (parallel over chunks of owners), results kept per list entry; it reads the
//!    partners from a packed copy of the particles ([`kinematics`]);
//! 4. [`integrate`]: each particle sums its pair forces, adds its walls, the body forces
//!    and gravity, and integrates (semi-implicit Euler) in place (parallel over
//!    fixed-size chunks; statistics reduced in chunk order);
//! 5. [`advance`]: bodies and walls advance, time and step count;
//! 6. [`check`]: the chunk statistics are reduced, blow-ups reported, and the list marked
//!    stale when any particle has moved more than half the skin.
//!
//! No force is scattered and every sum is taken in an order fixed by indices and chunk
//! boundaries, never by threads, so results are bit-identical whatever the thread count.
//! Everything these stages keep between steps that is not part of the solver's state
//! ([`crate::DemState`]) is workspace: rebuilt from the state when one is restored.

pub(crate) mod advance;
pub(crate) mod bodies;
pub(crate) mod check;
pub(crate) mod integrate;
pub(crate) mod kinematics;
pub(crate) mod neighbours;
pub(crate) mod pair_batch;
pub(crate) mod pairs;

#[cfg(feature = "serde")]
use serde::Serialize;

use crate::contact::{
    ContactLaw, DampingModel, FrictionCapNormal, NormalModel, RollingModel, TangentialModel,
};
use crate::error::DemError;
use crate::world::World;

/// Three copies of a pass: `$base`, compiled for the target's baseline, and on x86-64
/// `$wide`, compiled with AVX2 enabled, and `$widest`, with AVX-512 (F, DQ, VL) enabled
/// (`#[target_feature]`; the closures inside inherit it, so the per-chunk work handed to
/// rayon is compiled wide too). The body is the same tokens each time: Rust never fuses
/// a multiply and an add unless told to, so every copy computes the same bits; only the
/// width of the registers the compiler may use differs. `$wide` and `$widest` may be
/// called only where their instructions were detected ([`World::set_vector_units`]);
/// `$on`, also generated, calls the copy the world's `copy` chooses, so the `unsafe`
/// calls of every pass are here.
macro_rules! vector_copies {
    (
        $(#[$m:meta])*
        fn $on:ident / $base:ident / $wide:ident / $widest:ident <$L:ident: LawOf>
            (&mut $me:ident $(, $arg:ident: $ty:ty)* $(,)?) -> $ret:ty $body:block
    ) => {
        /// The pass in the copy for this processor's vector units.
        fn $on<$L: LawOf>(&mut $me $(, $arg: $ty)*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            #[allow(unsafe_code)]
            match $me.copy {
                // SAFETY: `copy` is `Avx512` only where the processor was found to have
                // AVX-512 F, DQ and VL, and `Avx2` only where it has AVX2
                // (`VectorUnits::copy`).
                $crate::stage::VectorCopy::Avx512 => return unsafe { $me.$widest($($arg),*) },
                $crate::stage::VectorCopy::Avx2 => return unsafe { $me.$wide($($arg),*) },
                $crate::stage::VectorCopy::Baseline => {}
            }
            $me.$base($($arg),*)
        }

        $(#[$m])*
        fn $base<$L: LawOf>(&mut $me $(, $arg: $ty)*) -> $ret $body

        // Safe functions with `#[target_feature]` (Rust 1.86): only calling them from
        // code compiled without the features is unsafe, in `$on` above.
        $(#[$m])*
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn $wide<$L: LawOf>(&mut $me $(, $arg: $ty)*) -> $ret $body

        // AVX-512's features are stable from Rust 1.89, the workspace's minimum.
        $(#[$m])*
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,avx512f,avx512dq,avx512vl")]
        fn $widest<$L: LawOf>(&mut $me $(, $arg: $ty)*) -> $ret $body
    };
}
pub(crate) use vector_copies;

/// Which vector instructions the hot passes of a step (pair contacts, integration) may
/// run with. Results are the same bits whichever runs (`docs/dem-integration.md`,
/// "Vector instructions"); only the speed differs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum VectorUnits {
    /// The widest the processor has (x86-64, detected at run time): AVX-512 (F, DQ and
    /// VL), else AVX2, else the target's baseline. The default.
    #[default]
    Detect,
    /// At most AVX2, even where AVX-512 is present: to compare the two, or on a
    /// processor that slows its clock for 512-bit work.
    Avx2,
    /// The target's baseline instructions only (SSE2 on x86-64), e.g. to check that
    /// every copy gives the same results.
    Baseline,
}

/// The copy of the hot passes that runs: [`VectorUnits`] resolved on this processor
/// ([`World::vector_units`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VectorCopy {
    /// Compiled for the target's baseline.
    Baseline,
    /// Compiled with AVX2 (four f64 to a register).
    Avx2,
    /// Compiled with AVX-512 F, DQ and VL (eight f64 to a register).
    Avx512,
}

impl VectorCopy {
    /// Whether it was compiled with AVX2 or wider (the bench records' `avx2`).
    pub fn wide(self) -> bool {
        self != VectorCopy::Baseline
    }

    /// Its name in records and reports: `baseline`, `avx2` or `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            VectorCopy::Baseline => "baseline",
            VectorCopy::Avx2 => "avx2",
            VectorCopy::Avx512 => "avx512",
        }
    }
}

/// The process's default for new worlds ([`VectorUnits::set_process_default`]):
/// 0 detect, 1 baseline, 2 AVX2 at most.
static PROCESS_DEFAULT: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

impl VectorUnits {
    /// Sets what every world built from now on in this process starts with (default
    /// [`VectorUnits::Detect`]); one world's own choice is [`World::set_vector_units`].
    /// For a program (a benchmark) that compares them without reaching into every
    /// world it builds.
    pub fn set_process_default(units: VectorUnits) {
        let code = match units {
            VectorUnits::Detect => 0,
            VectorUnits::Baseline => 1,
            VectorUnits::Avx2 => 2,
        };
        PROCESS_DEFAULT.store(code, std::sync::atomic::Ordering::Relaxed);
    }

    /// What new worlds start with ([`VectorUnits::set_process_default`]).
    pub fn process_default() -> VectorUnits {
        match PROCESS_DEFAULT.load(std::sync::atomic::Ordering::Relaxed) {
            1 => VectorUnits::Baseline,
            2 => VectorUnits::Avx2,
            _ => VectorUnits::Detect,
        }
    }

    /// The copy of the passes used on this processor under this choice.
    pub fn copy(self) -> VectorCopy {
        let (avx2, avx512) = detect();
        match self {
            VectorUnits::Baseline => VectorCopy::Baseline,
            VectorUnits::Avx2 | VectorUnits::Detect if !avx2 => VectorCopy::Baseline,
            VectorUnits::Detect if avx512 => VectorCopy::Avx512,
            VectorUnits::Avx2 | VectorUnits::Detect => VectorCopy::Avx2,
        }
    }
}

/// Whether this processor has AVX2, and AVX-512 F, DQ and VL (with AVX2).
#[cfg(target_arch = "x86_64")]
fn detect() -> (bool, bool) {
    let avx2 = std::arch::is_x86_feature_detected!("avx2");
    let avx512 = avx2
        && std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && std::arch::is_x86_feature_detected!("avx512vl");
    (avx2, avx512)
}

#[cfg(not(target_arch = "x86_64"))]
fn detect() -> (bool, bool) {
    (false, false)
}

/// Particles per work unit in the particle pass; fixed so that reductions do not depend
/// on the thread count.
pub(crate) const CHUNK: usize = 512;

/// Measurements of one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(Serialize))]
pub struct StepStats {
    /// Time at the end of the step (s).
    pub time: f64,
    /// Steps taken so far.
    pub step: u64,
    /// Kinetic energy of the free particles, translational and rotational (J).
    pub kinetic_energy: f64,
    /// Largest particle speed (m/s).
    pub max_speed: f64,
    /// Particle–particle contacts.
    pub pair_contacts: usize,
    /// Particle–wall contacts.
    pub wall_contacts: usize,
    /// Particle–body contacts.
    pub body_contacts: usize,
    /// Largest overlap as a fraction of the (smaller) radius.
    pub max_overlap_ratio: f64,
    /// Whether the neighbour list was rebuilt before this step.
    pub rebuilt: bool,
}

/// The largest overlap ratio seen, and on which particle (the lowest index on ties).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Worst {
    pub ratio: f64,
    pub particle: usize,
}

impl Worst {
    #[inline]
    pub(crate) fn take(&mut self, ratio: f64, particle: usize) {
        if ratio > self.ratio || (ratio == self.ratio && particle < self.particle) {
            self.ratio = ratio;
            self.particle = particle;
        }
    }
    #[inline]
    pub(crate) fn merge(mut self, o: Worst) -> Worst {
        self.take(o.ratio, o.particle);
        self
    }
}

#[derive(Clone, Copy, Default)]
/// What the particle pass measures per chunk.
pub(crate) struct ChunkStats {
    pub kinetic: f64,
    pub max_speed2: f64,
    pub max_disp2: f64,
    pub wall_contacts: usize,
    pub pair_contacts: usize,
    pub overlap: Worst,
    pub non_finite: Option<usize>,
}

/// Which contact law a pass is compiled for: the common ones are constants, so their
/// sub-model choices fold away; any other is read at run time.
#[derive(Clone, Copy)]
pub(crate) enum LawSel {
    Default,
    TotalCap,
    Any,
}

impl LawSel {
    #[inline]
    pub(crate) fn of(law: ContactLaw) -> Self {
        if law == DefaultLaw.law() {
            LawSel::Default
        } else if law == TotalCapLaw.law() {
            LawSel::TotalCap
        } else {
            LawSel::Any
        }
    }
}

/// A contact law known at compile time (or not).
/// Whether `law` exerts no pair torque for any pair of materials (`params`, every pair's
/// [`ContactLaw::never_torques`]): the pair pass then skips the law's test per pair, and
/// the particle pass gathers forces only.
pub(crate) fn torque_free(law: ContactLaw, params: &[crate::material::ContactParams]) -> bool {
    params.iter().all(|cp| law.never_torques(cp))
}

pub(crate) trait LawOf: Copy + Send + Sync {
    fn law(self) -> ContactLaw;
}

/// `ContactLaw::default()`: Hooke, literal Voigt dashpot, cap on the spring, the paper's
/// rolling law.
#[derive(Clone, Copy)]
pub(crate) struct DefaultLaw;

impl LawOf for DefaultLaw {
    #[inline(always)]
    fn law(self) -> ContactLaw {
        ContactLaw {
            normal: NormalModel::Hooke,
            damping: DampingModel::Viscous,
            tangential: TangentialModel::HistorySpringCap,
            rolling: RollingModel::PaperThreshold,
            cap_normal: FrictionCapNormal::Compressive,
        }
    }
}

/// The default law with the cap on spring + dashpot (LAMMPS `gran/hooke/history`'s
/// reading, with carve's μ·max(F_n, 0)).
#[derive(Clone, Copy)]
pub(crate) struct TotalCapLaw;

impl LawOf for TotalCapLaw {
    #[inline(always)]
    fn law(self) -> ContactLaw {
        ContactLaw {
            tangential: TangentialModel::HistoryTotalCap,
            ..DefaultLaw.law()
        }
    }
}

/// Any other law, read at run time.
#[derive(Clone, Copy)]
pub(crate) struct AnyLaw(pub ContactLaw);

impl LawOf for AnyLaw {
    #[inline(always)]
    fn law(self) -> ContactLaw {
        self.0
    }
}

impl World {
    /// Advances the world by one step of `config().dt`.
    pub fn step(&mut self) -> Result<StepStats, DemError> {
        self.on_pool(Self::step_here)
    }

    /// Takes `n` steps and returns the statistics of the last one.
    pub fn run(&mut self, n: u64) -> Result<StepStats, DemError> {
        self.on_pool(|w| {
            let mut last = StepStats::default();
            for _ in 0..n {
                last = w.step_here()?;
            }
            Ok(last)
        })
    }

    /// One step on the current thread pool.
    fn step_here(&mut self) -> Result<StepStats, DemError> {
        let rebuilt = self.refresh_neighbours();
        let (body_contacts, body_worst) = self.pass_bodies();
        let pairs = self.pass_pairs();
        let chunks = self.pass_particles(pairs);
        self.advance_walls_and_bodies();
        self.check(&chunks, body_contacts, body_worst, rebuilt)
    }
}
