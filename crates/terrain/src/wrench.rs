//! The linear spring model's wrench, eq. (5)–(6), computed several elements at a time.
//!
//! The elements' centres, normals and areas are held as columns (one array per
//! coordinate). In blocks of [`BLOCK`] elements, in stages:
//!
//! 1. every element's contact geometry (position, depth, facing, arm, velocity, the
//!    tangential velocity u and |u|² + v_s²), without a branch, so that the compiler puts
//!    neighbouring elements in the lanes of one vector instruction; without damping or
//!    hardness (the paper's eq. (5), Table 3's snow) the normal force too;
//! 2. with damping or a hardness, the normal force of each element that reaches the snow,
//!    one by one in element order (it reads the groove and records yields);
//! 3. the friction scales −μ F_R / √(|u|² + v_s²), several per instruction (square roots
//!    and divisions that do not wait on each other);
//! 4. the forces and moments of the elements in contact, summed in element order.
//!
//! Each element's arithmetic is operation for operation that of eq. (5)–(6) written out
//! element by element (the reference loop of `tests/spring.rs`), and the sums keep their
//! order, so the wrench is the same to the bit; only faster.

use glam::{DMat3, DVec3};

use carve_ride::{BoardState, Wrench};

use crate::spring::{ReactionDirection, SpringElement, SpringParams};
use crate::surface::Surface;

/// Elements per block: enough lanes for the vector units, few enough for the block's
/// columns (15 arrays of 64 numbers, 7.5 KB) to stay in the first-level cache.
const BLOCK: usize = 64;

/// The base elements as columns, board frame, in the elements' order.
#[derive(Debug, Clone, Default)]
pub(crate) struct ElementColumns {
    /// Centre, m.
    cx: Vec<f64>,
    cy: Vec<f64>,
    cz: Vec<f64>,
    /// Unit outward normal.
    nx: Vec<f64>,
    ny: Vec<f64>,
    nz: Vec<f64>,
    /// Area ΔA_p, m².
    area: Vec<f64>,
}

impl ElementColumns {
    pub(crate) fn new(elements: &[SpringElement]) -> Self {
        let col = |f: fn(&SpringElement) -> f64| elements.iter().map(f).collect::<Vec<f64>>();
        ElementColumns {
            cx: col(|e| e.centre.x),
            cy: col(|e| e.centre.y),
            cz: col(|e| e.centre.z),
            nx: col(|e| e.normal.x),
            ny: col(|e| e.normal.y),
            nz: col(|e| e.normal.z),
            area: col(|e| e.area),
        }
    }
}

/// One block's intermediate values, per element.
struct Lanes {
    /// Position on the slope (x, y), depth below the surface and penetration rate:
    /// what the normal force with damping or hardness reads.
    px: [f64; BLOCK],
    py: [f64; BLOCK],
    depth: [f64; BLOCK],
    rate: [f64; BLOCK],
    /// Below the surface's top, below the surface and facing it: the element reaches
    /// the snow (the normal force decides whether it touches).
    reaches: [bool; BLOCK],
    arm: [[f64; BLOCK]; 3],
    dir: [[f64; BLOCK]; 3],
    v_t: [[f64; BLOCK]; 3],
    f_r: [f64; BLOCK],
    /// |u|² + v_s², then the friction's scale −μ F_R / √(|u|² + v_s²).
    s: [f64; BLOCK],
    touches: [bool; BLOCK],
}

impl Default for Lanes {
    fn default() -> Self {
        Lanes {
            px: [0.0; BLOCK],
            py: [0.0; BLOCK],
            depth: [0.0; BLOCK],
            rate: [0.0; BLOCK],
            reaches: [false; BLOCK],
            arm: [[0.0; BLOCK]; 3],
            dir: [[0.0; BLOCK]; 3],
            v_t: [[0.0; BLOCK]; 3],
            f_r: [0.0; BLOCK],
            s: [0.0; BLOCK],
            touches: [false; BLOCK],
        }
    }
}

/// The wrench (force, moment about the centre of mass, slope frame) of the elements in
/// `cols` on `surface` at `state`, and how many elements touch; for `params` without
/// damping or hardness: F_R = K ΔA_p d_p.
pub(crate) fn elastic_wrench<S: Surface>(
    cols: &ElementColumns,
    surface: &S,
    params: &SpringParams,
    state: &BoardState,
) -> (Wrench, usize) {
    by_reaction::<S, false, _>(cols, surface, params, state, |_, _, _| 0.0)
}

/// The same with damping or a hardness: F_R = max(ΔA_p (p + C ḋ_p), 0) for the
/// pressure p = `pressure(x, y, d_p)` of each element that reaches the snow at (x, y)
/// with depth d_p, called in element order.
pub(crate) fn general_wrench<S: Surface>(
    cols: &ElementColumns,
    surface: &S,
    params: &SpringParams,
    state: &BoardState,
    pressure: impl FnMut(f64, f64, f64) -> f64,
) -> (Wrench, usize) {
    by_reaction::<S, true, _>(cols, surface, params, state, pressure)
}

/// One copy of the block loop per reaction direction, so the choice is not made per
/// element.
#[inline(always)]
fn by_reaction<S: Surface, const GENERAL: bool, P: FnMut(f64, f64, f64) -> f64>(
    cols: &ElementColumns,
    surface: &S,
    params: &SpringParams,
    state: &BoardState,
    pressure: P,
) -> (Wrench, usize) {
    match params.reaction {
        ReactionDirection::ElementNormal => {
            blocks::<S, false, GENERAL, P>(cols, surface, params, state, pressure)
        }
        ReactionDirection::SurfaceNormal => {
            blocks::<S, true, GENERAL, P>(cols, surface, params, state, pressure)
        }
    }
}

// The negated comparisons are the element-by-element form's exits as written, NaN and
// all (`!(a >= b)` is true for a NaN, `a < b` is not).
#[allow(clippy::neg_cmp_op_on_partial_ord)]
#[inline(always)]
fn blocks<S: Surface, const SURFACE_NORMAL: bool, const GENERAL: bool, P>(
    cols: &ElementColumns,
    surface: &S,
    p: &SpringParams,
    state: &BoardState,
    mut pressure: P,
) -> (Wrench, usize)
where
    P: FnMut(f64, f64, f64) -> f64,
{
    let cog = state.cog();
    let rot = DMat3::from_quat(state.orientation);
    let (c0, c1, c2) = (rot.x_axis, rot.y_axis, rot.z_axis);
    let o = state.origin;
    let z_cut = surface.max_height();
    let (v0, w) = (state.velocity, state.angular_velocity);
    let vs2 = p.slip_speed * p.slip_speed;
    let (k_n, mu) = (p.k, p.mu);
    let n = cols.area.len();
    let mut force = DVec3::ZERO;
    let mut moment = DVec3::ZERO;
    let mut contacts = 0;
    let mut l = Lanes::default();
    for start in (0..n).step_by(BLOCK) {
        let m = BLOCK.min(n - start);
        let end = start + m;
        let (cx, cy, cz) = (
            &cols.cx[start..end],
            &cols.cy[start..end],
            &cols.cz[start..end],
        );
        let (nx, ny, nz) = (
            &cols.nx[start..end],
            &cols.ny[start..end],
            &cols.nz[start..end],
        );
        let area = &cols.area[start..end];
        // Stage 1, every element of the block, no branch: as the element-by-element
        // form, `pos = origin + rot·c`, depth below the surface, `n = rot·n_p`, the
        // facing test, the reaction's direction, the arm and the velocity
        // `v0 + ω × arm`, the tangential velocity u, and without damping or hardness
        // F_R = K ΔA_p d_p.
        for k in 0..m {
            let (x, y, z) = (cx[k], cy[k], cz[k]);
            let px = o.x + ((c0.x * x + c1.x * y) + c2.x * z);
            let py = o.y + ((c0.y * x + c1.y * y) + c2.y * z);
            let pz = o.z + ((c0.z * x + c1.z * y) + c2.z * z);
            let depth = surface.height(px, py) - pz;
            let (ex, ey, ez) = (nx[k], ny[k], nz[k]);
            let qx = (c0.x * ex + c1.x * ey) + c2.x * ez;
            let qy = (c0.y * ex + c1.y * ey) + c2.y * ez;
            let qz = (c0.z * ex + c1.z * ey) + c2.z * ez;
            let ns = surface.normal(px, py);
            let facing = (qx * ns.x + qy * ns.y) + qz * ns.z;
            let (dx, dy, dz) = if SURFACE_NORMAL {
                (ns.x, ns.y, ns.z)
            } else {
                (-qx, -qy, -qz)
            };
            let (ax, ay, az) = (px - cog.x, py - cog.y, pz - cog.z);
            let vx = v0.x + (w.y * az - ay * w.z);
            let vy = v0.y + (w.z * ax - az * w.x);
            let vz = v0.z + (w.x * ay - ax * w.y);
            let vd = (vx * dx + vy * dy) + vz * dz;
            let (ux, uy, uz) = (vx - dx * vd, vy - dy * vd, vz - dz * vd);
            // The element-by-element form's early exits, negated as written there (so a
            // NaN passes there and here alike): above the surface's highest point (`pz`
            // is its `origin.z + row_z · c`), not below the surface, facing away from the
            // snow; then no reaction. `&` rather than `&&`: no branch.
            let reaches = !(pz >= z_cut) & !(depth <= 0.0) & !(facing >= 0.0);
            if GENERAL {
                l.px[k] = px;
                l.py[k] = py;
                l.depth[k] = depth;
                // Penetration rate of the element centre: d/dt (h(x, y) − z) =
                // −(n_s · v) / n_s.z for the surface normal n_s = (−h_x, −h_y, 1)/|…|.
                l.rate[k] = -((vx * ns.x + vy * ns.y) + vz * ns.z) / ns.z;
                l.reaches[k] = reaches;
            } else {
                let f_r = k_n * area[k] * depth;
                l.f_r[k] = f_r;
                l.touches[k] = reaches & !(f_r <= 0.0);
            }
            l.arm[0][k] = ax;
            l.arm[1][k] = ay;
            l.arm[2][k] = az;
            l.dir[0][k] = dx;
            l.dir[1][k] = dy;
            l.dir[2][k] = dz;
            l.v_t[0][k] = ux;
            l.v_t[1][k] = uy;
            l.v_t[2][k] = uz;
            l.s[k] = ((ux * ux + uy * uy) + uz * uz) + vs2;
        }
        if GENERAL {
            // Stage 2: the normal force of each element that reaches the snow, in element
            // order (the pressure may read the groove and record a yield).
            let c = p.damping_n_s_per_m3;
            for (k, &a) in area.iter().enumerate() {
                l.touches[k] = false;
                if !l.reaches[k] {
                    continue;
                }
                let pr = pressure(l.px[k], l.py[k], l.depth[k]);
                let f_r = (a * (pr + c * l.rate[k])).max(0.0);
                l.f_r[k] = f_r;
                l.touches[k] = !(f_r <= 0.0);
            }
        }
        // Stage 3: regularised Coulomb friction, eq. (6), −μ F_R / √(|u|² + v_s²), for
        // every element (those that do not touch are not read).
        for (s, &f_r) in l.s[..m].iter_mut().zip(&l.f_r[..m]) {
            *s = -mu * f_r / s.sqrt();
        }
        // Stage 4: the touching elements' forces and moments, summed in element order.
        for k in 0..m {
            if !l.touches[k] {
                continue;
            }
            let arm = DVec3::new(l.arm[0][k], l.arm[1][k], l.arm[2][k]);
            let dir = DVec3::new(l.dir[0][k], l.dir[1][k], l.dir[2][k]);
            let v_t = DVec3::new(l.v_t[0][k], l.v_t[1][k], l.v_t[2][k]);
            let f = dir * l.f_r[k] + v_t * l.s[k];
            force += f;
            moment += arm.cross(f);
            contacts += 1;
        }
    }
    (Wrench { force, moment }, contacts)
}
