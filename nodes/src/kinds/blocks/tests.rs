//! Tests of `blocks`: the woodblocks from the colour, water and shading maps.

use super::*;

fn scene() -> (Array2<bool>, LabelMap) {
    // 3 colour stripes over 60 px; water on the left 40 px
    let (h, w) = (20, 60);
    let water = Array2::from_shape_fn((h, w), |(_, x)| x < 40);
    let colors = LabelMap {
        labels: Array2::from_shape_fn((h, w), |(_, x)| (x / 20) as u32),
        colors: vec![[90, 60, 40], [240, 220, 150], [100, 140, 200]],
        names: vec![],
    };
    (water, colors)
}

#[test]
fn roles_order_and_paints() {
    let (water, colors) = scene();
    let edges = Array2::from_shape_fn(water.dim(), |(y, x)| y == 10 && x < 40);
    let shadow = Array2::from_shape_fn(water.dim(), |(y, x)| y < 3 && x < 5);
    let ps = parts(
        &water,
        &colors,
        &colors.colors,
        Some(&edges),
        None,
        None,
        &[(0, &shadow)],
        &[],
        (20.0, 30.0),
        None,
    );
    let roles: Vec<&str> = ps.iter().map(|p| p.role).collect();
    assert_eq!(roles, ["masking", "wet", "wet", "shadow", "dry"]);
    // brightest wet first: colour 1 (light yellow) before colour 0 (brown)
    assert_eq!(ps[1].color, Some(1));
    assert_eq!(ps[2].color, Some(0));
    // masking = dry area plus edges
    assert!(ps[0].mask[[10, 5]] && ps[0].mask[[0, 50]] && !ps[0].mask[[0, 5]]);
    // shadow paint is 20 L* darker
    let dl = lightness(colors.colors[0]) - ps[3].lightness;
    assert!((dl - 20.0).abs() < 0.6, "{dl}");
    // dry block only in the dry area
    assert_eq!(ps[4].color, Some(2));
    assert!(ps[4].mask.indexed_iter().all(|((_, x), &b)| !b || x >= 40));
}

#[test]
fn far_blocks_share_near_ones_do_not() {
    let dim = (10, 60);
    let part = |x0: usize, x1: usize, c: usize, l: f64| Part {
        role: "dry",
        color: Some(c),
        base: [0, 0, 0],
        paint: [0, 0, 0],
        lightness: l,
        mask: Array2::from_shape_fn(dim, |(_, x)| (x0..x1).contains(&x)),
    };
    // a: 0..10, b: 12..20 (near a), c: 40..50 (far from a and b)
    let ps = vec![part(0, 10, 0, 90.0), part(12, 20, 1, 80.0), part(40, 50, 2, 70.0)];
    assert_eq!(share(&ps, 10.0), vec![vec![0, 2], vec![1]]);
    assert_eq!(share(&ps, 0.0), vec![vec![0], vec![1], vec![2]]);
    // c far from a but near b, which prints between a and c: c may not move before b
    let ps = vec![part(0, 10, 0, 90.0), part(14, 20, 1, 80.0), part(24, 30, 2, 70.0)];
    assert_eq!(share(&ps, 10.0), vec![vec![0], vec![1], vec![2]]);
    let (blocks, inks) = layers(&ps, &share(&ps, 10.0));
    assert_eq!(blocks.len(), 3);
    assert_eq!(inks.len(), 3);
    let ps = vec![part(0, 10, 0, 90.0), part(40, 50, 2, 70.0)];
    let (blocks, inks) = layers(&ps, &share(&ps, 5.0));
    assert_eq!(blocks.len(), 1);
    assert_eq!(blocks[0].meta["paints"].as_array().unwrap().len(), 2);
    assert_eq!(inks[1].meta["block"], json!(blocks[0].name));
    assert_eq!(blocks[0].name, "01-dry-000000-000000");
    assert_eq!(inks[1].name, "01-dry-000000-c2");
}

#[test]
fn highlights_are_cut_from_wet_blocks_only() {
    let (water, colors) = scene();
    let hl = Array2::from_shape_fn(water.dim(), |(y, x)| y == 5 && (x == 5 || x == 50));
    let ps = parts(
        &water,
        &colors,
        &colors.colors,
        None,
        None,
        Some(&hl),
        &[],
        &[],
        (20.0, 30.0),
        None,
    );
    let wet0 = ps.iter().find(|p| p.role == "wet" && p.color == Some(0)).unwrap();
    assert!(!wet0.mask[[5, 5]] && wet0.mask[[4, 5]]);
    let dry2 = ps.iter().find(|p| p.role == "dry").unwrap();
    assert!(dry2.mask[[5, 50]]);
}

#[test]
fn cuttable_blocks_meet_the_wood_rule_and_keep_every_dry_pixel_painted() {
    use crate::wood::open;
    // 40 x 60 at 2.255 px/mm: two dry colours with a speck and a one-pixel line of a
    // third inside, a wet stripe with a one-pixel edge line, a one-pixel detail line
    let (h, w) = (40, 60);
    let water = Array2::from_shape_fn((h, w), |(y, _)| y >= 30);
    let labels = Array2::from_shape_fn((h, w), |(y, x)| match (y, x) {
        (10, 10) => 2,
        (20, 5..=40) => 2,
        (_, x) if x < 30 => 0,
        _ => 1,
    });
    let colors = LabelMap {
        labels,
        colors: vec![[200, 180, 120], [90, 120, 160], [60, 40, 30]],
        names: vec![],
    };
    let edges = Array2::from_shape_fn((h, w), |(y, x)| y == 35 && (10..50).contains(&x));
    let detail = Array2::from_shape_fn((h, w), |(y, x)| x == 45 && (2..25).contains(&y));
    let rule = WoodRule::at_scale(2.255, 0.7, 0.7, 0.05, 1.0);
    let (water2, colors2, _) = cuttable_partition(&water, &colors, None, &rule);
    let ps = cuttable_set(
        &water,
        &colors,
        &colors.colors,
        Some(&edges),
        None,
        None,
        &[],
        &[(2, &detail)],
        (20.0, 30.0),
        None,
        &rule,
        Progress::none(),
    );
    for p in &ps {
        let relief = open(&p.mask, rule.relief, true);
        assert_eq!(relief, p.mask, "{} {:?}: thin relief", p.role, p.color);
        let carved = p.mask.mapv(|b| !b);
        assert_eq!(
            open(&carved, rule.slit, false),
            carved,
            "{} {:?}: narrow slit",
            p.role,
            p.color
        );
    }
    // the speck and the line went to the colour around them: every dry pixel has exactly
    // one dry paint, and colour 2 prints no dry block
    let dry: Vec<&Part> = ps.iter().filter(|p| p.role == "dry").collect();
    assert!(dry.iter().all(|p| p.color != Some(2)));
    for (q, &wet) in water2.indexed_iter() {
        let n = dry.iter().filter(|p| p.mask[q]).count();
        assert_eq!(n, usize::from(!wet), "dry paints at {q:?}");
    }
    assert_eq!(colors2.labels[[10, 10]], 0);
    assert_eq!(colors2.labels[[20, 35]], 1);
    // the edge line and the detail line survive, drawn at least the rule wide
    let masking = ps.iter().find(|p| p.role == "masking").unwrap();
    assert!(masking.mask[[35, 20]] && masking.mask[[36, 20]]);
    let det = ps.iter().find(|p| p.role == "detail").unwrap();
    assert!(det.mask[[10, 45]] && det.mask[[10, 46]]);
}

#[test]
fn unprinted_paper_gets_no_paint() {
    // the top 8 rows stay paper, across the wet and the dry area; a detail line and a
    // shadow cross them
    let (water, colors) = scene();
    let paper = Array2::from_shape_fn(water.dim(), |(y, _)| y < 8);
    let dried = Array2::from_shape_fn(water.dim(), |q| water[q] && !paper[q]);
    let shadow = Array2::from_shape_fn(water.dim(), |(y, x)| y < 12 && x < 5);
    let detail = Array2::from_shape_fn(water.dim(), |(_, x)| x == 50);
    let ps = parts(
        &dried,
        &colors,
        &colors.colors,
        None,
        None,
        None,
        &[(0, &shadow)],
        &[(2, &detail)],
        (20.0, 30.0),
        Some(&paper),
    );
    for p in &ps {
        for (q, &b) in p.mask.indexed_iter() {
            if p.role == "masking" {
                assert_eq!(b, paper[q] || !water[q], "masking at {q:?}");
            } else {
                assert!(
                    !(b && paper[q]),
                    "{} {:?} prints unprinted {q:?}",
                    p.role,
                    p.color
                );
            }
        }
    }
    // below the paper everything is painted as without it: one colour block per pixel
    for (q, &p) in paper.indexed_iter() {
        let n = ps
            .iter()
            .filter(|part| matches!(part.role, "wet" | "dry") && part.mask[q])
            .count();
        assert_eq!(n, usize::from(!p), "colour blocks at {q:?}");
    }
    let det = ps.iter().find(|p| p.role == "detail").unwrap();
    assert!(det.mask[[10, 50]] && !det.mask[[5, 50]]);
    let sh = ps.iter().find(|p| p.role == "shadow").unwrap();
    assert!(sh.mask[[10, 2]] && !sh.mask[[5, 2]]);
}

#[test]
fn unprinted_paper_keeps_the_blocks_cuttable() {
    use crate::wood::open;
    // the cuttable case's scene with a ragged band of paper at the top (one-pixel teeth
    // and a one-pixel hole, both below the rule) that reaches into the wet stripe
    let (h, w) = (40, 60);
    let water = Array2::from_shape_fn((h, w), |(y, x)| y >= 30 || x >= 50);
    let colors = LabelMap {
        labels: Array2::from_shape_fn((h, w), |(_, x)| u32::from(x >= 30)),
        colors: vec![[200, 180, 120], [90, 120, 160]],
        names: vec![],
    };
    let paper = Array2::from_shape_fn((h, w), |(y, x)| {
        (y < 10 || (y == 10 && x % 4 == 0)) && (y, x) != (4, 20)
    });
    let detail = Array2::from_shape_fn((h, w), |(y, x)| x == 20 && (2..25).contains(&y));
    let rule = WoodRule::at_scale(2.255, 0.7, 0.7, 0.05, 1.0);
    let (water2, _, cleaned) = cuttable_partition(&water, &colors, Some(&paper), &rule);
    let cleaned = cleaned.unwrap();
    // the teeth and the hole went to the labels around them, the band stays
    assert!(!cleaned[[10, 0]] && !cleaned[[10, 4]] && cleaned[[4, 20]] && cleaned[[5, 55]]);
    assert!(cleaned.iter().filter(|&&b| b).count() >= 9 * w);
    let dried = Array2::from_shape_fn((h, w), |q| water[q] && !paper[q]);
    let ps = cuttable_set(
        &dried,
        &colors,
        &colors.colors,
        None,
        None,
        None,
        &[],
        &[(0, &detail)],
        (20.0, 30.0),
        Some(&paper),
        &rule,
        Progress::none(),
    );
    for p in &ps {
        let relief = open(&p.mask, rule.relief, true);
        assert_eq!(relief, p.mask, "{} {:?}: thin relief", p.role, p.color);
        let carved = p.mask.mapv(|b| !b);
        assert_eq!(
            open(&carved, rule.slit, false),
            carved,
            "{} {:?}: narrow slit",
            p.role,
            p.color
        );
        if p.role != "masking" {
            assert!(
                p.mask.iter().zip(&cleaned).all(|(&b, &u)| !(b && u)),
                "{} {:?} prints on the paper",
                p.role,
                p.color
            );
        }
    }
    // off the paper every dry pixel has one dry paint and every wet pixel a wet one; the
    // paper is masked and dry
    let masking = ps.iter().find(|p| p.role == "masking").unwrap();
    let count = |role: &str, q| ps.iter().filter(|p| p.role == role && p.mask[q]).count();
    for (q, &u) in cleaned.indexed_iter() {
        assert!(!(u && water2[q]), "wet paper at {q:?}");
        assert_eq!(
            count("dry", q),
            usize::from(!u && !water2[q]),
            "dry paints at {q:?}"
        );
        assert!(!water2[q] || count("wet", q) >= 1, "unpainted wet pixel {q:?}");
        assert!(!u || masking.mask[q]);
    }
    let det = ps.iter().find(|p| p.role == "detail").unwrap();
    assert!(det.mask[[20, 20]] && !det.mask[[5, 20]]);
}

#[test]
fn darker_lowers_lightness_only() {
    let c = [200, 120, 80];
    let d = darker(c, 25.0);
    let (a, b) = (color::srgb8_to_lab(c), color::srgb8_to_lab(d));
    assert!((a[0] - b[0] - 25.0).abs() < 0.7);
    assert!((a[1] - b[1]).abs() < 2.0 && (a[2] - b[2]).abs() < 2.0);
    assert_eq!(darker(c, 0.0), c);
}

#[test]
fn a_small_wet_piece_of_one_colour_is_printed_dry() {
    let (h, w) = (20, 30);
    let water = Array2::from_elem((h, w), true);
    // colour 0 everywhere, a 3x3 spot of colour 1 and a 6x6 patch of colour 1
    let labels = Array2::from_shape_fn((h, w), |(y, x)| {
        u32::from(
            ((2..5).contains(&y) && (2..5).contains(&x)) || ((10..16).contains(&y) && (15..21).contains(&x)),
        )
    });
    let dried = dry_small_washes(&water, &labels, 20.0);
    assert!(!dried[[3, 3]], "the 9 px spot is dry");
    assert!(dried[[12, 17]], "the 36 px patch stays wet");
    assert!(dried[[0, 0]], "and so does the field around");
}
