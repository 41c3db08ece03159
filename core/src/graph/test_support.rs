//! Test-only numerics: a cyclic Jacobi eigenvalue solver in f64 (stgt-core has no linear-algebra crate).

/// Widen a square f32 matrix to f64 rows.
pub fn to_f64<const N: usize>(m: &[[f32; N]; N]) -> Vec<Vec<f64>> {
    m.iter()
        .map(|r| r.iter().map(|&x| f64::from(x)).collect())
        .collect()
}

/// Eigenvalues of a symmetric matrix, ascending, by cyclic Jacobi rotations until the off-diagonal
/// Frobenius norm is below 1e-13 of the matrix norm.
pub fn eigenvalues(m: &[Vec<f64>]) -> Vec<f64> {
    let n = m.len();
    let mut a: Vec<Vec<f64>> = m.to_vec();
    let norm: f64 = a
        .iter()
        .flatten()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt()
        .max(1e-300);
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum::<f64>()
            .sqrt();
        if off < 1e-13 * norm {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                // Rotation angle that zeroes a[p][q] (Golub & Van Loan, symmetric Schur).
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (rp, rq) = (a[p].clone(), a[q].clone());
                for (k, (apk, aqk)) in rp.into_iter().zip(rq).enumerate() {
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
            }
        }
    }
    let mut ev: Vec<f64> = (0..n).map(|i| a[i][i]).collect();
    ev.sort_by(f64::total_cmp);
    ev
}

#[test]
fn jacobi_on_a_known_matrix() {
    // [[2, 1], [1, 2]] has eigenvalues 1 and 3; diag(3, -1, 5) its diagonal.
    let ev = eigenvalues(&[vec![2.0, 1.0], vec![1.0, 2.0]]);
    assert!(
        (ev[0] - 1.0).abs() < 1e-12 && (ev[1] - 3.0).abs() < 1e-12,
        "{ev:?}"
    );
    let ev = eigenvalues(&[
        vec![3.0, 0.0, 0.0],
        vec![0.0, -1.0, 0.0],
        vec![0.0, 0.0, 5.0],
    ]);
    assert_eq!(ev, vec![-1.0, 3.0, 5.0]);
}
