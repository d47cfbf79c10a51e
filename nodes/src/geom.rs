//! Small geometry helpers shared by the tactile node kinds: `[f64; 3]` vector arithmetic
//! (`parts`, `skeleton`) and the planar convex hull (`skeleton`, `layout`).
//!
//! Plain arrays rather than `glam::DVec3` where a kind stores many points: every helper does
//! its operations in one fixed order (component 0, 1, 2), so results are the same to the bit
//! wherever it is used.

use glam::DVec2;

/// A point or direction in mesh units.
pub(crate) type V3 = [f64; 3];

/// `a - b`.
pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a · b`.
pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a × b`.
pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `b + s a`.
pub(crate) fn axpy(s: f64, a: V3, b: V3) -> V3 {
    [b[0] + s * a[0], b[1] + s * a[1], b[2] + s * a[2]]
}

/// `|a - b|²`.
pub(crate) fn dist2(a: V3, b: V3) -> f64 {
    let d = sub(a, b);
    dot(d, d)
}

/// `|a - b|`.
pub(crate) fn dist(a: V3, b: V3) -> f64 {
    dist2(a, b).sqrt()
}

/// `a + t (b - a)`.
pub(crate) fn lerp(a: V3, b: V3, t: f64) -> V3 {
    [0, 1, 2].map(|k| a[k] + t * (b[k] - a[k]))
}

/// The convex hull of points in the plane, counter-clockwise (y up), without collinear
/// points; fewer than 3 distinct points come back sorted (Andrew's monotone chain).
pub(crate) fn convex_hull(mut pts: Vec<DVec2>) -> Vec<DVec2> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let turn = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn helpers_match_their_definitions() {
        let (a, b) = ([1.0, 2.0, 3.0], [4.0, -1.0, 0.5]);
        assert_eq!(sub(a, b), [-3.0, 3.0, 2.5]);
        assert_eq!(dot(a, b), 4.0 - 2.0 + 1.5);
        let c = cross(a, b);
        assert_eq!(dot(c, a), 0.0);
        assert_eq!(dot(c, b), 0.0);
        assert_eq!(cross([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]);
        assert_eq!(axpy(2.0, a, b), [6.0, 3.0, 6.5]);
        assert_eq!(dist2(a, b), 9.0 + 9.0 + 6.25);
        assert_eq!(dist([0.0; 3], [3.0, 4.0, 0.0]), 5.0);
        assert_eq!(lerp(a, b, 0.0), a);
        assert_eq!(lerp(a, b, 1.0), b);
        assert_eq!(lerp(a, b, 0.5), [2.5, 0.5, 1.75]);
    }

    #[test]
    fn convex_hull_of_a_square_with_inner_and_edge_points() {
        let p = |x: f64, y: f64| DVec2::new(x, y);
        let pts = vec![
            p(1.0, 1.0),
            p(0.0, 0.0),
            p(2.0, 0.0),
            p(2.0, 2.0),
            p(1.0, 0.0),
            p(0.0, 2.0),
            p(2.0, 2.0),
        ];
        // counter-clockwise from the lowest-leftmost point, no collinear (1, 0), no inner (1, 1)
        assert_eq!(
            convex_hull(pts),
            vec![p(0.0, 0.0), p(2.0, 0.0), p(2.0, 2.0), p(0.0, 2.0)]
        );
        assert_eq!(
            convex_hull(vec![p(1.0, 0.0), p(0.0, 0.0), p(1.0, 0.0)]),
            vec![p(0.0, 0.0), p(1.0, 0.0)]
        );
    }
}
