//! The immutable kinematic model of a serial arm.

use std::path::Path;
use std::sync::OnceLock;

use crate::capsule::Capsule;
use crate::error::{Result, RobotError};
use crate::joint::Joint;
use crate::rigid::Rigid;
use crate::urdf_chain::{self, ChainStep};

/// The project's own JACO2 j2s7s300 description (see `docs/ROBOT.md`).
pub const JACO2_URDF: &str = include_str!("../robots/jaco2.urdf");
/// The JACO2's base link.
pub const JACO2_BASE: &str = "root";
/// The JACO2's tip link.
pub const JACO2_TIP: &str = "j2s7s300_end_effector";

/// A serial chain from a base link to a tip link, loaded from URDF.
///
/// Immutable and `Send + Sync`: share it with `Arc`. The world frame is the base link's frame.
/// Movable joint i moves link i (`links()[i]`, the joint's child, with fixed children folded
/// in); index `dof()` is the tip. Positions are in metres, angles in radians.
///
/// # Examples
/// ```
/// use amend_robot::Robot;
/// let robot = Robot::jaco2();
/// assert_eq!(robot.dof(), 7);
/// let tip = robot.tip_pose(&[0.0, std::f64::consts::PI, 0.0, std::f64::consts::PI, 0.0,
///                             std::f64::consts::PI, 0.0]).unwrap();
/// assert!((tip.translation.z - 1.2603).abs() < 1e-9); // straight up
/// ```
#[derive(Debug, Clone)]
pub struct Robot {
    name: String,
    base: String,
    tip: String,
    joints: Vec<Joint>,
    pub(crate) steps: Vec<ChainStep>,
    links: Vec<String>,
    pub(crate) tip_offset: Rigid,
    capsules: Vec<Capsule>,
    reach: f64,
}

impl Robot {
    /// Loads the chain from `base` to `tip` from URDF text.
    ///
    /// # Examples
    /// ```
    /// let urdf = r#"<robot name="one">
    ///   <link name="base"/><link name="arm"/>
    ///   <joint name="j" type="continuous"><parent link="base"/><child link="arm"/>
    ///     <axis xyz="0 0 1"/></joint>
    /// </robot>"#;
    /// let robot = amend_robot::Robot::from_urdf_str(urdf, "base", "arm").unwrap();
    /// assert_eq!(robot.joint_names(), vec!["j"]);
    /// ```
    pub fn from_urdf_str(xml: &str, base: &str, tip: &str) -> Result<Self> {
        Self::parse(xml, "URDF text", base, tip)
    }

    /// Loads the chain from `base` to `tip` from a URDF file. Mesh references are not read.
    pub fn from_urdf_file(path: impl AsRef<Path>, base: &str, tip: &str) -> Result<Self> {
        let path = path.as_ref();
        let xml = std::fs::read_to_string(path).map_err(|e| RobotError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::parse(&xml, &path.display().to_string(), base, tip)
    }

    /// The root link of a URDF document (the one link that is no joint's child), for callers
    /// that want "from the root" as the default base.
    pub fn urdf_root_link(xml: &str) -> Result<String> {
        let urdf = read(xml, "URDF text")?;
        let children: std::collections::HashSet<&str> =
            urdf.joints.iter().map(|j| j.child.link.as_str()).collect();
        let roots: Vec<&str> = urdf
            .links
            .iter()
            .map(|l| l.name.as_str())
            .filter(|l| !children.contains(l))
            .collect();
        match roots.as_slice() {
            [root] => Ok(root.to_string()),
            _ => Err(RobotError::MalformedUrdf {
                source_name: "URDF text".into(),
                message: format!(
                    "expected exactly one root link (a link that is no joint's child), found {}: {}",
                    roots.len(),
                    roots.join(", ")
                ),
            }),
        }
    }

    /// The built-in JACO2 j2s7s300 (from `root` to `j2s7s300_end_effector`), with collision
    /// capsules. Parsed once per process.
    pub fn jaco2() -> Self {
        static JACO2: OnceLock<Robot> = OnceLock::new();
        JACO2
            .get_or_init(|| {
                Robot::from_urdf_str(JACO2_URDF, JACO2_BASE, JACO2_TIP)
                    .expect("the built-in JACO2 description loads (tested)")
            })
            .clone()
    }

    fn parse(xml: &str, source_name: &str, base: &str, tip: &str) -> Result<Self> {
        let urdf = read(xml, source_name)?;
        let chain = urdf_chain::build(&urdf, base, tip)?;
        // Reach: no point of the tip is farther from joint 0 than the sum of the offsets after
        // it (plus prismatic travel).
        let mut reach = chain.tip_offset.translation.norm();
        for step in chain.steps.iter().skip(1) {
            reach += step.origin.translation.norm();
        }
        for joint in &chain.joints {
            if !joint.kind.is_rotational() {
                reach += joint
                    .limits
                    .map_or(f64::INFINITY, |l| l.lower.abs().max(l.upper.abs()));
            }
        }
        Ok(Robot {
            name: chain.name,
            base: base.to_string(),
            tip: tip.to_string(),
            joints: chain.joints,
            steps: chain.steps,
            links: chain.links,
            tip_offset: chain.tip_offset,
            capsules: chain.capsules,
            reach,
        })
    }

    /// The URDF robot name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The base link (its frame is the world frame).
    pub fn base_link(&self) -> &str {
        &self.base
    }

    /// The tip link.
    pub fn tip_link(&self) -> &str {
        &self.tip
    }

    /// Degrees of freedom: the number of movable joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The movable joints, base to tip.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The joint names, base to tip.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// The frames FK computes: link i (`0..dof`) is the child of joint i, and the last entry
    /// (index `dof`) is the tip. If the tip is the last joint's child it appears twice.
    pub fn links(&self) -> &[String] {
        &self.links
    }

    /// The index of a link in [`Robot::links`] (the tip's index for the tip).
    pub fn link_index(&self, name: &str) -> Result<usize> {
        if name == self.tip {
            return Ok(self.dof());
        }
        self.links
            .iter()
            .position(|l| l == name)
            .ok_or_else(|| RobotError::UnknownLink {
                name: name.to_string(),
                available: self.links.join(", "),
            })
    }

    /// The collision capsules, in their links' frames.
    pub fn capsules(&self) -> &[Capsule] {
        &self.capsules
    }

    /// An upper bound on the distance from joint 0's origin to the tip, in metres.
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Checks that `q` has one finite value per joint, within the joint's limits.
    pub fn check_configuration(&self, q: &[f64]) -> Result<()> {
        self.check_length(q)?;
        for (index, (joint, &value)) in self.joints.iter().zip(q).enumerate() {
            if !value.is_finite() {
                return Err(RobotError::NonFiniteJoint {
                    index,
                    joint: joint.name.clone(),
                    value,
                });
            }
            if let Some(limits) = joint.limits
                && !limits.contains(value)
            {
                return Err(RobotError::OutOfLimits {
                    index,
                    joint: joint.name.clone(),
                    value,
                    lower: limits.lower,
                    upper: limits.upper,
                    unit: joint.kind.unit(),
                });
            }
        }
        Ok(())
    }

    /// Fails unless `q` has `dof()` values.
    pub(crate) fn check_length(&self, q: &[f64]) -> Result<()> {
        if q.len() == self.dof() {
            Ok(())
        } else {
            Err(RobotError::ConfigurationLength {
                len: q.len(),
                expected: self.dof(),
                joints: self.joint_names().join(", "),
            })
        }
    }

    /// `q` with every limited joint moved into its limits.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (joint, value) in self.joints.iter().zip(q) {
            if let Some(limits) = joint.limits {
                *value = limits.clamp(*value);
            }
        }
    }

    /// The middle of every joint's range (0 for joints without limits): a neutral seed.
    pub fn middle_configuration(&self) -> Vec<f64> {
        self.joints
            .iter()
            .map(|j| j.limits.map_or(0.0, |l| l.middle()))
            .collect()
    }
}

fn read(xml: &str, source_name: &str) -> Result<urdf_rs::Robot> {
    urdf_rs::read_from_string(xml).map_err(|e| RobotError::MalformedUrdf {
        source_name: source_name.to_string(),
        message: e.to_string(),
    })
}
