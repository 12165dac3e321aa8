//! From a URDF document to the serial chain between a base and a tip link.
//!
//! Fixed joints are folded into the next movable joint's origin (or, after the last movable
//! joint, into the tip's offset); collision capsules, cylinders and spheres of the links on the
//! chain are expressed in the frame of the moving link that carries them. Everything else in
//! the URDF (visuals, meshes, inertia, branches off the chain such as fingers) is ignored.

use std::collections::{HashMap, HashSet};

use nalgebra::{Matrix3, Vector3};

use crate::capsule::Capsule;
use crate::error::{Result, RobotError};
use crate::joint::{Joint, JointKind, Limits};
use crate::rigid::{Rigid, finite3, pose_of};

/// One movable joint's fixed part, precomputed for fast forward kinematics.
///
/// For a rotational joint with unit axis a and origin rotation R_o, Rodrigues' formula gives
/// R_o Rot(a, theta) = `p0` + cos(theta) `p1` + sin(theta) `p2` with p0 = R_o a a^T,
/// p1 = R_o (I - a a^T), p2 = R_o [a]x.
#[derive(Debug, Clone)]
pub(crate) struct ChainStep {
    pub origin: Rigid,
    pub p0: Matrix3<f64>,
    pub p1: Matrix3<f64>,
    pub p2: Matrix3<f64>,
    /// R_o a: the joint axis in the parent link's frame.
    pub axis_in_parent: Vector3<f64>,
    pub rotational: bool,
    /// For a rotational joint about +z whose origin rotation is a signed permutation (URDF
    /// rpy angles that are multiples of pi/2, the common case): column j of R_o is
    /// `sign * e_index`. Forward kinematics then needs no 3 x 3 product.
    pub z_permutation: Option<[(usize, f64); 3]>,
}

/// R's columns as signed unit vectors, if every entry is within 1e-12 of 0 or +-1.
fn signed_permutation(r: &Matrix3<f64>) -> Option<[(usize, f64); 3]> {
    let mut columns = [(0, 0.0); 3];
    for (j, column) in columns.iter_mut().enumerate() {
        let mut found = None;
        for i in 0..3 {
            let v = r[(i, j)];
            if (v.abs() - 1.0).abs() < 1e-12 {
                found = Some((i, v.signum()));
            } else if v.abs() > 1e-12 {
                return None;
            }
        }
        *column = found?;
    }
    Some(columns)
}

impl ChainStep {
    fn new(origin: Rigid, axis: Vector3<f64>, rotational: bool) -> Self {
        let aat = axis * axis.transpose();
        let cross = axis.cross_matrix();
        ChainStep {
            p0: origin.rotation * aat,
            p1: origin.rotation * (Matrix3::identity() - aat),
            p2: origin.rotation * cross,
            axis_in_parent: origin.rotation * axis,
            origin,
            rotational,
            z_permutation: if rotational && axis == Vector3::z() {
                signed_permutation(&origin.rotation)
            } else {
                None
            },
        }
    }
}

/// The chain as built from a URDF, before it becomes a [`crate::Robot`].
pub(crate) struct Chain {
    pub name: String,
    pub joints: Vec<Joint>,
    pub steps: Vec<ChainStep>,
    pub links: Vec<String>,
    pub tip_offset: Rigid,
    pub capsules: Vec<Capsule>,
}

fn limits(joint: &urdf_rs::Joint, kind: JointKind) -> Result<Option<Limits>> {
    if kind == JointKind::Continuous {
        return Ok(None);
    }
    let (lower, upper) = (joint.limit.lower, joint.limit.upper);
    // URDF 1.2: omitted limits are infinite, meaning none.
    if lower == f64::NEG_INFINITY && upper == f64::INFINITY {
        return Ok(None);
    }
    if lower < upper {
        Ok(Some(Limits { lower, upper }))
    } else {
        Err(RobotError::BadLimits {
            joint: joint.name.clone(),
            kind: kind.urdf_name(),
            lower,
            upper,
        })
    }
}

fn list(names: impl Iterator<Item = String>) -> String {
    names.collect::<Vec<_>>().join(", ")
}

/// Builds the chain from `base` down to `tip`.
pub(crate) fn build(urdf: &urdf_rs::Robot, base: &str, tip: &str) -> Result<Chain> {
    let declared: HashSet<&str> = urdf.links.iter().map(|l| l.name.as_str()).collect();
    let all_links = || list(urdf.links.iter().map(|l| l.name.clone()));
    for (role, name) in [("base", base), ("tip", tip)] {
        if !declared.contains(name) {
            return Err(RobotError::MissingLink {
                role,
                name: name.to_string(),
                available: all_links(),
            });
        }
    }
    let mut parent_joint: HashMap<&str, usize> = HashMap::new();
    for (index, joint) in urdf.joints.iter().enumerate() {
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !declared.contains(link.as_str()) {
                return Err(RobotError::UndeclaredLink {
                    joint: joint.name.clone(),
                    role,
                    link: link.clone(),
                });
            }
        }
        if let Some(&other) = parent_joint.get(joint.child.link.as_str()) {
            return Err(RobotError::KinematicLoop {
                link: joint.child.link.clone(),
                joints: format!("'{}' and '{}'", urdf.joints[other].name, joint.name),
            });
        }
        parent_joint.insert(&joint.child.link, index);
    }

    // Walk up from the tip; with one parent per link, revisiting a link means a cycle.
    let mut path = Vec::new();
    let mut seen = HashSet::new();
    let mut link = tip;
    while link != base {
        if !seen.insert(link) {
            return Err(RobotError::KinematicLoop {
                link: link.to_string(),
                joints: list(
                    path.iter()
                        .rev()
                        .map(|&j: &usize| urdf.joints[j].name.clone()),
                ),
            });
        }
        match parent_joint.get(link) {
            Some(&j) => {
                path.push(j);
                link = &urdf.joints[j].parent.link;
            }
            None => {
                return Err(RobotError::TipNotBelowBase {
                    tip: tip.to_string(),
                    base: base.to_string(),
                    root: link.to_string(),
                });
            }
        }
    }
    path.reverse();

    let mut joints = Vec::new();
    let mut steps = Vec::new();
    let mut links = Vec::new();
    // For each link on the chain after the first movable joint: (moving link index, offset).
    let mut carried: Vec<(&str, usize, Rigid)> = Vec::new();
    let mut pending = Rigid::IDENTITY;
    for &j in &path {
        let joint = &urdf.joints[j];
        let origin = pose_of(&joint.origin, &joint.name)?;
        let kind = match joint.joint_type {
            urdf_rs::JointType::Fixed => {
                pending = pending.then(&origin);
                if let Some(moving) = joints.len().checked_sub(1) {
                    carried.push((&joint.child.link, moving, pending));
                }
                continue;
            }
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            ref other => {
                return Err(RobotError::UnsupportedJoint {
                    joint: joint.name.clone(),
                    kind: format!("{other:?}").to_lowercase(),
                });
            }
        };
        let axis = finite3("axis xyz", &joint.name, joint.axis.xyz.0)?;
        let norm = axis.norm();
        if norm < 1e-12 {
            return Err(RobotError::ZeroAxis {
                joint: joint.name.clone(),
                axis: joint.axis.xyz.0,
            });
        }
        let axis = axis / norm;
        let velocity = joint.limit.velocity;
        joints.push(Joint {
            name: joint.name.clone(),
            kind,
            axis,
            limits: limits(joint, kind)?,
            velocity_limit: (velocity > 0.0 && velocity.is_finite()).then_some(velocity),
            child_link: joint.child.link.clone(),
        });
        steps.push(ChainStep::new(
            pending.then(&origin),
            axis,
            kind.is_rotational(),
        ));
        links.push(joint.child.link.clone());
        carried.push((&joint.child.link, joints.len() - 1, Rigid::IDENTITY));
        pending = Rigid::IDENTITY;
    }
    if joints.is_empty() {
        return Err(RobotError::NoMovableJoints {
            base: base.to_string(),
            tip: tip.to_string(),
        });
    }
    links.push(tip.to_string());

    let mut capsules = Vec::new();
    for (name, moving, offset) in carried {
        let link = urdf.links.iter().find(|l| l.name == name);
        for collision in link.into_iter().flat_map(|l| &l.collision) {
            if let Some(capsule) = Capsule::from_urdf(collision, name, moving, &offset)? {
                capsules.push(capsule);
            }
        }
    }

    Ok(Chain {
        name: urdf.name.clone(),
        joints,
        steps,
        links,
        tip_offset: pending,
        capsules,
    })
}
