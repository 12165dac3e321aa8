//! Rigid transforms, and the pose of a URDF `<origin>` as one. Below both the chain that folds
//! fixed joints into origins and the collision capsules placed by their own origins.

use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::error::{Result, RobotError};

/// A rigid transform as a rotation matrix and a translation.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rigid {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn then(&self, next: &Rigid) -> Rigid {
        Rigid {
            rotation: self.rotation * next.rotation,
            translation: self.translation + self.rotation * next.translation,
        }
    }

    pub fn apply(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * point + self.translation
    }
}

/// `v` as a vector, refused (naming `what` of `name`) unless every entry is finite.
pub(crate) fn finite3(what: &'static str, name: &str, v: [f64; 3]) -> Result<Vector3<f64>> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(Vector3::from(v))
    } else {
        Err(RobotError::NonFiniteGeometry {
            what,
            name: name.to_string(),
            value: v.to_vec(),
        })
    }
}

/// A URDF `<origin>` as a rigid transform (its rpy is fixed-axis roll, pitch, yaw).
pub(crate) fn pose_of(origin: &urdf_rs::Pose, name: &str) -> Result<Rigid> {
    let xyz = finite3("origin xyz", name, origin.xyz.0)?;
    let rpy = finite3("origin rpy", name, origin.rpy.0)?;
    // URDF rpy is fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
    let rotation = Rotation3::from_euler_angles(rpy.x, rpy.y, rpy.z).into_inner();
    Ok(Rigid {
        rotation,
        translation: xyz,
    })
}
