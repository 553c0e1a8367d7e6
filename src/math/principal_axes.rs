//! Principal axes of a body: the one convention shtool uses for alignment, shape descriptors,
//! measures and body frames.
//!
//! Input: a symmetric 3 × 3 tensor about the centroid, either the second moment
//! S = ∫ (x − c)(x − c)ᵀ dm or the inertia tensor I = tr(S)·𝟙 − S (the same eigenvectors,
//! the order of the eigenvalues reversed).
//!
//! Convention of the returned [`PrincipalFrame`]:
//! * **order**: e₁ is the long axis (largest spread of S, smallest moment of I), e₃ the short
//!   axis (smallest spread, largest moment), e₂ in between;
//! * **sign**: e₁ and e₂ point to the side where the body's third moment along them,
//!   ∫ ((x − c)·e)³ dm, is positive (the heavier tail). Where that moment is not given, or
//!   vanishes to within `1e-12` of its scale (a body symmetric along e), the component of e of
//!   largest magnitude is positive instead;
//! * **handedness**: e₃ = e₁ × e₂, so the rows of [`PrincipalFrame::axes`] form a proper
//!   rotation R (det R = +1) and body coordinates are x_body = R (x − c).

/// Which tensor is given to [`principal_frame`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TensorKind {
    /// S = ∫ (x − c)(x − c)ᵀ dm: its largest eigenvalue belongs to the long axis.
    SecondMoment,
    /// I = tr(S)·𝟙 − S: its smallest eigenvalue belongs to the long axis.
    Inertia,
}

/// The third moment along a unit direction, used to fix the signs of e₁ and e₂.
///
/// `third(e)` returns ∫ ((x − c)·e)³ dm and `scale` a magnitude of the same dimension (for
/// example ∫ |x − c|³ dm) below 1e-12 of which the moment counts as zero.
pub struct ThirdMoment<'a> {
    /// ∫ ((x − c)·e)³ dm for a unit vector e.
    pub third: &'a dyn Fn([f64; 3]) -> f64,
    /// Size of the third moments of this body.
    pub scale: f64,
}

/// Principal axes and the eigenvalues that belong to them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalFrame {
    /// Rows e₁ (long axis), e₂, e₃ = e₁ × e₂: a proper rotation.
    pub axes: [[f64; 3]; 3],
    /// The eigenvalues of the given tensor along e₁, e₂, e₃: decreasing for
    /// [`TensorKind::SecondMoment`], increasing for [`TensorKind::Inertia`].
    pub values: [f64; 3],
}

impl PrincipalFrame {
    /// x_body = R x for a vector x relative to the centroid (R has the axes as rows).
    pub fn to_body(&self, x: [f64; 3]) -> [f64; 3] {
        let r = &self.axes;
        [dot(r[0], x), dot(r[1], x), dot(r[2], x)]
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Principal frame of a symmetric tensor in the convention of this module. The tensor is
/// symmetrised as (T + Tᵀ)/2 first; `third` fixes the signs of e₁ and e₂ (see the module doc).
pub fn principal_frame(
    tensor: [[f64; 3]; 3],
    kind: TensorKind,
    third: Option<&ThirdMoment>,
) -> PrincipalFrame {
    let m = nalgebra::Matrix3::from_fn(|i, j| 0.5 * (tensor[i][j] + tensor[j][i]));
    let eig = nalgebra::SymmetricEigen::new(m);
    let mut idx = [0usize, 1, 2];
    match kind {
        TensorKind::SecondMoment => {
            idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]))
        }
        TensorKind::Inertia => {
            idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))
        }
    }
    let mut axes = [[0.0; 3]; 3];
    let mut values = [0.0; 3];
    for (o, &i) in idx.iter().enumerate() {
        let c = eig.eigenvectors.column(i);
        let n = c.norm();
        axes[o] = [c[0] / n, c[1] / n, c[2] / n];
        values[o] = eig.eigenvalues[i];
    }
    for e in axes.iter_mut().take(2) {
        let t = third.map(|t| ((t.third)(*e), t.scale));
        let flip = match t {
            Some((t, scale)) if t.abs() > 1e-12 * scale.abs() => t < 0.0,
            _ => {
                let k = (0..3)
                    .max_by(|&a, &b| e[a].abs().total_cmp(&e[b].abs()))
                    .unwrap_or(0);
                e[k] < 0.0
            }
        };
        if flip {
            *e = [-e[0], -e[1], -e[2]];
        }
    }
    axes[2] = cross(axes[0], axes[1]);
    PrincipalFrame { axes, values }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(r: [[f64; 3]; 3]) -> f64 {
        dot(r[0], cross(r[1], r[2]))
    }

    /// Point masses of a body whose long axis is along (1, 1, 0)/√2 (third moment along it
    /// 4.5³ + 3³ − 4³ − 3.5³ > 0 before centring), and short axis along z.
    fn points() -> Vec<[f64; 3]> {
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let mut p = Vec::new();
        for &(a, b, c) in &[
            (-4.0, 0.0, 0.0),
            (-3.5, 0.0, 0.0),
            (3.0, 0.0, 0.0),
            (4.5, 0.0, 0.0),
            (0.0, 1.5, 0.3),
            (0.0, -2.0, -0.3),
            (0.0, 0.0, 0.5),
            (0.0, 0.0, -0.5),
        ] {
            p.push([s * (a - b), s * (a + b), c]);
        }
        let n = p.len() as f64;
        let c: [f64; 3] = std::array::from_fn(|k| p.iter().map(|q| q[k]).sum::<f64>() / n);
        p.iter()
            .map(|q| [q[0] - c[0], q[1] - c[1], q[2] - c[2]])
            .collect()
    }

    fn second_moment(p: &[[f64; 3]]) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| p.iter().map(|q| q[i] * q[j]).sum()))
    }

    #[test]
    fn order_sign_and_handedness() {
        let p = points();
        let s = second_moment(&p);
        let third = |e: [f64; 3]| p.iter().map(|q| dot(*q, e).powi(3)).sum::<f64>();
        let scale = p.iter().map(|q| dot(*q, *q).powf(1.5)).sum::<f64>();
        let t = ThirdMoment {
            third: &third,
            scale,
        };
        let f = principal_frame(s, TensorKind::SecondMoment, Some(&t));
        assert!(f.values[0] > f.values[1] && f.values[1] > f.values[2]);
        // long axis along (1, 1, 0)/√2, pointing to the heavier tail
        let s2 = std::f64::consts::FRAC_1_SQRT_2;
        assert!((dot(f.axes[0], [s2, s2, 0.0]) - 1.0).abs() < 1e-12, "{f:?}");
        assert!(third(f.axes[0]) > 0.0 && third(f.axes[1]) > 0.0);
        assert!((det(f.axes) - 1.0).abs() < 1e-12);
        // the inertia tensor gives the same axes, moments increasing
        let tr = s[0][0] + s[1][1] + s[2][2];
        let i: [[f64; 3]; 3] = std::array::from_fn(|a| {
            std::array::from_fn(|b| if a == b { tr } else { 0.0 } - s[a][b])
        });
        let g = principal_frame(i, TensorKind::Inertia, Some(&t));
        assert!(g.values[0] < g.values[1] && g.values[1] < g.values[2]);
        for k in 0..3 {
            assert!((dot(f.axes[k], g.axes[k]) - 1.0).abs() < 1e-12);
            assert!((g.values[k] - (tr - f.values[k])).abs() < 1e-12 * tr);
        }
        // body coordinates: the frame diagonalises S
        let pb: Vec<[f64; 3]> = p.iter().map(|q| f.to_body(*q)).collect();
        let sb = second_moment(&pb);
        assert!(sb[0][1].abs() + sb[0][2].abs() + sb[1][2].abs() < 1e-12 * tr);
    }

    #[test]
    fn symmetric_body_falls_back_to_the_largest_component() {
        // a box with axes along a rotated frame: third moments vanish
        let f = principal_frame(
            [[3.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.0, 0.0, 1.0]],
            TensorKind::SecondMoment,
            None,
        );
        assert!(f.values[0] > f.values[1] && f.values[1] > f.values[2]);
        for e in &f.axes[..2] {
            let k = (0..3)
                .max_by(|&a, &b| e[a].abs().total_cmp(&e[b].abs()))
                .unwrap();
            assert!(e[k] > 0.0, "{e:?}");
        }
        assert!((det(f.axes) - 1.0).abs() < 1e-12);
    }
}
