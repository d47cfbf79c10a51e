//! Orthographic views of meshes: the camera convention every tactile node shares, and a
//! deterministic z-buffer rasteriser with triangle (and so part) ids per pixel.
//!
//! A [`View`] looks along `direction` (from the eye toward the object) with `up` pointing up
//! the picture and `right = direction × up`. A point p projects to
//! `x = (p - center)·right`, `y = (p - center)·up` and `depth = (p - center)·direction`
//! (bigger is farther from the eye). A [`Frame`] lays a pixel grid over the view plane
//! (rows go down, so `row = (y_top - y) / pixel`); a pixel is covered by a triangle when its
//! centre is inside it (edges shared by two triangles belong to exactly one of them, by the
//! top-left rule), and the nearest triangle wins, ties going to the smaller index.

use glam::DVec3;
use ndarray::Array2;
use serde_json::{json, Value as Json};

use crate::api::{Mesh, NodeError};
use crate::sheet::r6;

/// The id of an empty pixel in [`Raster::triangle`] and [`Raster::part_ids`].
pub const NONE: u32 = u32::MAX;

/// An orthographic camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    pub direction: DVec3,
    pub up: DVec3,
    pub right: DVec3,
    pub center: DVec3,
}

impl View {
    /// A camera looking along `direction` with `up` made orthogonal to it. When `up` is
    /// (nearly) parallel to the direction, the world axis least aligned with it is used.
    pub fn new(direction: DVec3, up: DVec3, center: DVec3) -> View {
        let d = direction.normalize();
        let mut u = up - d * up.dot(d);
        if u.length() < 1e-9 * up.length().max(1e-300) || !u.is_finite() {
            let axes = [DVec3::Z, DVec3::Y, DVec3::X];
            let a = axes
                .into_iter()
                .min_by(|a, b| a.dot(d).abs().total_cmp(&b.dot(d).abs()))
                .unwrap_or(DVec3::Z);
            u = a - d * a.dot(d);
        }
        let u = u.normalize();
        View {
            direction: d,
            up: u,
            right: d.cross(u),
            center,
        }
    }

    /// (x right, y up, depth away from the eye) of a point.
    pub fn project(&self, p: DVec3) -> DVec3 {
        let q = p - self.center;
        DVec3::new(q.dot(self.right), q.dot(self.up), q.dot(self.direction))
    }

    /// The camera as JSON (`direction`, `up`, `right`, `center`), rounded to 6 digits.
    pub fn to_json(&self) -> Json {
        let v = |a: DVec3| json!([r6(a.x), r6(a.y), r6(a.z)]);
        json!({
            "direction": v(self.direction),
            "up": v(self.up),
            "right": v(self.right),
            "center": v(self.center),
        })
    }

    /// Reads a camera written by [`View::to_json`] (or any object with `direction`, `up`
    /// and `center`; `right` is recomputed). Directions need not be unit length.
    pub fn from_json(v: &Json) -> Result<View, String> {
        let vec = |key: &str| -> Result<DVec3, String> {
            let a = v
                .get(key)
                .and_then(Json::as_array)
                .ok_or_else(|| format!("camera has no `{key}` array"))?;
            if a.len() != 3 {
                return Err(format!("camera `{key}` has {} numbers, not 3", a.len()));
            }
            let mut out = [0.0; 3];
            for (o, x) in out.iter_mut().zip(a) {
                *o = x
                    .as_f64()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| format!("camera `{key}` holds a value that is not a finite number"))?;
            }
            Ok(DVec3::from_array(out))
        };
        let (direction, up, center) = (vec("direction")?, vec("up")?, vec("center")?);
        if direction.length() < 1e-12 {
            return Err("camera `direction` is zero".into());
        }
        if up.length() < 1e-12 {
            return Err("camera `up` is zero".into());
        }
        Ok(View::new(direction, up, center))
    }
}

/// A point or vector written as a JSON array of 3 finite numbers; `what` names it in the
/// error.
pub fn vec3_from_json(v: &Json, what: &str) -> Result<DVec3, String> {
    let a = v
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| format!("{what} is not an array of 3 numbers"))?;
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{what} holds a value that is not a finite number"))?;
    }
    Ok(DVec3::from_array(out))
}

/// A pixel grid over a view plane: `column = (x - x0) / pixel`, `row = (y_top - y) / pixel`,
/// pixel centres at +0.5.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    pub x0: f64,
    pub y_top: f64,
    pub pixel: f64,
    pub width: usize,
    pub height: usize,
}

impl Frame {
    /// The grid that fits `bounds` (`[xmin, ymin, xmax, ymax]`) with its longest side in
    /// `longest_side_px` pixels and `margin_px` empty pixels around, centred.
    pub fn fit(bounds: [f64; 4], longest_side_px: usize, margin_px: usize) -> Frame {
        let [xmin, ymin, xmax, ymax] = bounds;
        let (w, h) = ((xmax - xmin).max(0.0), (ymax - ymin).max(0.0));
        let inner = longest_side_px.max(1) as f64;
        let span = w.max(h);
        let pixel = if span > 0.0 && span.is_finite() {
            span / inner
        } else {
            1.0
        };
        let width = ((w / pixel).ceil() as usize).max(1) + 2 * margin_px;
        let height = ((h / pixel).ceil() as usize).max(1) + 2 * margin_px;
        // centre the drawing in the grid
        let cx = 0.5 * (xmin + xmax);
        let cy = 0.5 * (ymin + ymax);
        Frame {
            x0: cx - 0.5 * width as f64 * pixel,
            y_top: cy + 0.5 * height as f64 * pixel,
            pixel,
            width,
            height,
        }
    }

    /// (column, row) of a view-plane point, in pixels (fractional; centres at +0.5).
    pub fn to_pixel(&self, x: f64, y: f64) -> (f64, f64) {
        ((x - self.x0) / self.pixel, (self.y_top - y) / self.pixel)
    }

    /// The view-plane point at (column, row).
    pub fn to_view(&self, col: f64, row: f64) -> (f64, f64) {
        (self.x0 + col * self.pixel, self.y_top - row * self.pixel)
    }
}

/// The bounds `[xmin, ymin, xmax, ymax]` of the given triangles' vertices in the view
/// plane (all zero when there are none).
pub fn bounds(mesh: &Mesh, triangles: &[u32], view: &View) -> [f64; 4] {
    let mut b = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
    for &t in triangles {
        for &v in &mesh.triangles[t as usize] {
            let p = view.project(vertex(mesh, v));
            b = [b[0].min(p.x), b[1].min(p.y), b[2].max(p.x), b[3].max(p.y)];
        }
    }
    if b[0] > b[2] {
        return [0.0; 4];
    }
    b
}

/// The vertex `v` of a mesh in double precision.
pub fn vertex(mesh: &Mesh, v: u32) -> DVec3 {
    let p = mesh.vertices[v as usize];
    DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// Checks that every triangle of `mesh` has a part index, its vertex indices are in range and
/// its part is one the mesh names (what every kind that walks a mesh's parts relies on).
pub fn check_indices(mesh: &Mesh) -> Result<(), NodeError> {
    if mesh.triangle_parts.len() != mesh.triangles.len() {
        return Err(NodeError::new(
            "the mesh has a part index for fewer or more triangles than it has",
        ));
    }
    let nv = mesh.vertices.len() as u32;
    if mesh.triangles.iter().flatten().any(|&i| i >= nv) {
        return Err(NodeError::new(
            "a triangle of the mesh has a vertex index out of range",
        ));
    }
    if let Some(&p) = mesh
        .triangle_parts
        .iter()
        .find(|&&p| p as usize >= mesh.part_names.len())
    {
        return Err(NodeError::new(format!(
            "a triangle belongs to part {p}, which the mesh does not name"
        )));
    }
    Ok(())
}

/// The triangle indices of each part, in `part_names` order.
pub fn part_triangles(mesh: &Mesh) -> Vec<Vec<u32>> {
    let mut out = vec![Vec::new(); mesh.part_names.len()];
    for (t, &p) in mesh.triangle_parts.iter().enumerate() {
        if let Some(list) = out.get_mut(p as usize) {
            list.push(t as u32);
        }
    }
    out
}

/// A rendered view: per pixel the nearest depth and the triangle seen there.
#[derive(Clone, Debug)]
pub struct Raster {
    pub frame: Frame,
    /// Depth along the view direction; `f32::INFINITY` where nothing is drawn.
    pub depth: Array2<f32>,
    /// Index of the triangle seen at each pixel; [`NONE`] where nothing is drawn.
    pub triangle: Array2<u32>,
}

impl Raster {
    /// Where anything is drawn.
    pub fn coverage(&self) -> Array2<bool> {
        self.triangle.mapv(|t| t != NONE)
    }

    /// The part seen at each pixel ([`NONE`] where nothing is drawn).
    pub fn part_ids(&self, mesh: &Mesh) -> Array2<u32> {
        self.triangle.mapv(|t| {
            if t == NONE {
                NONE
            } else {
                mesh.triangle_parts[t as usize]
            }
        })
    }
}

/// Renders the given triangles of a mesh from a view into a frame.
pub fn rasterize(mesh: &Mesh, triangles: &[u32], view: &View, frame: &Frame) -> Raster {
    let (w, h) = (frame.width, frame.height);
    let mut depth = Array2::from_elem((h, w), f32::INFINITY);
    let mut tri = Array2::from_elem((h, w), NONE);
    // project every vertex once (a vertex may be shared by many triangles)
    let mut projected: Vec<Option<(f64, f64, f64)>> = vec![None; mesh.vertices.len()];
    let mut at = |v: u32| -> (f64, f64, f64) {
        *projected[v as usize].get_or_insert_with(|| {
            let p = view.project(vertex(mesh, v));
            let (c, r) = frame.to_pixel(p.x, p.y);
            (c, r, p.z)
        })
    };
    for &t in triangles {
        let [a, b, c] = mesh.triangles[t as usize];
        let (pa, pb, pc) = (at(a), at(b), at(c));
        fill_triangle(
            pa,
            pb,
            pc,
            |row, col, z| {
                let z = z as f32;
                let cell = &mut depth[[row, col]];
                if z < *cell {
                    *cell = z;
                    tri[[row, col]] = t;
                }
            },
            w,
            h,
        );
    }
    Raster {
        frame: *frame,
        depth,
        triangle: tri,
    }
}

/// Calls `plot(row, col, depth)` for every pixel whose centre lies inside the triangle
/// (pixel coordinates: column, row, depth). Edges follow the top-left rule, so a pixel on an
/// edge shared by two triangles is drawn once. Degenerate triangles draw nothing.
fn fill_triangle(
    a: (f64, f64, f64),
    b: (f64, f64, f64),
    c: (f64, f64, f64),
    mut plot: impl FnMut(usize, usize, f64),
    w: usize,
    h: usize,
) {
    let area = (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0);
    if area == 0.0 || !area.is_finite() {
        return;
    }
    // orient counter-clockwise in (col, row) so all edge functions are positive inside
    let (b, c, area) = if area < 0.0 { (c, b, -area) } else { (b, c, area) };
    let min_c = a.0.min(b.0).min(c.0);
    let max_c = a.0.max(b.0).max(c.0);
    let min_r = a.1.min(b.1).min(c.1);
    let max_r = a.1.max(b.1).max(c.1);
    if max_c < 0.0 || max_r < 0.0 || min_c > w as f64 || min_r > h as f64 {
        return;
    }
    let c0 = ((min_c - 0.5).ceil().max(0.0)) as usize;
    let c1 = ((max_c - 0.5).floor().min(w as f64 - 1.0)) as i64;
    let r0 = ((min_r - 0.5).ceil().max(0.0)) as usize;
    let r1 = ((max_r - 0.5).floor().min(h as f64 - 1.0)) as i64;
    if c1 < c0 as i64 || r1 < r0 as i64 {
        return;
    }
    // edge function of p relative to the edge u -> v: positive on the inside
    let edge = |u: (f64, f64, f64), v: (f64, f64, f64), px: f64, py: f64| {
        (v.0 - u.0) * (py - u.1) - (v.1 - u.1) * (px - u.0)
    };
    // top-left rule in (col, row) with rows growing down: an edge owns the pixels exactly on
    // it when it is a "top" edge (horizontal, inside below) or a "left" edge.
    let owns = |u: (f64, f64, f64), v: (f64, f64, f64)| {
        let (dx, dy) = (v.0 - u.0, v.1 - u.1);
        dy > 0.0 || (dy == 0.0 && dx < 0.0)
    };
    let edges = [(b, c, owns(b, c)), (c, a, owns(c, a)), (a, b, owns(a, b))];
    for row in r0..=(r1 as usize) {
        let py = row as f64 + 0.5;
        for col in c0..=(c1 as usize) {
            let px = col as f64 + 0.5;
            let mut ws = [0.0; 3];
            let mut inside = true;
            for (k, &(u, v, own)) in edges.iter().enumerate() {
                let e = edge(u, v, px, py);
                if e < 0.0 || (e == 0.0 && !own) {
                    inside = false;
                    break;
                }
                ws[k] = e;
            }
            if inside {
                // ws[0] weights a (opposite edge b-c), ws[1] weights b, ws[2] weights c
                let z = (ws[0] * a.2 + ws[1] * b.2 + ws[2] * c.2) / area;
                plot(row, col, z);
            }
        }
    }
}

/// Eigenvalues (descending) and unit eigenvectors of a symmetric 3x3 matrix, by cyclic
/// Jacobi rotations. Each vector's largest component (the first of equals) is positive.
pub fn eigen_symmetric(m: [[f64; 3]; 3]) -> ([f64; 3], [DVec3; 3]) {
    let mut a = m;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let scale: f64 = a.iter().flatten().map(|x| x * x).sum::<f64>().max(1e-300);
    for _ in 0..64 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        if off <= 1e-30 * scale {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() <= 1e-300 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // A <- Jᵀ A J, V <- V J with J the rotation in the (p, q) plane
            let mut j = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
            j[p][p] = c;
            j[q][q] = c;
            j[p][q] = s;
            j[q][p] = -s;
            let mul = |x: &[[f64; 3]; 3], y: &[[f64; 3]; 3]| {
                let mut z = [[0.0; 3]; 3];
                for (i, row) in z.iter_mut().enumerate() {
                    for (k, out) in row.iter_mut().enumerate() {
                        *out = (0..3).map(|l| x[i][l] * y[l][k]).sum();
                    }
                }
                z
            };
            let mut jt = j;
            for (i, row) in jt.iter_mut().enumerate() {
                for (k, out) in row.iter_mut().enumerate() {
                    *out = j[k][i];
                }
            }
            a = mul(&mul(&jt, &a), &j);
            a[p][q] = 0.0;
            a[q][p] = 0.0;
            v = mul(&v, &j);
        }
    }
    let mut order = [0usize, 1, 2];
    order.sort_by(|&x, &y| a[y][y].total_cmp(&a[x][x]).then(x.cmp(&y)));
    let vals = order.map(|i| a[i][i]);
    let vecs = order.map(|i| {
        let e = DVec3::new(v[0][i], v[1][i], v[2][i]).normalize();
        let arr = e.to_array();
        let mut big = 0;
        for k in 1..3 {
            if arr[k].abs() > arr[big].abs() + 1e-12 {
                big = k;
            }
        }
        if arr[big] < 0.0 {
            -e
        } else {
            e
        }
    });
    (vals, vecs)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad_mesh() -> Mesh {
        // a unit square in the x-z plane at y = 0 (two triangles) and a smaller one behind
        // it at y = 1, part 1
        Mesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 0.0, 1.0],
                [0.0, 0.0, 1.0],
                [0.25, 1.0, 0.25],
                [0.75, 1.0, 0.25],
                [0.75, 1.0, 2.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [4, 5, 6]],
            triangle_parts: vec![0, 0, 1],
            part_names: vec!["front".into(), "back".into()],
        }
    }

    #[test]
    fn view_is_orthonormal_and_right_handed() {
        let v = View::new(DVec3::new(0.0, 2.0, 0.0), DVec3::new(0.0, 0.3, 1.0), DVec3::ZERO);
        assert!((v.direction - DVec3::Y).length() < 1e-12);
        assert!((v.up - DVec3::Z).length() < 1e-12);
        assert!(
            (v.right - DVec3::X).length() < 1e-12,
            "looking along +y with z up, x is right"
        );
        let p = v.project(DVec3::new(1.0, 5.0, 2.0));
        assert_eq!(p, DVec3::new(1.0, 2.0, 5.0));
        // up parallel to the direction still gives a valid frame
        let w = View::new(DVec3::Z, DVec3::Z, DVec3::ZERO);
        assert!(w.up.dot(w.direction).abs() < 1e-12 && (w.up.length() - 1.0).abs() < 1e-12);
        let back = View::from_json(&v.to_json()).unwrap();
        assert!((back.right - v.right).length() < 1e-9);
        assert!(
            View::from_json(&json!({"direction": [0, 0, 0], "up": [0, 0, 1], "center": [0, 0, 0]}))
                .unwrap_err()
                .contains("zero")
        );
    }

    #[test]
    fn square_covers_its_area_and_shared_edges_once() {
        let mesh = quad_mesh();
        let view = View::new(DVec3::Y, DVec3::Z, DVec3::ZERO);
        let frame = Frame {
            x0: 0.0,
            y_top: 1.0,
            pixel: 0.01,
            width: 100,
            height: 100,
        };
        let mut count = Array2::<u32>::zeros((100, 100));
        for t in 0..2u32 {
            let r = rasterize(&mesh, &[t], &view, &frame);
            count += &r.coverage().mapv(u32::from);
        }
        assert!(count.iter().all(|&c| c == 1), "every pixel exactly once");
    }

    #[test]
    fn nearest_wins_and_parts_are_reported() {
        let mesh = quad_mesh();
        let view = View::new(DVec3::Y, DVec3::Z, DVec3::ZERO);
        let b = bounds(&mesh, &[0, 1, 2], &view);
        assert_eq!(b, [0.0, 0.0, 1.0, 2.0]);
        let frame = Frame::fit(b, 200, 2);
        let r = rasterize(&mesh, &[2, 1, 0], &view, &frame);
        let parts = r.part_ids(&mesh);
        let (c, row) = frame.to_pixel(0.5, 0.5);
        assert_eq!(
            parts[[row as usize, c as usize]],
            0,
            "the front square hides the back one"
        );
        let (c, row) = frame.to_pixel(0.6, 1.2);
        assert_eq!(parts[[row as usize, c as usize]], 1);
        assert!((r.depth[[row as usize, c as usize]] - 1.0).abs() < 1e-6);
        let (c, row) = frame.to_pixel(0.9, 1.9);
        assert_eq!(parts[[row as usize, c as usize]], NONE);
        // the view from behind sees the back part over the front one where they overlap
        let behind = View::new(-DVec3::Y, DVec3::Z, DVec3::ZERO);
        let fb = Frame::fit(bounds(&mesh, &[0, 1, 2], &behind), 200, 2);
        let rb = rasterize(&mesh, &[0, 1, 2], &behind, &fb);
        let (c, row) = fb.to_pixel(-0.6, 0.5);
        assert_eq!(rb.part_ids(&mesh)[[row as usize, c as usize]], 1);
        assert_eq!(part_triangles(&mesh), vec![vec![0, 1], vec![2]]);
    }

    #[test]
    fn frame_fit_centres_and_round_trips() {
        let f = Frame::fit([-1.0, -2.0, 3.0, 2.0], 100, 5);
        assert_eq!((f.width, f.height), (110, 110));
        let (c, r) = f.to_pixel(1.0, 0.0);
        assert!((c - 55.0).abs() < 1e-9 && (r - 55.0).abs() < 1e-9);
        let (x, y) = f.to_view(c, r);
        assert!((x - 1.0).abs() < 1e-12 && y.abs() < 1e-12);
    }
}
