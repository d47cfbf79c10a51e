//! The objects of the thesis' User Study 3 (4.4): seven household objects in the order they
//! were presented and the training jug, each in three variations made by replacing, removing
//! or adding parts (figure 4.13). The middle variation is the one the sheets draw.
//!
//! Real sizes in centimetres, z up, every part a closed outward-wound shell; parts that touch
//! share a contact surface (or an end cap lies within 0.1 cm inside the other part), so the
//! `parts` node finds the graph. Which parts differ between the variations is not written by
//! hand: [`changed_parts`] compares them by name and geometry.

use std::f64::consts::PI;

use super::shapes::*;

/// One variation: its label (as the schedule and the facilitator's sheet name it) and parts.
pub struct Variation {
    pub label: &'static str,
    pub parts: Vec<Part>,
}

/// A study object: its file stem, its title (the sheets' braille title) and three variations,
/// the middle one drawn.
pub struct StudyObject {
    pub stem: &'static str,
    pub title: &'static str,
    pub variations: [Variation; 3],
}

impl StudyObject {
    /// The variation's file stem: the object's stem and the label, lower case, dashes.
    pub fn file_stem(&self, v: usize) -> String {
        let label = stylfab_nodes::cut_files::slug(self.variations[v].label);
        format!("{}--{label}", self.stem)
    }
}

/// The parts of variation `v` that are not the same (name and geometry) in all three: the
/// green parts of figure 4.13.
pub fn changed_parts(object: &StudyObject, v: usize) -> Vec<String> {
    let same = |a: &Part, b: &Part| a.vertices == b.vertices && a.triangles == b.triangles;
    object.variations[v]
        .parts
        .iter()
        .filter(|p| {
            !object
                .variations
                .iter()
                .all(|other| other.parts.iter().any(|q| q.name == p.name && same(p, q)))
        })
        .map(|p| p.name.clone())
        .collect()
}

fn var(label: &'static str, parts: Vec<Part>) -> Variation {
    Variation { label, parts }
}

fn boxed(name: &str, lo: P, hi: P, cell: f64) -> Part {
    let mut p = Part::new(name);
    cuboid(&mut p, lo, hi, cell);
    p
}

/// A round rod whose end faces are horizontal, from the bottom centre `a` to the top centre
/// `b` (a slanted cylinder, sheared rather than turned, so both ends sit flat).
fn slanted_rod(part: &mut Part, a: P, b: P, r: f64, segments: usize, step: f64) {
    let rows_n = (((b[2] - a[2]) / step).ceil() as usize).max(1);
    let ring = |c: P, radius: f64| -> Vec<P> {
        (0..segments)
            .map(|j| {
                let phi = 2.0 * PI * j as f64 / segments as f64;
                [c[0] + radius * phi.cos(), c[1] + radius * phi.sin(), c[2]]
            })
            .collect()
    };
    let mut rows = vec![ring(a, 0.0)];
    for i in 0..=rows_n {
        let t = i as f64 / rows_n as f64;
        rows.push(ring(add(a, mul(t, sub(b, a))), r));
    }
    rows.push(ring(b, 0.0));
    part.rings(&rows);
}

/// A slab of thickness `depth` (along y) and height `height`, bent along a horizontal arc of
/// radius `radius` whose middle lies at (0, `y`, `z`) and whose centre of curvature is at
/// -y (in front) when `radius` > 0; `width` is the chord along x.
fn curved_slab(name: &str, width: f64, height: f64, depth: f64, radius: f64, y: f64, z: f64) -> Part {
    let mut p = Part::new(name);
    let half = (width / 2.0 / radius).asin();
    let centre = [0.0, y - radius, z];
    let path = arc(centre, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], radius, half, -half, 24);
    // the section in the (normal, binormal) plane: the normal starts up (+z), the binormal is
    // then horizontal, across the slab
    sweep(
        &mut p,
        &path,
        &rounded_rect(height, depth, 0.2, 2),
        [0.0, 0.0, 1.0],
    );
    p
}

/// Monitor 1 (a flat monitor): screen, neck and base; the base differs.
fn monitor_1() -> StudyObject {
    let screen = || boxed("screen", [-27.0, -1.5, 12.0], [27.0, 1.5, 45.0], 6.0);
    let neck = || boxed("neck", [-2.5, 1.5, 1.5], [2.5, 4.0, 30.0], 3.0);
    let disc = {
        let mut b = Part::new("base");
        cylinder(&mut b, [0.0, 2.75, 0.0], [0.0, 2.75, 1.5], 10.0, 40, 3.0);
        b
    };
    let square = boxed("base", [-10.0, -7.25, 0.0], [10.0, 12.75, 1.5], 4.0);
    // two feet spread forward from under the neck, 30 degrees either side of straight ahead
    let foot = |name: &str, angle: f64| {
        let (c, s) = (angle.to_radians().cos(), angle.to_radians().sin());
        boxed(name, [0.0, -2.0, 0.0], [22.0, 2.0, 1.5], 4.0)
            .moved(name, |p| [c * p[0] - s * p[1], 2.75 + s * p[0] + c * p[1], p[2]])
    };
    StudyObject {
        stem: "monitor-1",
        title: "monitor",
        variations: [
            var("disc base", vec![screen(), neck(), disc]),
            var("square base", vec![screen(), neck(), square]),
            var(
                "two-foot base",
                vec![
                    screen(),
                    neck(),
                    foot("foot-left", 210.0),
                    foot("foot-right", 330.0),
                ],
            ),
        ],
    }
}

const LEG_CORNERS: [(f64, f64); 4] = [(-35.0, -35.0), (35.0, -35.0), (35.0, 35.0), (-35.0, 35.0)];

/// Table 1 (square): a top and four legs; the legs' cross-section differs, and the third has
/// connectors (stretchers) between neighbouring legs.
fn table_1() -> StudyObject {
    let top = || boxed("top", [-40.0, -40.0, 72.0], [40.0, 40.0, 75.0], 8.0);
    let round_legs = || -> Vec<Part> {
        (0..4)
            .map(|k| {
                let (x, y) = LEG_CORNERS[k];
                let mut leg = Part::new(&format!("leg-{}", k + 1));
                cylinder(&mut leg, [x, y, 0.0], [x, y, 72.0], 2.5, 20, 6.0);
                leg
            })
            .collect()
    };
    let square_legs: Vec<Part> = (0..4)
        .map(|k| {
            let (x, y) = LEG_CORNERS[k];
            boxed(
                &format!("leg-{}", k + 1),
                [x - 2.5, y - 2.5, 0.0],
                [x + 2.5, y + 2.5, 72.0],
                6.0,
            )
        })
        .collect();
    let mut with_connectors = round_legs();
    for k in 0..4 {
        let (a, b) = (LEG_CORNERS[k], LEG_CORNERS[(k + 1) % 4]);
        let d = unit([b.0 - a.0, b.1 - a.1, 0.0]);
        // the rod's end caps lie 0.1 cm inside the legs' surfaces
        let inset = 2.5 - 0.1;
        let from = add([a.0, a.1, 15.0], mul(inset, d));
        let to = sub([b.0, b.1, 15.0], mul(inset, d));
        let mut c = Part::new(&format!("connector-{}", k + 1));
        cylinder(&mut c, from, to, 1.2, 16, 6.0);
        with_connectors.push(c);
    }
    let with = |legs: Vec<Part>| {
        let mut parts = vec![top()];
        parts.extend(legs);
        parts
    };
    StudyObject {
        stem: "table-1",
        title: "table",
        variations: [
            var("rectangular legs", with(square_legs)),
            var("cylindrical legs", with(round_legs())),
            var("cylindrical legs with connectors", with(with_connectors)),
        ],
    }
}

/// Headphones: headband, yokes, earpieces and ear cushions; the cushions' size and the
/// earpieces' outer shape differ.
fn headphones(cushion: f64, flat: bool) -> Vec<Part> {
    let rb = 8.5;
    let band = headband(rb, 40);
    // the right earpiece's cup, revolved about -x from its outer face at x = rb + 1.5
    let (centre_z, re, depth) = (-7.0, 3.4, 2.2);
    let outer = rb + 1.5;
    let cup_profile: Vec<[f64; 2]> = if flat {
        vec![[0.0, 0.0], [re, 0.0], [re, depth], [0.0, depth]]
    } else {
        vec![
            [0.0, 0.0],
            [1.8, 0.0],
            [2.9, 0.4],
            [re, 1.1],
            [re, depth],
            [0.0, depth],
        ]
    };
    let mut ear = Part::new("earpiece-right");
    revolve(
        &mut ear,
        [outer, 0.0, centre_z],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        &refine(&cup_profile, 0.6),
        32,
    );
    // the cushion: a pad with rounded rims on the cup's inner face
    let (rc, t) = (cushion, 1.4);
    let mut pad = Part::new("cushion-right");
    revolve(
        &mut pad,
        [outer - depth, 0.0, centre_z],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        &refine(
            &[
                [0.0, 0.0],
                [rc - 0.4, 0.0],
                [rc, 0.4],
                [rc, t - 0.4],
                [rc - 0.4, t],
                [0.0, t],
            ],
            0.5,
        ),
        32,
    );
    // the yoke: from the band's end down to the cup's rim (1.5 cm in from its outer face,
    // where both cup shapes have their full radius)
    let ry = 0.6;
    let mut yoke = Part::new("yoke-right");
    let bottom = centre_z + (re * re - ry * ry).sqrt() * (PI / 32.0).cos();
    cylinder(&mut yoke, [rb, 0.0, bottom], [rb, 0.0, -2.0], ry, 16, 0.5);
    let turn = |p: P| [-p[0], -p[1], p[2]];
    let ear_left = ear.moved("earpiece-left", turn);
    let pad_left = pad.moved("cushion-left", turn);
    let yoke_left = yoke.moved("yoke-left", turn);
    // standing on the lowest rim of the large cushions
    let lift = |p: Part| p.moved(&p.name, |q| [q[0], q[1], q[2] - centre_z + 4.2]);
    [band, yoke_left, yoke, ear_left, ear, pad_left, pad]
        .into_iter()
        .map(lift)
        .collect()
}

fn headphones_object() -> StudyObject {
    StudyObject {
        stem: "headphones",
        title: "headphones",
        variations: [
            var("small cushions", headphones(2.8, false)),
            var("large cushions", headphones(4.2, false)),
            var("large cushions with flat earpieces", headphones(4.2, true)),
        ],
    }
}

/// Chair: seat, four legs and a back; the back is curved or flat, the third has a cushion.
fn chair() -> StudyObject {
    // the demo chair's seat, back and legs (seat, back, leg-1..4)
    let demo = super::chair();
    let base = || -> Vec<Part> { demo.iter().filter(|p| p.name != "back").cloned().collect() };
    let flat_back = || demo.iter().find(|p| p.name == "back").cloned().unwrap();
    let mut curved = base();
    curved.push(curved_slab("back", 42.0, 38.0, 3.0, 45.0, 20.5, 66.0));
    let mut flat = base();
    flat.push(flat_back());
    let mut cushioned = base();
    cushioned.push(flat_back());
    cushioned.push(boxed("cushion", [-20.0, -20.0, 47.0], [20.0, 18.0, 50.0], 4.0));
    StudyObject {
        stem: "chair",
        title: "chair",
        variations: [
            var("curved back", curved),
            var("flat back", flat),
            var("flat back with cushion", cushioned),
        ],
    }
}

/// Monitor 2: the same stand under a flat, a curved or a CRT screen.
fn monitor_2() -> StudyObject {
    let stand = || {
        vec![
            boxed("neck", [-2.0, -1.0, 1.5], [2.0, 1.0, 12.0], 3.0),
            boxed("base", [-12.0, -8.0, 0.0], [12.0, 8.0, 1.5], 4.0),
        ]
    };
    let flat = boxed("screen", [-30.0, -1.5, 12.0], [30.0, 1.5, 46.0], 6.0);
    let curved = curved_slab("screen", 60.0, 34.0, 3.0, 60.0, 0.0, 29.0);
    let crt = {
        let mut s = boxed("screen", [-20.0, -3.0, 12.0], [20.0, 3.0, 42.0], 5.0);
        // the tube: a square frustum behind the front (a revolution with four sides)
        let mut tube = Part::new("tube");
        let r = |half: f64| half * std::f64::consts::SQRT_2;
        revolve(
            &mut tube,
            [0.0, 3.0, 27.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 1.0],
            &refine(&[[0.0, 0.0], [r(14.0), 0.0], [r(7.0), 22.0], [0.0, 22.0]], 6.0),
            4,
        );
        s.absorb(&tube);
        s
    };
    let with = |screen: Part| {
        let mut parts = vec![screen];
        parts.extend(stand());
        parts
    };
    StudyObject {
        stem: "monitor-2",
        title: "monitor",
        variations: [
            var("flat screen", with(flat)),
            var("curved screen", with(curved)),
            var("CRT", with(crt)),
        ],
    }
}

/// Table 2 (round): a round top on three or four legs, straight or splayed.
fn table_2() -> StudyObject {
    let top = || {
        let mut t = Part::new("top");
        cylinder(&mut t, [0.0, 0.0, 72.0], [0.0, 0.0, 75.0], 45.0, 48, 6.0);
        t
    };
    let legs = |n: usize, foot_radius: f64| -> Vec<Part> {
        let mut parts = vec![top()];
        for k in 0..n {
            let a = PI / 2.0 + 2.0 * PI * k as f64 / n as f64 + if n == 4 { PI / 4.0 } else { 0.0 };
            let (c, s) = (a.cos(), a.sin());
            let mut leg = Part::new(&format!("leg-{}", k + 1));
            slanted_rod(
                &mut leg,
                [foot_radius * c, foot_radius * s, 0.0],
                [30.0 * c, 30.0 * s, 72.0],
                2.5,
                20,
                6.0,
            );
            parts.push(leg);
        }
        parts
    };
    StudyObject {
        stem: "table-2",
        title: "table",
        variations: [
            var("three legs", legs(3, 30.0)),
            var("four legs", legs(4, 30.0)),
            var("four tilted legs", legs(4, 40.0)),
        ],
    }
}

/// Faucet: a base with its column, a gooseneck spout and handles at the column's sides (+y,
/// -y): one lever, two levers, or two round handles.
fn faucet() -> StudyObject {
    let rc = 1.8;
    let base = || faucet_base(rc, 32);
    let spout = || gooseneck_spout(30, 16);
    let lever = [
        [0.0, 0.0],
        [0.7, 0.0],
        [0.7, 1.2],
        [0.45, 1.8],
        [0.4, 5.5],
        [0.55, 5.8],
        [0.6, 6.2],
        [0.5, 6.6],
        [0.0, 6.8],
    ];
    let knob = [
        [0.0, 0.0],
        [0.7, 0.0],
        [0.7, 0.8],
        [1.4, 1.1],
        [1.6, 1.7],
        [1.3, 2.3],
        [0.0, 2.4],
    ];
    // a handle's base disk lies 0.08 cm inside the column's surface
    let handle = |name: &str, side: f64, profile: &[[f64; 2]]| {
        let mut h = Part::new(name);
        revolve(
            &mut h,
            [0.0, side * (rc - 0.08), 9.0],
            [0.0, side, 0.0],
            [0.0, 0.0, 1.0],
            &refine(profile, 0.6),
            16,
        );
        h
    };
    StudyObject {
        stem: "faucet",
        title: "faucet",
        variations: [
            var(
                "one lever",
                vec![base(), spout(), handle("handle-right", -1.0, &lever)],
            ),
            var(
                "two levers",
                vec![
                    base(),
                    spout(),
                    handle("handle-left", 1.0, &lever),
                    handle("handle-right", -1.0, &lever),
                ],
            ),
            var(
                "two round handles",
                vec![
                    base(),
                    spout(),
                    handle("handle-left", 1.0, &knob),
                    handle("handle-right", -1.0, &knob),
                ],
            ),
        ],
    }
}

/// The training jug: a container with a floor and a C-shaped handle; the container's cross
/// section is round, square or hexagonal, with the same distance (apothem) from its axis to
/// the wall the handle meets, so the handle is the same part in all three.
fn jug(sides: usize) -> Vec<Part> {
    let (apothem, h, wall) = (7.0, 20.0, 0.5);
    let r = |a: f64| a / (PI / sides as f64).cos();
    let mut container = Part::new("container");
    let profile = refine(
        &[
            [0.0, 0.0],
            [r(apothem), 0.0],
            [r(apothem), h],
            [r(apothem - wall), h],
            [r(apothem - wall), 0.8],
            [0.0, 0.8],
        ],
        2.0,
    );
    // a side's middle (not a corner) faces +x, where the handle is
    let a = PI / sides as f64;
    revolve(
        &mut container,
        [0.0; 3],
        [0.0, 0.0, 1.0],
        [a.cos(), a.sin(), 0.0],
        &profile,
        sides,
    );
    let mut handle = Part::new("handle");
    let x0 = apothem - 0.1;
    let mut path = vec![([x0, 0.0, 16.0], [1.0, 0.0, 0.0])];
    path.extend(line([x0, 0.0, 16.0], [apothem + 2.0, 0.0, 16.0], 0.5));
    path.extend(
        arc(
            [apothem + 2.0, 0.0, 11.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            5.0,
            PI / 2.0,
            -PI / 2.0,
            24,
        )
        .into_iter()
        .skip(1),
    );
    path.extend(line([apothem + 2.0, 0.0, 6.0], [x0, 0.0, 6.0], 0.5));
    sweep(
        &mut handle,
        &path,
        &rounded_rect(0.9, 1.6, 0.3, 2),
        [0.0, 0.0, 1.0],
    );
    vec![container, handle]
}

fn jug_object() -> StudyObject {
    StudyObject {
        stem: "jug",
        title: "jug",
        variations: [
            var("round container", jug(40)),
            var("square container", jug(4)),
            var("hexagonal container", jug(6)),
        ],
    }
}

/// The seven objects in the order presented, then the training jug.
pub fn study_objects() -> Vec<StudyObject> {
    vec![
        monitor_1(),
        table_1(),
        headphones_object(),
        chair(),
        monitor_2(),
        table_2(),
        faucet(),
        jug_object(),
    ]
}
