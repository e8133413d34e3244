//! Geometry, mesh and mass-property tests of carve-board.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use approx::assert_relative_eq;
use carve_board::{Ballast, Board, BoardMesh, BoardSpec, Kick, Material, Placement, Sidecut};
use glam::DVec3;

fn paper_like(sidecut: Sidecut) -> BoardSpec {
    BoardSpec {
        name: "test".into(),
        length_m: 0.5,
        width_m: 0.133,
        sidecut,
        effective_edge_m: 0.4,
        nose: Kick {
            angle_deg: 15.0,
            length_m: 0.05,
            bend_radius_m: 0.01,
        },
        tail: Kick {
            angle_deg: 15.0,
            length_m: 0.05,
            bend_radius_m: 0.01,
        },
        thickness_m: 0.0012,
        material: Material::Density(7930.0),
        ballast: None,
        resolution_m: 0.0035,
    }
}

fn flat(spec: &mut BoardSpec) {
    for k in [&mut spec.nose, &mut spec.tail] {
        *k = Kick {
            angle_deg: 0.0,
            length_m: 0.0,
            bend_radius_m: 0.0,
        };
    }
}

fn boards_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards")
}

/// Every directed edge appears exactly once and its reverse exactly once: the mesh is
/// closed (each edge shared by two triangles) and consistently oriented.
fn assert_closed_oriented(mesh: &BoardMesh) {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
    for t in &mesh.triangles {
        assert!(t.iter().all(|&k| (k as usize) < mesh.vertices.len()));
        assert!(
            t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
            "degenerate {t:?}"
        );
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *directed.entry((a, b)).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &directed {
        assert_eq!(n, 1, "directed edge {a}->{b} used {n} times");
        assert_eq!(
            directed.get(&(b, a)).copied(),
            Some(1),
            "edge {a}->{b} has no opposite: mesh open or inconsistently wound"
        );
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
        assert!(
            (b - a).cross(c - a).length() > 0.0,
            "zero-area triangle {t:?}"
        );
    }
}

/// Signed volume of the mesh by the divergence theorem (independent of the crate's
/// mass module): positive for outward orientation.
fn signed_volume(mesh: &BoardMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// Analytic plate area of a sidecut board (developed): L w − 2 × circular segment.
fn analytic_area(spec: &BoardSpec) -> f64 {
    let rect = spec.length_m * spec.width_m;
    match spec.sidecut {
        Sidecut::Straight => rect,
        Sidecut::Radius(r) => {
            let c = 0.5 * spec.effective_edge_m;
            let alpha = (c / r).asin();
            let segment = r * r * alpha - c * (r * r - c * c).sqrt();
            rect - 2.0 * segment
        }
    }
}

#[test]
fn sidecut_depth_matches_formula_and_waist_follows() {
    for r in [0.6, 1.0, 0.4, 3.0] {
        let spec = paper_like(Sidecut::Radius(r));
        let board = Board::from_spec(spec.clone()).unwrap();
        let c: f64 = 0.2;
        let h = r - (r * r - c * c).sqrt();
        assert_relative_eq!(board.sidecut_depth_m, h, max_relative = 1e-12);
        assert_relative_eq!(board.waist_width_m, 0.133 - 2.0 * h, max_relative = 1e-12);
        // The mesh's edge polylines: narrowest at mid-length, full width at the contact
        // points and beyond.
        for (side, sign) in [(0, 1.0), (1, -1.0)] {
            let e = &board.edges[side];
            let min_hw = e.iter().map(|p| sign * p.y).fold(f64::INFINITY, f64::min);
            assert_relative_eq!(min_hw, 0.5 * board.waist_width_m, max_relative = 1e-12);
            let mid = e
                .iter()
                .min_by(|a, b| a.x.abs().total_cmp(&b.x.abs()))
                .unwrap();
            assert!(mid.x.abs() < 1e-12);
            assert_relative_eq!(
                sign * mid.y,
                0.5 * board.waist_width_m,
                max_relative = 1e-12
            );
            for p in e.iter().filter(|p| p.x.abs() >= c - 1e-12) {
                assert_relative_eq!(sign * p.y, 0.0665, max_relative = 1e-12);
            }
            // Every outline point inside the contact points lies on the circle of radius
            // r centred at y = sign (w/2 − h + r).
            let centre_y = sign * (0.0665 - h + r);
            for p in e.iter().filter(|p| p.x.abs() <= c) {
                let d = (p.x * p.x + (p.y - centre_y).powi(2)).sqrt();
                assert_relative_eq!(d, r, max_relative = 1e-12);
            }
        }
    }
}

#[test]
fn straight_board_outline_is_a_rectangle() {
    let mut spec = paper_like(Sidecut::Straight);
    flat(&mut spec);
    let board = Board::from_spec(spec).unwrap();
    assert_eq!(board.sidecut_depth_m, 0.0);
    assert_eq!(board.waist_width_m, 0.133);
    for (side, y) in [(0, 0.0665), (1, -0.0665)] {
        let e = &board.edges[side];
        assert!(e.iter().all(|p| p.y == y && p.z == 0.0));
        assert_relative_eq!(e.first().unwrap().x, -0.25, max_relative = 1e-12);
        assert_relative_eq!(e.last().unwrap().x, 0.25, max_relative = 1e-12);
        assert!(e.windows(2).all(|w| w[1].x > w[0].x), "tail to nose order");
    }
    let (lo, hi) = board.mesh.bounds();
    assert_relative_eq!(lo, DVec3::new(-0.25, -0.0665, 0.0), max_relative = 1e-12);
    assert_relative_eq!(hi, DVec3::new(0.25, 0.0665, 0.0012), max_relative = 1e-12);
    assert_relative_eq!(board.base_area_m2, 0.5 * 0.133, max_relative = 1e-12);
}

#[test]
fn kicks_rise_at_the_stated_angle() {
    for (nose_deg, tail_deg) in [(15.0, 15.0), (30.0, 8.0)] {
        let mut spec = paper_like(Sidecut::Radius(0.6));
        spec.nose.angle_deg = nose_deg;
        spec.tail.angle_deg = tail_deg;
        let board = Board::from_spec(spec.clone()).unwrap();
        for e in &board.edges {
            let n = e.len();
            let (a, b) = (e[n - 2], e[n - 1]);
            let nose = (b.z - a.z).atan2(b.x - a.x).to_degrees();
            assert_relative_eq!(nose, nose_deg, max_relative = 1e-9);
            let (a, b) = (e[1], e[0]);
            let tail = (b.z - a.z).atan2(a.x - b.x).to_degrees();
            assert_relative_eq!(tail, tail_deg, max_relative = 1e-9);
            // Flat between the bends.
            let flat_half = 0.25 - 0.05;
            assert!(e
                .iter()
                .filter(|p| p.x.abs() <= flat_half)
                .all(|p| p.z == 0.0));
            assert!(e
                .iter()
                .filter(|p| p.x.abs() > flat_half + 1e-9)
                .all(|p| p.z > 0.0));
        }
        // Tip height: bend rise plus straight rise.
        let th = nose_deg.to_radians();
        let rb = 0.01;
        let tip_z = rb * (1.0 - th.cos()) + (0.05 - rb * th) * th.sin();
        let (_, hi) = board.mesh.bounds();
        let nose_tip = board.edges[0].last().unwrap();
        assert_relative_eq!(nose_tip.z, tip_z, max_relative = 1e-9);
        assert!(hi.z >= tip_z);
        // Base elements on the straight part of the nose kick point out at the angle.
        let straight_start = 0.2 + rb * th.sin() + 1e-6;
        let kicked: Vec<_> = board
            .base
            .iter()
            .filter(|e| e.centre.x > straight_start)
            .collect();
        assert!(!kicked.is_empty());
        for e in kicked {
            let expect = DVec3::new(th.sin(), 0.0, -th.cos());
            assert_relative_eq!(e.normal, expect, epsilon = 1e-9);
        }
    }
}

#[test]
fn base_elements_cover_the_base_and_point_into_the_snow() {
    let spec = paper_like(Sidecut::Radius(0.6));
    let board = Board::from_spec(spec.clone()).unwrap();
    let area: f64 = board.base.iter().map(|e| e.area).sum();
    assert_relative_eq!(area, board.base_area_m2, max_relative = 1e-12);
    assert_relative_eq!(area, analytic_area(&spec), max_relative = 2e-4);
    for e in &board.base {
        assert!(e.area > 0.0);
        assert_relative_eq!(e.normal.length(), 1.0, max_relative = 1e-12);
        assert!(
            e.normal.z < 0.0,
            "normal {:?} does not point down",
            e.normal
        );
        if e.centre.x.abs() < 0.2 {
            assert_relative_eq!(e.normal, DVec3::NEG_Z, epsilon = 1e-15);
            assert_eq!(e.centre.z, 0.0);
        }
        // Element side no larger than the resolution (about r/2 for 7 mm particles).
        assert!(e.area <= 0.0035 * 0.0035 * 1.0001);
    }
}

#[test]
fn mesh_is_closed_outward_and_has_the_analytic_volume() {
    for sidecut in [
        Sidecut::Straight,
        Sidecut::Radius(0.6),
        Sidecut::Radius(1.0),
    ] {
        for kicked in [false, true] {
            let mut spec = paper_like(sidecut);
            if !kicked {
                flat(&mut spec);
            }
            let board = Board::from_spec(spec.clone()).unwrap();
            assert_closed_oriented(&board.mesh);
            let v = signed_volume(&board.mesh);
            assert!(v > 0.0, "inward-oriented mesh: volume {v}");
            assert_relative_eq!(v, board.volume_m3, max_relative = 1e-9);
            // Plate of constant thickness: developed area × t, less the bends'
            // compression of the inner (top) side: w t² θ / 2 per bend.
            let t = spec.thickness_m;
            let bends = if kicked {
                spec.width_m * t * t / 2.0 * (15f64.to_radians() * 2.0)
            } else {
                0.0
            };
            let analytic = analytic_area(&spec) * t - bends;
            assert_relative_eq!(v, analytic, max_relative = 2e-4);
            board.mesh.to_trimesh().unwrap();
        }
    }
}

#[test]
fn flat_plate_inertia_matches_the_box_formula() {
    let mut spec = paper_like(Sidecut::Straight);
    flat(&mut spec);
    spec.thickness_m = 0.004;
    let board = Board::from_spec(spec).unwrap();
    let (l, w, t) = (0.5, 0.133, 0.004);
    let m = 7930.0 * l * w * t;
    let mp = board.mass;
    assert_relative_eq!(mp.mass, m, max_relative = 1e-9);
    assert_relative_eq!(mp.cog, DVec3::new(0.0, 0.0, t / 2.0), epsilon = 1e-12);
    let i = mp.inertia;
    assert_relative_eq!(i.x_axis.x, m * (w * w + t * t) / 12.0, max_relative = 1e-9);
    assert_relative_eq!(i.y_axis.y, m * (l * l + t * t) / 12.0, max_relative = 1e-9);
    assert_relative_eq!(i.z_axis.z, m * (l * l + w * w) / 12.0, max_relative = 1e-9);
    for off in [i.x_axis.y, i.x_axis.z, i.y_axis.z, i.y_axis.x] {
        assert!(off.abs() < 1e-12 * i.z_axis.z, "off-diagonal {off}");
    }
}

#[test]
fn ballast_box_adds_by_the_parallel_axis_theorem() {
    let mut spec = paper_like(Sidecut::Straight);
    flat(&mut spec);
    spec.material = Material::Mass(0.5);
    spec.ballast = Some(Ballast {
        mass_kg: 0.2,
        size_m: [0.02, 0.03, 0.04],
        placement: Placement::Position([0.01, 0.02, 0.05]),
    });
    let b = Board::from_spec(spec).unwrap();
    let t = 0.0012;
    let cog = (DVec3::new(0.0, 0.0, t / 2.0) * 0.5 + DVec3::new(0.01, 0.02, 0.05) * 0.2) / 0.7;
    assert_relative_eq!(b.mass.mass, 0.7, max_relative = 1e-12);
    assert_relative_eq!(b.mass.cog, cog, epsilon = 1e-12);
    // Izz: plate box + ballast box + both transfer terms.
    let dp = DVec3::new(0.0, 0.0, t / 2.0) - cog;
    let db = DVec3::new(0.01, 0.02, 0.05) - cog;
    let izz = 0.5 * (0.5f64.powi(2) + 0.133f64.powi(2)) / 12.0
        + 0.2 * (0.02f64.powi(2) + 0.03f64.powi(2)) / 12.0
        + 0.5 * (dp.x * dp.x + dp.y * dp.y)
        + 0.2 * (db.x * db.x + db.y * db.y);
    assert_relative_eq!(b.mass.inertia.z_axis.z, izz, max_relative = 1e-9);
    let ixy = -(0.5 * dp.x * dp.y + 0.2 * db.x * db.y);
    assert_relative_eq!(b.mass.inertia.x_axis.y, ixy, max_relative = 1e-9);
}

#[test]
fn paper_boards_match_table_1() {
    // Table 1: board mass (g), weight 154 g, centre of gravity (mm).
    let table = [
        ("r600.ron", "R600", 419.0, [0.2, 11.0, 19.0], 600.0),
        ("r1000.ron", "R1000", 537.0, [0.2, 10.0, 18.0], 1000.0),
        ("rst.ron", "Rst", 603.0, [-1.1, 8.1, 16.0], f64::INFINITY),
    ];
    for (file, name, board_g, cog_mm, r_mm) in table {
        let b = Board::from_file(&boards_dir().join(file)).unwrap();
        assert_eq!(b.name, name);
        // Tolerance: 0.01 g and 0.001 mm (the stated values are honoured exactly; only
        // round-off separates them).
        assert!(
            (b.plate.mass * 1e3 - board_g).abs() < 0.01,
            "{name} board mass"
        );
        assert!(
            (b.mass.mass * 1e3 - (board_g + 154.0)).abs() < 0.01,
            "{name} total"
        );
        let ballast = b.ballast.expect("paper boards carry the 154 g weight");
        assert!((ballast.mass * 1e3 - 154.0).abs() < 1e-9);
        for (k, want) in cog_mm.iter().enumerate() {
            let got = b.mass.cog[k] * 1e3;
            assert!(
                (got - want).abs() < 1e-3,
                "{name} cog[{k}] = {got} mm, Table 1 {want}"
            );
        }
        // Geometry of section 4: 500 × 133 mm, kicks 15°, sidecut radius.
        assert_eq!(b.spec.length_m, 0.5);
        assert_eq!(b.spec.width_m, 0.133);
        assert_eq!(b.spec.nose.angle_deg, 15.0);
        assert_eq!(b.spec.tail.angle_deg, 15.0);
        match b.spec.sidecut {
            Sidecut::Straight => assert!(r_mm.is_infinite()),
            Sidecut::Radius(r) => assert_eq!(r * 1e3, r_mm),
        }
        // The derived weight sits above the plate and within the outline's width.
        assert!(ballast.cog.z > b.spec.thickness_m + 0.5 * 0.027);
        assert!(ballast.cog.y.abs() + 0.5 * 0.027 < 0.5 * b.spec.width_m);
        // Inertia: symmetric and positive definite, principal moments obey the
        // triangle inequality.
        let i = b.mass.inertia;
        assert_relative_eq!(i, i.transpose(), epsilon = 1e-15);
        let d = [i.x_axis.x, i.y_axis.y, i.z_axis.z];
        assert!(d.iter().all(|&v| v > 0.0));
        assert!(d[0] + d[1] >= d[2] && d[1] + d[2] >= d[0] && d[0] + d[2] >= d[1]);
        assert!(i.determinant() > 0.0);
    }
}

#[test]
fn density_material_gives_mass_from_volume() {
    let mut spec = paper_like(Sidecut::Radius(0.6));
    spec.material = Material::Density(7930.0);
    let b = Board::from_spec(spec.clone()).unwrap();
    assert_relative_eq!(b.plate.mass, 7930.0 * b.volume_m3, max_relative = 1e-12);
    spec.material = Material::Mass(b.plate.mass);
    let b2 = Board::from_spec(spec).unwrap();
    assert_relative_eq!(b2.density_kg_m3, 7930.0, max_relative = 1e-12);
    assert_relative_eq!(b2.mass.inertia, b.mass.inertia, max_relative = 1e-12);
}

#[test]
fn resolution_resolves_a_7mm_particle() {
    let b = Board::from_file(&boards_dir().join("r600.ron")).unwrap();
    // Stations along the board no further apart (developed) than the resolution, and
    // edge segments no longer than that along the sidecut's slope.
    for w in b.stations_m.windows(2) {
        assert!(w[1] > w[0] && w[1] - w[0] <= 0.0035 + 1e-12);
    }
    for e in &b.edges {
        for w in e.windows(2) {
            let d = w[0].distance(w[1]);
            assert!(
                d <= 0.0035 * (1.0 + 1e-9),
                "edge segment {d} m at {:?}",
                w[0]
            );
        }
    }
    let half_cell = 0.5 * 0.133 / b.cells_across as f64;
    assert!(2.0 * half_cell <= 0.0035);
    // Coarser resolution gives fewer triangles.
    let mut spec = b.spec.clone();
    spec.resolution_m = 0.007;
    let coarse = Board::from_spec(spec).unwrap();
    assert!(coarse.mesh.triangles.len() * 3 < b.mesh.triangles.len());
}

#[test]
fn convex_hull_bounds_the_mesh_and_contains_the_cog() {
    let b = Board::from_file(&boards_dir().join("r1000.ron")).unwrap();
    let (pts, tris) = b.convex_hull().unwrap();
    assert!(tris.len() >= 4);
    for v in &b.mesh.vertices {
        assert!(
            inside_hull(&pts, &tris, *v, 1e-9),
            "vertex {v:?} outside the hull"
        );
    }
    b.convex_polyhedron().unwrap();
    assert!(inside_hull(&pts, &tris, b.plate.cog, 0.0));
    // The total cog (19 mm up) is above the plate's hull (at most ~15 mm at the tips),
    // so it lies outside the plate hull but inside the hull of plate and weight.
    assert!(!inside_hull(&pts, &tris, b.mass.cog, 0.0));
}

/// True when p is inside (or within tol of) the convex hull given as outward triangles.
fn inside_hull(pts: &[DVec3], tris: &[[u32; 3]], p: DVec3, tol: f64) -> bool {
    tris.iter().all(|t| {
        let [a, b, c] = t.map(|k| pts[k as usize]);
        let n = (b - a).cross(c - a);
        n.dot(p - a) <= tol * n.length()
    })
}

/// A small seeded generator (xorshift64*), so property tests are reproducible.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
    fn coin(&mut self) -> bool {
        self.next_f64() < 0.5
    }
}

fn random_spec(rng: &mut Rng) -> BoardSpec {
    let length_m = rng.range(0.2, 2.0);
    let width_m = rng.range(0.05, 0.35);
    let thickness_m = rng.range(0.0005, 0.01f64.min(0.2 * width_m));
    let kick = |rng: &mut Rng| {
        if rng.next_f64() < 0.15 {
            return Kick {
                angle_deg: 0.0,
                length_m: 0.0,
                bend_radius_m: 0.0,
            };
        }
        let mut angle_deg = rng.range(0.5, 60.0);
        let klen = rng.range(0.01, 0.3) * length_m;
        if klen / angle_deg.to_radians() < thickness_m {
            angle_deg = 0.9 * (klen / thickness_m).to_degrees();
        }
        let rmax = klen / angle_deg.to_radians();
        let bend_radius_m = rng.range(thickness_m, rmax.max(thickness_m));
        Kick {
            angle_deg,
            length_m: klen,
            bend_radius_m,
        }
    };
    let nose = kick(rng);
    let tail = kick(rng);
    let effective_edge_m = rng.range(0.3, 1.0) * length_m;
    let sidecut = if rng.next_f64() < 0.25 {
        Sidecut::Straight
    } else {
        let rmin = carve_board::spec::min_sidecut_radius(width_m, effective_edge_m);
        Sidecut::Radius(rmin * rng.range(1.05, 5.0))
    };
    let material = if rng.coin() {
        Material::Mass(rng.range(0.05, 5.0))
    } else {
        Material::Density(rng.range(500.0, 9000.0))
    };
    let ballast = if rng.coin() {
        let size = [
            rng.range(0.005, 0.1),
            rng.range(0.005, 0.1),
            rng.range(0.005, 0.1),
        ];
        let p = [
            rng.range(-0.3, 0.3) * length_m,
            rng.range(-0.4, 0.4) * width_m,
            rng.range(0.0, 0.2),
        ];
        Some(Ballast {
            mass_kg: rng.range(0.01, 2.0),
            size_m: size,
            placement: if rng.coin() {
                Placement::Position(p)
            } else {
                Placement::Cog(p)
            },
        })
    } else {
        None
    };
    let resolution_m = (length_m.max(width_m) / rng.range(40.0, 150.0)).max(0.0005);
    BoardSpec {
        name: "random".into(),
        length_m,
        width_m,
        sidecut,
        effective_edge_m,
        nose,
        tail,
        thickness_m,
        material,
        ballast,
        resolution_m,
    }
}

fn box_corners(b: &carve_board::MassProperties, size: [f64; 3]) -> Vec<DVec3> {
    let h = 0.5 * DVec3::from_array(size);
    (0..8)
        .map(|k| {
            let s = DVec3::new(
                if k & 1 == 0 { -1.0 } else { 1.0 },
                if k & 2 == 0 { -1.0 } else { 1.0 },
                if k & 4 == 0 { -1.0 } else { 1.0 },
            );
            b.cog + s * h
        })
        .collect()
}

#[test]
fn property_random_valid_boards_give_valid_meshes_and_mass() {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    for case in 0..300 {
        let spec = random_spec(&mut rng);
        spec.validate()
            .unwrap_or_else(|v| panic!("case {case}: generated spec invalid: {v:?}\n{spec:?}"));
        // Round trip through the file format.
        let text = ron::ser::to_string_pretty(&spec, ron::ser::PrettyConfig::default()).unwrap();
        let board = Board::from_str_at(&text, Path::new("random.ron"))
            .unwrap_or_else(|e| panic!("case {case}: {e}\n{text}"));
        assert_eq!(board.spec, spec);
        assert_closed_oriented(&board.mesh);
        let v = signed_volume(&board.mesh);
        assert!(v > 0.0 && board.volume_m3 > 0.0, "case {case}: volume {v}");
        assert_relative_eq!(v, board.volume_m3, max_relative = 1e-9);
        // A bent plate holds less than the developed plate, never more (up to the
        // chords inscribed in the sidecut arcs, which add a little area).
        let dev = analytic_area(&spec) * spec.thickness_m;
        assert!(v <= dev * (1.0 + 1e-3), "case {case}: {v} > {dev}");
        assert!(board.base_area_m2 > 0.0);
        assert_relative_eq!(
            board.base_area_m2,
            analytic_area(&spec),
            max_relative = 1e-3
        );
        assert!(board.mass.mass > 0.0);
        assert!(board.base.iter().all(|e| e.area > 0.0 && e.normal.z < 0.0));
        // Cog inside the hull: the plate's in the plate's hull, the total in the hull of
        // plate and weight.
        let (hp, ht) = board.convex_hull().unwrap();
        assert!(
            inside_hull(&hp, &ht, board.plate.cog, 1e-12),
            "case {case}: plate cog {:?} outside hull {:?}\n{spec:?}",
            board.plate.cog,
            board.mesh.bounds()
        );
        for v in &board.mesh.vertices {
            assert!(
                inside_hull(&hp, &ht, *v, 1e-9),
                "case {case}: vertex {v:?} outside hull\n{spec:?}"
            );
        }
        // The total cog is the mass-weighted mean of the plate's cog (inside the plate's
        // hull, checked above) and the weight's centre (inside its box), hence inside the
        // hull of plate and weight. Checked exactly rather than with a second quickhull,
        // which slivers on points collinear between the plate and a far weight.
        if let (Some(b), Some(spec_b)) = (board.ballast, spec.ballast) {
            let m = board.plate.mass + b.mass;
            let mean = (board.plate.cog * board.plate.mass + b.cog * b.mass) / m;
            assert_relative_eq!(board.mass.cog, mean, epsilon = 1e-12);
            assert_relative_eq!(board.mass.mass, m, max_relative = 1e-12);
            if let Placement::Cog(c) = spec_b.placement {
                assert_relative_eq!(board.mass.cog, DVec3::from_array(c), epsilon = 1e-9);
            } else if let Placement::Position(p) = spec_b.placement {
                assert_relative_eq!(b.cog, DVec3::from_array(p), epsilon = 1e-15);
            }
            let corners = box_corners(&b, spec_b.size_m);
            let (lo, hi) = board.mesh.bounds();
            let lo = corners.iter().fold(lo, |a, c| a.min(*c));
            let hi = corners.iter().fold(hi, |a, c| a.max(*c));
            let c = board.mass.cog;
            assert!(
                c.cmpge(lo).all() && c.cmple(hi).all(),
                "case {case}: cog outside"
            );
        } else {
            assert_eq!(board.mass, board.plate);
        }
        let i = board.mass.inertia;
        assert!(i.determinant() > 0.0 && i.x_axis.x > 0.0);
        board.mesh.to_trimesh().unwrap();
        // The edges run tail to nose on their own sides.
        assert!(board.edges[0].iter().all(|p| p.y > 0.0));
        assert!(board.edges[1].iter().all(|p| p.y < 0.0));
        assert!(board.edges[0].windows(2).all(|w| w[1].x > w[0].x));
    }
}

/// The paper boards with their ballast mirrored are their mirror images: the same mass and
/// mesh, the centre of gravity's Y and the inertia's XY and YZ products negated, the rest
/// unchanged; mirrored twice, the spec is the original.
#[test]
fn a_mirrored_ballast_mirrors_the_mass_properties_and_nothing_else() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/boards");
    for name in ["r600", "r1000", "rst"] {
        let spec = Board::from_file(&root.join(format!("{name}.ron")))
            .unwrap()
            .spec;
        let mirrored = spec.with_ballast_mirrored();
        assert_ne!(mirrored, spec, "{name} carries an off-centre ballast");
        assert_eq!(mirrored.with_ballast_mirrored(), spec);
        let a = Board::from_spec(spec).unwrap();
        let b = Board::from_spec(mirrored).unwrap();
        assert_eq!(a.mesh, b.mesh, "{name}: the plate is not touched");
        assert_relative_eq!(a.mass.mass, b.mass.mass, max_relative = 1e-12);
        let (ca, cb) = (a.mass.cog, b.mass.cog);
        assert!(ca.y.abs() > 5e-3, "{name}: cog y {}", ca.y);
        assert_relative_eq!(cb.y, -ca.y, max_relative = 1e-9);
        assert_relative_eq!(cb.x, ca.x, epsilon = 1e-12);
        assert_relative_eq!(cb.z, ca.z, epsilon = 1e-12);
        let (ia, ib) = (a.mass.inertia, b.mass.inertia);
        for (r, c, sign) in [
            (0, 0, 1.0),
            (1, 1, 1.0),
            (2, 2, 1.0),
            (0, 2, 1.0),
            (0, 1, -1.0),
            (1, 2, -1.0),
        ] {
            let (x, y) = (ia.col(c)[r], ib.col(c)[r]);
            assert!(
                (y - sign * x).abs() <= 1e-9 * ia.col(0)[0].abs(),
                "{name}: inertia [{r}][{c}] {x:e} -> {y:e}"
            );
        }
    }
}
