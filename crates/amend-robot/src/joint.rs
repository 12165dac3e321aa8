//! The movable joints of a chain: kind, axis and limits.

use nalgebra::Vector3;

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum JointKind {
    /// Turns about its axis, between position limits.
    Revolute,
    /// Turns about its axis without position limits.
    Continuous,
    /// Slides along its axis, between position limits.
    Prismatic,
}

impl JointKind {
    /// The URDF type name.
    pub fn urdf_name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }

    /// Whether the joint turns (revolute or continuous) rather than slides.
    pub fn is_rotational(self) -> bool {
        !matches!(self, JointKind::Prismatic)
    }

    /// The unit of its position, for messages.
    pub(crate) fn unit(self) -> &'static str {
        if self.is_rotational() { " rad" } else { " m" }
    }
}

/// Position limits, `lower < upper` (radians or metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// The smallest allowed position.
    pub lower: f64,
    /// The largest allowed position.
    pub upper: f64,
}

impl Limits {
    /// Whether `value` lies within the limits (inclusive).
    pub fn contains(&self, value: f64) -> bool {
        (self.lower..=self.upper).contains(&value)
    }

    /// `value` moved to the nearest point of the range.
    pub fn clamp(&self, value: f64) -> f64 {
        value.clamp(self.lower, self.upper)
    }

    /// The middle of the range.
    pub fn middle(&self) -> f64 {
        0.5 * (self.lower + self.upper)
    }
}

/// One movable joint of the chain, in order from base to tip.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Joint {
    /// The URDF joint name.
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// The unit axis in the joint's own frame (the frame of the link it moves).
    pub axis: Vector3<f64>,
    /// Position limits; `None` for continuous joints (and URDF 1.2 joints given infinite limits).
    pub limits: Option<Limits>,
    /// The velocity limit from `<limit velocity=..>` (rad/s or m/s), if positive.
    pub velocity_limit: Option<f64>,
    /// The URDF link this joint moves (its child).
    pub child_link: String,
}
