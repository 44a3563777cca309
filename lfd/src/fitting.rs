//! Constraint models fitted to the poses of one in-contact motion phase (paper Sec. V-C-1,
//! after Li & Brock's CoRL 2018 fitting): a plane (its normal), a line (its direction) and a
//! revolute joint (axis direction and a point on it), each with its residual; and the phase's
//! angular displacement (the paper's 30° rule between translation and rotation).

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A plane through `point_m` with unit `normal` (base frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneFit {
    pub normal: [f64; 3],
    pub point_m: [f64; 3],
    /// RMS distance of the positions from the plane, m.
    pub residual_m: f64,
}

/// A line through `point_m` along unit `direction`, pointing from the first position to the
/// last (base frame).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    pub direction: [f64; 3],
    pub point_m: [f64; 3],
    /// RMS distance of the positions from the line, m.
    pub residual_m: f64,
}

/// A revolute joint: unit axis (right-handed with the observed rotation) through `point_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RevoluteFit {
    pub axis: [f64; 3],
    pub point_m: [f64; 3],
    /// Rotation from the first pose to the last about the axis, rad.
    pub angle_rad: f64,
    /// RMS distance between the observed positions and those the model predicts, m.
    pub residual_m: f64,
}

/// Every model fitted to one phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhaseFit {
    pub plane: Option<PlaneFit>,
    pub line: Option<LineFit>,
    pub revolute: Option<RevoluteFit>,
    /// Largest rotation of the hand from its pose at the start of the phase, rad.
    pub angular_displacement_rad: f64,
}

fn mean_and_scatter(p: &[Vector3<f64>]) -> (Vector3<f64>, SymmetricEigen<f64, nalgebra::U3>) {
    let n = p.len().max(1) as f64;
    let mean = p.iter().sum::<Vector3<f64>>() / n;
    let mut c = Matrix3::zeros();
    for x in p {
        let d = x - mean;
        c += d * d.transpose();
    }
    (mean, SymmetricEigen::new(c / n))
}

fn sorted_eigen(e: &SymmetricEigen<f64, nalgebra::U3>) -> [(f64, Vector3<f64>); 3] {
    let mut v: Vec<(f64, Vector3<f64>)> = (0..3)
        .map(|i| (e.eigenvalues[i], e.eigenvectors.column(i).into_owned()))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    [v[0], v[1], v[2]]
}

/// Plane through the positions (least squares): the normal is the direction of least spread,
/// oriented to have a positive z (up) component where it has one.
pub fn fit_plane(positions: &[[f64; 3]]) -> Option<PlaneFit> {
    if positions.len() < 3 {
        return None;
    }
    let p: Vec<Vector3<f64>> = positions.iter().map(|x| Vector3::from(*x)).collect();
    let (mean, e) = mean_and_scatter(&p);
    let [(l0, n), (_, _), (l2, _)] = sorted_eigen(&e);
    if l2 <= 0.0 {
        return None;
    }
    let n = if n.z < 0.0 { -n } else { n };
    Some(PlaneFit {
        normal: n.into(),
        point_m: mean.into(),
        residual_m: l0.max(0.0).sqrt(),
    })
}

/// Line through the positions (least squares): the direction of most spread, pointing from the
/// first position towards the last.
pub fn fit_line(positions: &[[f64; 3]]) -> Option<LineFit> {
    if positions.len() < 2 {
        return None;
    }
    let p: Vec<Vector3<f64>> = positions.iter().map(|x| Vector3::from(*x)).collect();
    let (mean, e) = mean_and_scatter(&p);
    let [(l0, _), (l1, _), (l2, d)] = sorted_eigen(&e);
    if l2 <= 0.0 {
        return None;
    }
    let forward = p[p.len() - 1] - p[0];
    let d = if d.dot(&forward) < 0.0 { -d } else { d };
    Some(LineFit {
        direction: d.into(),
        point_m: mean.into(),
        residual_m: (l0 + l1).max(0.0).sqrt(),
    })
}

/// Revolute joint through the poses: the axis from the relative rotations `R_i R_0ᵀ`, the
/// point from the rigid-motion constraint `p_i − c = R_i R_0ᵀ (p_0 − c)` solved in least
/// squares (along the axis `c` is unobservable: the point nearest the positions' mean is
/// reported). Needs a rotation of a few degrees to be meaningful.
pub fn fit_revolute(poses: &[Isometry3<f64>]) -> Option<RevoluteFit> {
    const MIN_ROTATION_RAD: f64 = 0.02;
    if poses.len() < 3 {
        return None;
    }
    let r0 = poses[0].rotation;
    // Axis: the principal direction of the rotation increments (Σ Δw Δwᵀ over steps of about
    // `STRIDE` poses), signed like the net rotation. A tilt of the hand that happens apart
    // from the turn (a part settling in a hole) adds energy off the axis but does not pull
    // the axis towards itself, as averaging rotation vectors would.
    const STRIDE: usize = 10;
    let mut m = Matrix3::<f64>::zeros();
    let mut k = 0;
    while k + STRIDE < poses.len() {
        let dw = (poses[k + STRIDE].rotation * poses[k].rotation.inverse()).scaled_axis();
        m += dw * dw.transpose();
        k += STRIDE;
    }
    let net = (poses[poses.len() - 1].rotation * r0.inverse()).scaled_axis();
    if net.norm() < MIN_ROTATION_RAD || m.norm() < 1e-12 {
        return None;
    }
    let eig = m.symmetric_eigen();
    let imax = eig.eigenvalues.imax();
    let mut u: Vector3<f64> = eig.eigenvectors.column(imax).into_owned();
    if u.dot(&net) < 0.0 {
        u = -u;
    }
    // Point: every position obeys p_i = (I − Rrel_i) c + Rrel_i p_0 with Rrel_i = R_i R_0ᵀ.
    // Solve for c and the true start position p_0 together (6 unknowns, least squares over
    // all poses), so that no single noisy pose anchors the fit; a small pull of c along u
    // towards the positions' mean makes the system regular.
    let mean = poses
        .iter()
        .map(|x| x.translation.vector)
        .sum::<Vector3<f64>>()
        / poses.len() as f64;
    let mut a = nalgebra::Matrix6::<f64>::zeros();
    let mut b = nalgebra::Vector6::<f64>::zeros();
    let rels: Vec<Matrix3<f64>> = poses
        .iter()
        .map(|p| {
            (p.rotation * r0.inverse())
                .to_rotation_matrix()
                .into_inner()
        })
        .collect();
    for (pose, rrel) in poses.iter().zip(&rels) {
        let mut row = nalgebra::Matrix3x6::<f64>::zeros();
        row.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() - rrel));
        row.fixed_view_mut::<3, 3>(0, 3).copy_from(rrel);
        a += row.transpose() * row;
        b += row.transpose() * pose.translation.vector;
    }
    let reg = 1e-6 * poses.len() as f64;
    let uu = u * u.transpose();
    let mut a_cc = a.fixed_view_mut::<3, 3>(0, 0);
    a_cc += reg * uu;
    let mut b_c = b.fixed_rows_mut::<3>(0);
    b_c += reg * uu * mean;
    let x = a.lu().solve(&b)?;
    let c = Vector3::new(x[0], x[1], x[2]);
    let p0 = Vector3::new(x[3], x[4], x[5]);
    let mut sq = 0.0;
    for (pose, rrel) in poses.iter().zip(&rels) {
        let predicted = c + rrel * (p0 - c);
        sq += (predicted - pose.translation.vector).norm_squared();
    }
    let last = poses[poses.len() - 1].rotation * r0.inverse();
    let angle = last.scaled_axis().dot(&u);
    Some(RevoluteFit {
        axis: u.into(),
        point_m: c.into(),
        angle_rad: angle,
        residual_m: (sq / poses.len() as f64).sqrt(),
    })
}

/// Largest rotation of the hand from its first orientation, rad.
pub fn angular_displacement_rad(rotations: &[UnitQuaternion<f64>]) -> f64 {
    let Some(first) = rotations.first() else {
        return 0.0;
    };
    rotations
        .iter()
        .map(|r| r.angle_to(first))
        .fold(0.0, f64::max)
}

/// All models for one phase.
pub fn fit_phase(poses: &[Isometry3<f64>]) -> PhaseFit {
    let positions: Vec<[f64; 3]> = poses.iter().map(|p| p.translation.vector.into()).collect();
    let rotations: Vec<UnitQuaternion<f64>> = poses.iter().map(|p| p.rotation).collect();
    PhaseFit {
        plane: fit_plane(&positions),
        line: fit_line(&positions),
        revolute: fit_revolute(poses),
        angular_displacement_rad: angular_displacement_rad(&rotations),
    }
}
