//! Small dense symmetric positive definite systems, solved in place without
//! allocation (the joint-space and estimator systems have a handful of
//! unknowns, where a general library's bookkeeping costs more than the
//! arithmetic). Matrices are n x n slices, column-major; only the lower
//! triangle (`a[c * n + r]`, `r >= c`) is read.

/// Overwrites the lower triangle of `a` with its Cholesky factor `L`
/// (`a = L L^T`); false if `a` is not positive definite.
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    cholesky(a, n)
}

/// [`cholesky_in_place`]'s body, inlined where `n` is a constant (the loops then unroll).
#[inline(always)]
fn cholesky(a: &mut [f64], n: usize) -> bool {
    debug_assert!(a.len() >= n * n);
    for j in 0..n {
        let mut d = a[j * n + j];
        for p in 0..j {
            d -= a[p * n + j] * a[p * n + j];
        }
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[j * n + i];
            for p in 0..j {
                s -= a[p * n + i] * a[p * n + j];
            }
            a[j * n + i] = s / d;
        }
    }
    true
}

/// Solves `L L^T x = b` for the factor from [`cholesky_in_place`], leaving `x` in `b`.
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    forward_substitute(l, n, b, 0);
    backward_substitute(l, n, b);
}

/// Solves `L y = b` in place for `b` zero above row `first`: those rows stay zero and their
/// terms, all zero, are not subtracted (the same numbers as from row 0).
#[inline(always)]
fn forward_substitute(l: &[f64], n: usize, b: &mut [f64], first: usize) {
    for i in first..n {
        let mut s = b[i];
        for p in first..i {
            s -= l[p * n + i] * b[p];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solves `L^T x = y` in place.
#[inline(always)]
fn backward_substitute(l: &[f64], n: usize, b: &mut [f64]) {
    for i in (0..n).rev() {
        let mut s = b[i];
        for p in i + 1..n {
            s -= l[i * n + p] * b[p];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solves `a x = b` (a destroyed), leaving `x` in `b`; false if `a` is not positive definite.
pub fn spd_solve_in_place(a: &mut [f64], b: &mut [f64]) -> bool {
    let n = b.len();
    if !cholesky_in_place(a, n) {
        return false;
    }
    cholesky_solve(a, n, b);
    true
}

/// Writes `a^-1` into `inv` (a destroyed; both n x n); false if `a` is not positive definite.
/// Sizes 2 to 4 (the joint sub-steps' systems) take a copy of the same arithmetic compiled for
/// that size: the same numbers, without the loops' bookkeeping.
pub fn spd_inverse(a: &mut [f64], inv: &mut [f64], n: usize) -> bool {
    match n {
        2 => spd_inverse_of::<2>(a, inv),
        3 => spd_inverse_of::<3>(a, inv),
        4 => spd_inverse_of::<4>(a, inv),
        _ => spd_inverse_body(a, inv, n),
    }
}

fn spd_inverse_of<const N: usize>(a: &mut [f64], inv: &mut [f64]) -> bool {
    spd_inverse_body(&mut a[..N * N], &mut inv[..N * N], N)
}

#[inline(always)]
fn spd_inverse_body(a: &mut [f64], inv: &mut [f64], n: usize) -> bool {
    if !cholesky(a, n) {
        return false;
    }
    for c in 0..n {
        let col = &mut inv[c * n..(c + 1) * n];
        col.fill(0.0);
        col[c] = 1.0;
        forward_substitute(a, n, col, c);
        backward_substitute(a, n, col);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve_and_inverse() {
        let m = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let (mut a, mut inv) = (m, [0.0; 9]);
        assert!(spd_inverse(&mut a, &mut inv, 3));
        for r in 0..3 {
            for c in 0..3 {
                let p: f64 = (0..3).map(|k| m[r * 3 + k] * inv[k * 3 + c]).sum();
                assert!((p - if r == c { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
        let (mut a, mut b) = (m, [1.0, 2.0, 3.0]);
        assert!(spd_solve_in_place(&mut a, &mut b));
        for r in 0..3 {
            let p: f64 = (0..3).map(|k| m[r * 3 + k] * b[k]).sum();
            assert!((p - [1.0, 2.0, 3.0][r]).abs() < 1e-14);
        }
        assert!(!spd_solve_in_place(&mut [1.0, 2.0, 2.0, 1.0], &mut [1.0, 1.0]));
    }

    #[test]
    fn the_inverse_is_the_solve_of_each_unit_column_to_the_bit() {
        // spd_inverse skips the forward substitution's leading zeros: the same numbers as
        // cholesky_solve of each unit vector, on SPD matrices of sizes 1 to 8 (A = B B^T + I).
        let mut x: u64 = 13;
        let mut next = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in 1..=8 {
            let b: Vec<f64> = (0..n * n).map(|_| next()).collect();
            let m: Vec<f64> = (0..n * n).map(|k| (0..n).map(|p| b[(k / n) * n + p] * b[(k % n) * n + p]).sum::<f64>() + if k / n == k % n { 1.0 } else { 0.0 }).collect();
            let (mut a, mut inv) = (m.clone(), vec![0.0; n * n]);
            assert!(spd_inverse(&mut a, &mut inv, n));
            let mut l = m.clone();
            assert!(cholesky_in_place(&mut l, n));
            for c in 0..n {
                let mut e = vec![0.0; n];
                e[c] = 1.0;
                cholesky_solve(&l, n, &mut e);
                assert_eq!(inv[c * n..(c + 1) * n].iter().map(|v| v.to_bits()).collect::<Vec<_>>(), e.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), "n {n}, column {c}");
            }
        }
    }
}
