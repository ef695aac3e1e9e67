//! Conversions between rapier's f32 glam math and our f64 nalgebra math.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Pose, Real, Rotation, Vector};

/// A rapier pose as an f64 isometry.
pub fn isometry(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let q = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::new_normalize(Quaternion::new(
            q.w as f64, q.x as f64, q.y as f64, q.z as f64,
        )),
    )
}

/// An f64 isometry as a rapier pose.
pub fn pose(isometry: &Isometry3<f64>) -> Pose {
    let q = isometry.rotation;
    Pose::from_parts(
        rapier_vector(&isometry.translation.vector),
        Rotation::from_xyzw(q.i as Real, q.j as Real, q.k as Real, q.w as Real),
    )
}

/// A rapier vector as f64.
pub fn vector(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// A rapier point (a vector) as an f64 point.
pub fn point(v: Vector) -> Point3<f64> {
    Point3::from(vector(v))
}

/// An f64 vector as a rapier vector.
pub fn rapier_vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as Real, v.y as Real, v.z as Real)
}
