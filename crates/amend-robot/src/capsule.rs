//! Collision capsules: a segment and a radius, fixed in a moving link's frame.

use nalgebra::Vector3;

use crate::error::{Result, RobotError};
use crate::rigid::{Rigid, pose_of};

/// The set of points within `radius` of the segment from `a` to `b`, both given in the frame
/// of moving link `link` (an index into [`crate::Robot::links`]).
///
/// Read from a link's URDF `<collision>` elements: a `<capsule radius length>` is a segment of
/// `length` along the element's z axis, centred on its origin; a `<cylinder>` becomes the
/// capsule of the same radius and length (which contains it); a `<sphere>` a capsule of zero
/// length. Boxes and meshes give no capsule.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Capsule {
    /// The moving link that carries it.
    pub link: usize,
    /// The URDF link it was declared on (a fixed child of `link`, or `link` itself).
    pub source_link: String,
    /// One end of the segment, in the link's frame.
    pub a: Vector3<f64>,
    /// The other end, in the link's frame.
    pub b: Vector3<f64>,
    /// Radius, in metres.
    pub radius: f64,
}

impl Capsule {
    pub(crate) fn from_urdf(
        collision: &urdf_rs::Collision,
        source_link: &str,
        link: usize,
        offset: &Rigid,
    ) -> Result<Option<Capsule>> {
        let (radius, length) = match collision.geometry {
            urdf_rs::Geometry::Capsule { radius, length }
            | urdf_rs::Geometry::Cylinder { radius, length } => (radius, length),
            urdf_rs::Geometry::Sphere { radius } => (radius, 0.0),
            _ => return Ok(None),
        };
        if !(radius > 0.0 && radius.is_finite() && length >= 0.0 && length.is_finite()) {
            return Err(RobotError::NonFiniteGeometry {
                what: "collision radius and length (expected radius > 0, length >= 0)",
                name: source_link.to_string(),
                value: vec![radius, length],
            });
        }
        let origin = pose_of(&collision.origin, source_link)?;
        let frame = offset.then(&origin);
        let half = Vector3::new(0.0, 0.0, 0.5 * length);
        Ok(Some(Capsule {
            link,
            source_link: source_link.to_string(),
            a: frame.apply(&-half),
            b: frame.apply(&half),
            radius,
        }))
    }

    /// The segment's length, in metres.
    pub fn length(&self) -> f64 {
        (self.b - self.a).norm()
    }
}
