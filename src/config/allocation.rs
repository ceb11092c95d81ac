//! The allocation of four rotors (docs/design.md §19): B maps rotor
//! thrusts to (T, τφ, τθ, τψ); a firmware mixes with its inverse.

/// B: (T, τφ, τθ, τψ) = B·f for rotor thrusts f (thrust along +z at (x, y):
/// τ = r × f·ẑ = (y·f, −x·f), and the drag torque ±κ·f).
pub fn allocation(rotors: &[[f64; 3]; 4], kappa: f64) -> [[f64; 4]; 4] {
    [
        [1.0; 4],
        rotors.map(|r| r[1]),
        rotors.map(|r| -r[0]),
        rotors.map(|r| r[2] * kappa),
    ]
}

/// The inverse of a 4×4 matrix by Gauss–Jordan with partial pivoting;
/// `None` when it is singular (to 1e-12 of its largest pivot).
pub fn invert4(m: &[[f64; 4]; 4]) -> Option<[[f64; 4]; 4]> {
    let mut a = *m;
    let mut inv = [[0.0; 4]; 4];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let scale = m.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    for col in 0..4 {
        let p = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(col, p);
        inv.swap(col, p);
        let d = a[col][col];
        for j in 0..4 {
            a[col][j] /= d;
            inv[col][j] /= d;
        }
        for i in 0..4 {
            if i != col {
                let f = a[i][col];
                for j in 0..4 {
                    a[i][j] -= f * a[col][j];
                    inv[i][j] -= f * inv[col][j];
                }
            }
        }
    }
    Some(inv)
}
