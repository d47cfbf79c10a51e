//! Sparse symmetric matrices in compressed sparse row form and the preconditioned conjugate
//! gradient method (Hestenes & Stiefel 1952) to solve `A x = b` for symmetric positive
//! definite `A`, with a Jacobi or a zero-fill incomplete Cholesky (IC(0), Meijerink & van der
//! Vorst 1977) preconditioner.
//!
//! Every result is the same bit for bit on any number of threads: a matrix-vector product sums
//! each row in column order, and every dot product adds fixed chunks of [`CHUNK`] terms in
//! index order, then the chunk sums in order. The incomplete Cholesky factorisation and its
//! triangular solves are sequential.

use rayon::prelude::*;

use crate::api::Progress;

/// The number of terms a dot product adds per chunk before the chunk sums are added in order.
pub const CHUNK: usize = 8192;

/// A square sparse matrix in compressed sparse row form, columns sorted within each row.
#[derive(Clone, Debug, PartialEq)]
pub struct Csr {
    pub n: usize,
    pub indptr: Vec<usize>,
    pub indices: Vec<u32>,
    pub values: Vec<f64>,
}

impl Csr {
    /// A matrix from `(row, column, value)` entries; entries at the same position are added
    /// in the order given.
    pub fn from_triplets(n: usize, entries: &[(u32, u32, f64)]) -> Csr {
        let mut count = vec![0usize; n + 1];
        for &(r, _, _) in entries {
            count[r as usize + 1] += 1;
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut next = count.clone();
        let mut cols = vec![0u32; entries.len()];
        let mut vals = vec![0f64; entries.len()];
        for &(r, c, v) in entries {
            let k = next[r as usize];
            cols[k] = c;
            vals[k] = v;
            next[r as usize] += 1;
        }
        let rows: Vec<Vec<(u32, f64)>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut row: Vec<(u32, f64)> = (count[i]..count[i + 1]).map(|k| (cols[k], vals[k])).collect();
                // stable: duplicates keep the order they were given in
                row.sort_by_key(|e| e.0);
                let mut merged: Vec<(u32, f64)> = Vec::with_capacity(row.len());
                for (c, v) in row {
                    match merged.last_mut() {
                        Some(last) if last.0 == c => last.1 += v,
                        _ => merged.push((c, v)),
                    }
                }
                merged
            })
            .collect();
        Csr::from_rows(rows)
    }

    /// A matrix from its rows, each a list of `(column, value)` sorted by column.
    pub fn from_rows(rows: Vec<Vec<(u32, f64)>>) -> Csr {
        let n = rows.len();
        let mut indptr = Vec::with_capacity(n + 1);
        indptr.push(0);
        for row in &rows {
            indptr.push(indptr[indptr.len() - 1] + row.len());
        }
        let nnz = indptr[n];
        let mut indices = vec![0u32; nnz];
        let mut values = vec![0f64; nnz];
        // runs of rows copied in parallel, each into its own stretch of the arrays
        const RUN: usize = 4096;
        let mut pieces = Vec::with_capacity(n.div_ceil(RUN));
        let (mut idx, mut val) = (&mut indices[..], &mut values[..]);
        for (k, run) in rows.chunks(RUN).enumerate() {
            let len = indptr[k * RUN + run.len()] - indptr[k * RUN];
            let (i, rest_i) = idx.split_at_mut(len);
            let (v, rest_v) = val.split_at_mut(len);
            (idx, val) = (rest_i, rest_v);
            pieces.push((run, i, v));
        }
        pieces.into_par_iter().for_each(|(run, idx, val)| {
            let entries = run.iter().flatten();
            for ((i, v), &(c, x)) in idx.iter_mut().zip(val.iter_mut()).zip(entries) {
                *i = c;
                *v = x;
            }
        });
        Csr {
            n,
            indptr,
            indices,
            values,
        }
    }

    /// The entries `(column, value)` of row `i`.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.indptr[i]..self.indptr[i + 1];
        self.indices[r.clone()]
            .iter()
            .zip(&self.values[r])
            .map(|(&c, &v)| (c as usize, v))
    }

    /// The diagonal (0 where a row has no diagonal entry).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n)
            .into_par_iter()
            .map(|i| self.row(i).find(|&(c, _)| c == i).map_or(0.0, |(_, v)| v))
            .collect()
    }

    /// `out = A x` with the values rounded to single precision (half the memory traffic; the
    /// products and sums stay in double precision).
    fn mul_vec_f32(&self, values: &[f32], x: &[f64], out: &mut [f64]) {
        out.par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, o)| {
                let r = self.indptr[i]..self.indptr[i + 1];
                let mut s = 0.0;
                for (&c, &v) in self.indices[r.clone()].iter().zip(&values[r]) {
                    s += v as f64 * x[c as usize];
                }
                *o = s;
            });
    }

    /// `out = A x`.
    pub fn mul_vec(&self, x: &[f64], out: &mut [f64]) {
        out.par_iter_mut()
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, o)| {
                let mut s = 0.0;
                for (c, v) in self.row(i) {
                    s += v * x[c];
                }
                *o = s;
            });
    }
}

/// `Σ a_i b_i` in a fixed order (see the module docs).
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let partial: Vec<f64> = a
        .par_chunks(CHUNK)
        .zip(b.par_chunks(CHUNK))
        .map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum::<f64>())
        .collect();
    partial.iter().sum()
}

/// How the conjugate gradient is preconditioned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preconditioner {
    /// Divide by the diagonal.
    Jacobi,
    /// Zero-fill incomplete Cholesky `A ≈ L Lᵀ`, `L` with the pattern of A's lower triangle,
    /// on diagonal blocks of [`BLOCK_ROWS`] rows (one block for smaller systems).
    IncompleteCholesky,
}

/// A coarse space for a two-level preconditioner: the unknowns grouped into aggregates (for
/// an image, blocks of pixels), with the prolongation `P` that copies an aggregate's value to
/// its members.
#[derive(Clone, Debug, PartialEq)]
pub struct Aggregates {
    /// The aggregate of every unknown, `0..count`.
    pub of: Vec<u32>,
    pub count: usize,
}

/// The Galerkin coarse matrix `Pᵀ A P` as a dense Cholesky factor.
struct Coarse<'a> {
    agg: &'a Aggregates,
    /// Row-major lower factor, `count x count`.
    factor: Vec<f64>,
}

impl<'a> Coarse<'a> {
    fn new(a: &Csr, agg: &'a Aggregates) -> Coarse<'a> {
        let nc = agg.count;
        let mut m = vec![0.0; nc * nc];
        for i in 0..a.n {
            let ci = agg.of[i] as usize;
            for (j, v) in a.row(i) {
                m[ci * nc + agg.of[j] as usize] += v;
            }
        }
        // a coarse matrix may be singular (an aggregate group with no constraint): a relative
        // shift of 1e-10 of the mean diagonal keeps the factor defined
        let shift = 1e-10 * (0..nc).map(|k| m[k * nc + k]).sum::<f64>() / nc.max(1) as f64;
        for k in 0..nc {
            m[k * nc + k] += shift;
        }
        // dense Cholesky, row by row: L_ij = (M_ij - Σ_{k<j} L_ik L_jk) / L_jj
        for i in 0..nc {
            for j in 0..=i {
                let mut s = m[i * nc + j];
                let (ri, rj) = (&m[i * nc..i * nc + j], &m[j * nc..j * nc + j]);
                for (x, y) in ri.iter().zip(rj) {
                    s -= x * y;
                }
                m[i * nc + j] = if i == j {
                    if s > 0.0 {
                        s.sqrt()
                    } else {
                        1.0
                    }
                } else {
                    s / m[j * nc + j]
                };
            }
            for j in i + 1..nc {
                m[i * nc + j] = 0.0;
            }
        }
        Coarse { agg, factor: m }
    }

    /// `z += P (Pᵀ A P)⁻¹ Pᵀ r`.
    fn add_correction(&self, r: &[f64], z: &mut [f64]) {
        let nc = self.agg.count;
        let mut y = vec![0.0; nc];
        for (ri, &c) in r.iter().zip(&self.agg.of) {
            y[c as usize] += ri;
        }
        let l = &self.factor;
        for i in 0..nc {
            let mut s = y[i];
            for k in 0..i {
                s -= l[i * nc + k] * y[k];
            }
            y[i] = s / l[i * nc + i];
        }
        // backward, row by row of L (contiguous): y_i is final once the rows below are done
        for i in (0..nc).rev() {
            let yi = y[i] / l[i * nc + i];
            y[i] = yi;
            for (yk, lik) in y[..i].iter_mut().zip(&l[i * nc..i * nc + i]) {
                *yk -= lik * yi;
            }
        }
        z.par_iter_mut()
            .zip(self.agg.of.par_iter())
            .for_each(|(z, &c)| *z += y[c as usize]);
    }
}

/// Rows per block of the block incomplete Cholesky preconditioner: the blocks are factored and
/// solved independently (in parallel), couplings between blocks are dropped. Fixed, so the
/// result does not depend on the number of threads.
pub const BLOCK_ROWS: usize = 1 << 15;

/// A lower-triangular factor with the pattern of the lower triangle of a diagonal block of a
/// matrix, each row's diagonal last, local column indices, stored in single precision.
struct Lower {
    indptr: Vec<usize>,
    indices: Vec<u32>,
    values: Vec<f32>,
}

impl Lower {
    /// IC(0) of the diagonal block `start..end` of `a`. A pivot that is not positive (which
    /// cannot happen for the M-matrices of a graph Laplacian plus a non-negative diagonal, but
    /// may with rounding) is replaced by the row's diagonal entry of `a`, which keeps the
    /// preconditioner positive definite.
    fn incomplete_cholesky(a: &Csr, start: usize, end: usize) -> Lower {
        let n = end - start;
        let mut indptr = Vec::with_capacity(n + 1);
        indptr.push(0);
        let mut indices: Vec<u32> = Vec::new();
        let mut values: Vec<f64> = Vec::new();
        // where the current row's entry of each local column is
        let mut pos = vec![usize::MAX; n];
        for li in 0..n {
            let i = start + li;
            let row_start = indices.len();
            let mut diag = 0.0;
            for (c, v) in a.row(i) {
                if c >= start && c < i {
                    indices.push((c - start) as u32);
                    values.push(v);
                } else if c == i {
                    diag = v;
                }
            }
            for k in row_start..indices.len() {
                pos[indices[k] as usize] = k;
            }
            // L_ik = (A_ik - Σ_{j<k} L_ij L_kj) / L_kk, columns in increasing order
            for k in row_start..indices.len() {
                let col = indices[k] as usize;
                let (ks, ke) = (indptr[col], indptr[col + 1] - 1); // row col without its diagonal
                let mut s = values[k];
                for m in ks..ke {
                    let p = pos[indices[m] as usize];
                    if p != usize::MAX && p < k {
                        s -= values[p] * values[m];
                    }
                }
                values[k] = s / values[indptr[col + 1] - 1];
            }
            let mut d = diag;
            for v in &values[row_start..] {
                d -= v * v;
            }
            let pivot = if d > 1e-12 * diag.abs() && d > 0.0 {
                d
            } else if diag > 0.0 {
                diag
            } else {
                1.0
            };
            for k in row_start..indices.len() {
                pos[indices[k] as usize] = usize::MAX;
            }
            indices.push(li as u32);
            values.push(pivot.sqrt());
            indptr.push(indices.len());
        }
        Lower {
            indptr,
            indices,
            values: values.into_iter().map(|v| v as f32).collect(),
        }
    }

    /// `z = (L Lᵀ)⁻¹ r` on the block's rows.
    fn solve(&self, r: &[f64], z: &mut [f64]) {
        let n = r.len();
        // forward: L y = r
        for i in 0..n {
            let (s, e) = (self.indptr[i], self.indptr[i + 1] - 1);
            let mut v = r[i];
            for k in s..e {
                v -= self.values[k] as f64 * z[self.indices[k] as usize];
            }
            z[i] = v / self.values[e] as f64;
        }
        // backward: Lᵀ z = y, column by column of Lᵀ (row by row of L, last first)
        for i in (0..n).rev() {
            let (s, e) = (self.indptr[i], self.indptr[i + 1] - 1);
            let zi = z[i] / self.values[e] as f64;
            z[i] = zi;
            for k in s..e {
                z[self.indices[k] as usize] -= self.values[k] as f64 * zi;
            }
        }
    }
}

/// IC(0) of the diagonal blocks of [`BLOCK_ROWS`] rows.
struct BlockCholesky {
    blocks: Vec<Lower>,
}

impl BlockCholesky {
    fn new(a: &Csr) -> BlockCholesky {
        let starts: Vec<usize> = (0..a.n).step_by(BLOCK_ROWS).collect();
        BlockCholesky {
            blocks: starts
                .into_par_iter()
                .map(|s| Lower::incomplete_cholesky(a, s, (s + BLOCK_ROWS).min(a.n)))
                .collect(),
        }
    }

    fn solve(&self, r: &[f64], z: &mut [f64]) {
        z.par_chunks_mut(BLOCK_ROWS)
            .zip(r.par_chunks(BLOCK_ROWS))
            .zip(self.blocks.par_iter())
            .for_each(|((z, r), l)| l.solve(r, z));
    }
}

/// How a conjugate gradient solve ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveReport {
    pub iterations: usize,
    /// `‖b - A x‖ / ‖b‖` at the end (0 when `b = 0`).
    pub relative_residual: f64,
    pub converged: bool,
}

/// Solves `A x = b` for symmetric positive definite `A` by preconditioned conjugate gradient,
/// from `x` as the initial guess, until `‖b - A x‖ <= tolerance ‖b‖` or `max_iterations`.
/// The iterations apply `A` and the preconditioner in single precision (vectors, products
/// and sums in double): a relative change of the matrix under 1e-7, far below any useful
/// tolerance, for a third less memory traffic.
///
/// With `coarse` aggregates the preconditioner is two-level additive: the one-level
/// preconditioner plus the exact coarse correction `P (Pᵀ A P)⁻¹ Pᵀ`, which carries
/// information across the whole domain in one step (what a one-level method needs hundreds
/// of iterations for); the initial guess then gets the coarse correction of its residual too.
pub fn pcg(
    a: &Csr,
    b: &[f64],
    x: &mut [f64],
    tolerance: f64,
    max_iterations: usize,
    preconditioner: Preconditioner,
    coarse: Option<&Aggregates>,
) -> SolveReport {
    pcg_reporting(
        a,
        b,
        x,
        tolerance,
        max_iterations,
        preconditioner,
        coarse,
        Progress::none(),
    )
}

/// [`pcg`], reporting after each iteration how far the residual has come down on a log
/// scale, from where it started to `tolerance` (or the share of `max_iterations` done, if
/// more).
#[allow(clippy::too_many_arguments)]
pub fn pcg_reporting(
    a: &Csr,
    b: &[f64],
    x: &mut [f64],
    tolerance: f64,
    max_iterations: usize,
    preconditioner: Preconditioner,
    coarse: Option<&Aggregates>,
    progress: Progress,
) -> SolveReport {
    let n = a.n;
    assert_eq!(b.len(), n);
    assert_eq!(x.len(), n);
    let b_norm = dot(b, b).sqrt();
    if b_norm == 0.0 {
        x.iter_mut().for_each(|v| *v = 0.0);
        return SolveReport {
            iterations: 0,
            relative_residual: 0.0,
            converged: true,
        };
    }
    let factor = match preconditioner {
        Preconditioner::IncompleteCholesky => Some(BlockCholesky::new(a)),
        Preconditioner::Jacobi => None,
    };
    let inv_diag: Vec<f64> = a
        .diagonal()
        .into_iter()
        .map(|d| if d > 0.0 { 1.0 / d } else { 1.0 })
        .collect();
    let coarse = coarse.map(|agg| {
        assert_eq!(agg.of.len(), n, "one aggregate per unknown");
        Coarse::new(a, agg)
    });
    let precondition = |r: &[f64], z: &mut [f64]| {
        match &factor {
            Some(l) => l.solve(r, z),
            None => z
                .par_iter_mut()
                .zip(r.par_iter().zip(inv_diag.par_iter()))
                .for_each(|(z, (r, d))| *z = r * d),
        }
        if let Some(c) = &coarse {
            c.add_correction(r, z);
        }
    };

    let values32: Vec<f32> = a.values.iter().map(|&v| v as f32).collect();
    let mut r = vec![0.0; n];
    let residual_of = |x: &[f64], r: &mut [f64]| {
        a.mul_vec_f32(&values32, x, r);
        r.par_iter_mut().zip(b.par_iter()).for_each(|(r, b)| *r = b - *r);
    };
    residual_of(x, &mut r);
    if let Some(c) = &coarse {
        c.add_correction(&r.clone(), x);
        residual_of(x, &mut r);
    }
    let mut z = vec![0.0; n];
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut q = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let mut residual = dot(&r, &r).sqrt() / b_norm;
    let start = residual;
    let report = |residual: f64, iterations: usize| {
        let orders = (start / tolerance).ln();
        let by_residual = if orders > 0.0 && residual > 0.0 {
            (start / residual).ln() / orders
        } else {
            1.0
        };
        progress.report(by_residual.max(iterations as f64 / max_iterations.max(1) as f64));
    };
    let mut iterations = 0;
    while residual > tolerance && iterations < max_iterations {
        a.mul_vec_f32(&values32, &p, &mut q);
        let pq = dot(&p, &q);
        if pq <= 0.0 || !pq.is_finite() {
            break;
        }
        let alpha = rz / pq;
        x.par_iter_mut()
            .zip(p.par_iter())
            .for_each(|(x, p)| *x += alpha * p);
        r.par_iter_mut()
            .zip(q.par_iter())
            .for_each(|(r, q)| *r -= alpha * q);
        iterations += 1;
        residual = dot(&r, &r).sqrt() / b_norm;
        report(residual, iterations);
        if residual <= tolerance {
            break;
        }
        precondition(&r, &mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        p.par_iter_mut()
            .zip(z.par_iter())
            .for_each(|(p, z)| *p = z + beta * *p);
    }
    SolveReport {
        iterations,
        relative_residual: residual,
        converged: residual <= tolerance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A random graph Laplacian on `n` nodes (a path plus random extra edges) plus a positive
    /// diagonal on some nodes: the kind of matrix KNN matting solves.
    fn laplacian_system(n: usize, seed: u64) -> Csr {
        let mut s = seed;
        let mut edges = Vec::new();
        for i in 0..n - 1 {
            edges.push((i, i + 1, 0.5 + lcg(&mut s)));
        }
        for _ in 0..3 * n {
            let i = (lcg(&mut s) * n as f64) as usize;
            let j = (lcg(&mut s) * n as f64) as usize;
            if i != j {
                edges.push((i, j, lcg(&mut s)));
            }
        }
        let mut t = Vec::new();
        let mut deg = vec![0.0; n];
        for &(i, j, w) in &edges {
            t.push((i as u32, j as u32, -w));
            t.push((j as u32, i as u32, -w));
            deg[i] += w;
            deg[j] += w;
        }
        for (i, d) in deg.iter().enumerate() {
            let constraint = if i % 7 == 0 { 0.2 } else { 0.0 };
            t.push((i as u32, i as u32, d + constraint));
        }
        Csr::from_triplets(n, &t)
    }

    #[test]
    fn triplets_merge_and_sort() {
        let m = Csr::from_triplets(3, &[(0, 2, 1.0), (0, 0, 2.0), (0, 2, 0.5), (2, 1, -1.0)]);
        assert_eq!(m.indptr, vec![0, 2, 2, 3]);
        assert_eq!(m.indices, vec![0, 2, 1]);
        assert_eq!(m.values, vec![2.0, 1.5, -1.0]);
        let mut out = vec![0.0; 3];
        m.mul_vec(&[1.0, 2.0, 3.0], &mut out);
        assert_eq!(out, vec![6.5, 0.0, -2.0]);
        assert_eq!(m.diagonal(), vec![2.0, 0.0, 0.0]);
    }

    #[test]
    fn pcg_finds_a_known_solution() {
        let n = 500;
        let a = laplacian_system(n, 3);
        let mut s = 9;
        let want: Vec<f64> = (0..n).map(|_| lcg(&mut s) * 4.0 - 1.0).collect();
        let mut b = vec![0.0; n];
        a.mul_vec(&want, &mut b);
        let groups = Aggregates {
            of: (0..n as u32).map(|i| i / 10).collect(),
            count: n.div_ceil(10),
        };
        for pre in [Preconditioner::Jacobi, Preconditioner::IncompleteCholesky] {
            for coarse in [None, Some(&groups)] {
                let mut x = vec![0.0; n];
                // the matrix is applied in single precision: 1e-7 is about as far as it goes
                let rep = pcg(&a, &b, &mut x, 1e-7, 5000, pre, coarse);
                assert!(rep.converged, "{pre:?}: {rep:?}");
                let err = x
                    .iter()
                    .zip(&want)
                    .map(|(x, w)| (x - w).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-4, "{pre:?} coarse {}: max error {err}", coarse.is_some());
            }
        }
    }

    #[test]
    fn incomplete_cholesky_is_exact_on_a_tridiagonal_matrix() {
        // no fill-in: IC(0) is the full Cholesky factor, so PCG converges in one step
        let n = 50;
        let mut t = Vec::new();
        for i in 0..n as u32 {
            t.push((i, i, 4.0));
            if i > 0 {
                t.push((i, i - 1, -1.0));
                t.push((i - 1, i, -1.0));
            }
        }
        let a = Csr::from_triplets(n, &t);
        let b: Vec<f64> = (0..n).map(|i| (i % 5) as f64).collect();
        let mut x = vec![0.0; n];
        let rep = pcg(
            &a,
            &b,
            &mut x,
            1e-12,
            100,
            Preconditioner::IncompleteCholesky,
            None,
        );
        assert!(rep.converged && rep.iterations <= 2, "{rep:?}");
        let mut jac = vec![0.0; n];
        let rj = pcg(&a, &b, &mut jac, 1e-12, 100, Preconditioner::Jacobi, None);
        assert!(rj.iterations > rep.iterations, "{rj:?}");
    }

    #[test]
    fn coarse_level_cuts_iterations_on_a_grid() {
        // a 4-neighbour grid Laplacian of 100 x 100 held (λ = 0.2) at two corners only: the
        // values must travel across the whole grid, which one-level methods do slowly
        let side = 100usize;
        let n = side * side;
        let id = |y: usize, x: usize| (y * side + x) as u32;
        let mut t = Vec::new();
        for y in 0..side {
            for x in 0..side {
                let mut deg = 0.0;
                for (dy, dx) in [(0isize, 1isize), (1, 0), (0, -1), (-1, 0)] {
                    let (ny, nx) = (y as isize + dy, x as isize + dx);
                    if ny >= 0 && nx >= 0 && (ny as usize) < side && (nx as usize) < side {
                        t.push((id(y, x), id(ny as usize, nx as usize), -1.0));
                        deg += 1.0;
                    }
                }
                let held = (y, x) == (0, 0) || (y, x) == (side - 1, side - 1);
                t.push((id(y, x), id(y, x), deg + if held { 0.2 } else { 0.0 }));
            }
        }
        let a = Csr::from_triplets(n, &t);
        let mut b = vec![0.0; n];
        b[0] = 0.2 * 1.0;
        b[n - 1] = 0.2 * 3.0;
        let groups = Aggregates {
            of: (0..n)
                .map(|i| ((i / side / 10) * 10 + (i % side) / 10) as u32)
                .collect(),
            count: 100,
        };
        for pre in [Preconditioner::Jacobi, Preconditioner::IncompleteCholesky] {
            let solve = |coarse| {
                let mut x = vec![0.0; n];
                let rep = pcg(&a, &b, &mut x, 1e-6, 10_000, pre, coarse);
                (x, rep)
            };
            let (x1, one) = solve(None);
            let (x2, two) = solve(Some(&groups));
            assert!(one.converged && two.converged);
            assert!(two.iterations * 2 < one.iterations, "{pre:?}: {one:?} vs {two:?}");
            for (p, q) in x1.iter().zip(&x2) {
                assert!((p - q).abs() < 1e-3, "{p} vs {q}");
            }
            // by symmetry the centre lies half-way between the held values
            let c = x2[(side / 2) * side + side / 2 - 1] + x2[(side / 2 - 1) * side + side / 2];
            assert!((c / 2.0 - 2.0).abs() < 0.05, "{c}");
        }
    }

    #[test]
    fn zero_right_hand_side_gives_zero() {
        let a = laplacian_system(30, 4);
        let mut x = vec![1.0; 30];
        let rep = pcg(&a, &[0.0; 30], &mut x, 1e-10, 100, Preconditioner::Jacobi, None);
        assert_eq!(rep.iterations, 0);
        assert!(x.iter().all(|&v| v == 0.0));
    }

    #[test]
    fn same_bits_on_any_number_of_threads() {
        let n = 40_000;
        let a = laplacian_system(n, 5);
        let b: Vec<f64> = (0..n).map(|i| ((i * 31) % 17) as f64 * 0.1).collect();
        let solve = |threads, pre| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let mut x = vec![0.0; n];
                    let rep = pcg(&a, &b, &mut x, 1e-8, 60, pre, None);
                    (x, rep)
                })
        };
        for pre in [Preconditioner::Jacobi, Preconditioner::IncompleteCholesky] {
            let one = solve(1, pre);
            assert_eq!(one, solve(3, pre));
            assert_eq!(one, solve(8, pre));
        }
    }
}
