//! Signed distances between the arm's capsules and the scene's solid boxes, with gradients.
//!
//! Each capsule is a segment swept by a ball, so its signed distance to a box is the
//! segment's signed distance minus the radius (this holds in penetration too). parry3d-f64
//! computes the segment-box query exactly (both are polytopes, so GJK and EPA terminate on a
//! vertex, edge or face) with `query::contact`, whose `dist` is negative on overlap. The
//! gradient of the distance is n^T J(w), where w is the witness point on the capsule, n the
//! unit normal pointing from the box to the capsule, and J the Jacobian of the point w moving
//! with the capsule's link.

use nalgebra::Vector3;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::{Cuboid, Segment};

use crate::error::{Result, RobotError};
use crate::kinematics::Frames;
use crate::robot::Robot;
use crate::scene::{Obstacle, Scene};

/// One capsule-obstacle pair within the margin of interest.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// Index into [`Robot::capsules`].
    pub capsule: usize,
    /// The moving link that carries the capsule.
    pub link: usize,
    /// Index into [`CollisionModel::obstacles`].
    pub obstacle: usize,
    /// Signed distance, metres: positive apart, negative in penetration.
    pub distance: f64,
    /// The witness point on the capsule's surface, world frame.
    pub point_on_link: Vector3<f64>,
    /// The witness point on the obstacle's surface, world frame.
    pub point_on_obstacle: Vector3<f64>,
    /// Unit normal from the obstacle toward the capsule: moving the capsule along it increases
    /// the distance.
    pub normal: Vector3<f64>,
}

/// Reusable output of [`CollisionModel::distances`]: the contacts and their gradients.
#[derive(Debug, Clone)]
pub struct Contacts {
    frames: Frames,
    jacobian: Vec<f64>,
    contacts: Vec<Contact>,
    gradients: Vec<f64>,
    dof: usize,
}

impl Contacts {
    /// An empty buffer for `robot`.
    pub fn new(robot: &Robot) -> Self {
        Contacts {
            frames: robot.frames(),
            jacobian: vec![0.0; 6 * robot.dof()],
            contacts: Vec::new(),
            gradients: Vec::new(),
            dof: robot.dof(),
        }
    }

    /// The contacts found by the last query.
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    /// The gradient of contact `i`'s distance with respect to q (dof values).
    pub fn gradient(&self, i: usize) -> &[f64] {
        &self.gradients[i * self.dof..(i + 1) * self.dof]
    }

    /// Contacts with their gradients.
    pub fn iter(&self) -> impl Iterator<Item = (&Contact, &[f64])> {
        self.contacts
            .iter()
            .zip(self.gradients.chunks_exact(self.dof.max(1)))
    }

    /// The smallest distance found, if any contact is within the margin.
    pub fn min_distance(&self) -> Option<f64> {
        self.contacts
            .iter()
            .map(|c| c.distance)
            .min_by(f64::total_cmp)
    }

    /// The frames of the configuration last queried.
    pub fn frames(&self) -> &Frames {
        &self.frames
    }
}

/// The scene's solid boxes, ready for distance queries.
#[derive(Debug, Clone)]
pub struct CollisionModel {
    obstacles: Vec<Obstacle>,
    shapes: Vec<(Cuboid, Pose)>,
}

fn glam(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn nalgebra(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// The distance between the axis-aligned box around segment a-b grown by `radius` and the
/// obstacle box (0 if they overlap).
fn aabb_gap(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    radius: f64,
    obstacle: &crate::geometry::AxisBox,
) -> f64 {
    let mut squared = 0.0;
    for k in 0..3 {
        let lo = a[k].min(b[k]) - radius;
        let hi = a[k].max(b[k]) + radius;
        let (olo, ohi) = (
            obstacle.centre[k] - obstacle.half_extents[k],
            obstacle.centre[k] + obstacle.half_extents[k],
        );
        let gap = (olo - hi).max(lo - ohi).max(0.0);
        squared += gap * gap;
    }
    squared.sqrt()
}

impl CollisionModel {
    /// A model of these obstacles.
    pub fn new(obstacles: Vec<Obstacle>) -> Self {
        let shapes = obstacles
            .iter()
            .map(|o| {
                (
                    Cuboid::new(glam(&o.shape.half_extents)),
                    Pose::from_translation(glam(&o.shape.centre)),
                )
            })
            .collect();
        CollisionModel { obstacles, shapes }
    }

    /// The obstacles, in the order contacts refer to them.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Every capsule-obstacle pair whose signed distance at `q` is below `margin` (metres),
    /// with its gradient, into `out` (cleared first).
    ///
    /// The planner calls this at every waypoint and between them; after the first calls it
    /// does not allocate.
    pub fn distances(
        &self,
        robot: &Robot,
        q: &[f64],
        margin: f64,
        out: &mut Contacts,
    ) -> Result<()> {
        if !margin.is_finite() {
            return Err(RobotError::InvalidSetting {
                what: "collision margin".into(),
                value: margin,
                expected: "a finite number of metres",
            });
        }
        if out.dof != robot.dof() {
            return Err(RobotError::BufferSize {
                what: "the Contacts buffer (joints)",
                len: out.dof,
                expected: robot.dof(),
            });
        }
        robot.forward_kinematics(q, &mut out.frames)?;
        out.contacts.clear();
        out.gradients.clear();
        for (c, capsule) in robot.capsules().iter().enumerate() {
            let a = out.frames.to_world(capsule.link, &capsule.a);
            let b = out.frames.to_world(capsule.link, &capsule.b);
            let segment = Segment::new(glam(&a), glam(&b));
            for (o, (cuboid, pose)) in self.shapes.iter().enumerate() {
                // Broad phase: the capsule lies in the box around its segment grown by its
                // radius, so that box's distance to the obstacle is a lower bound of the
                // capsule's. Most pairs are far apart and end here, without the exact query.
                let gap = aabb_gap(&a, &b, capsule.radius, &self.obstacles[o].shape);
                if gap > 0.0 && gap >= margin {
                    continue;
                }
                let prediction = margin + capsule.radius;
                let found = query::contact(&Pose::IDENTITY, &segment, pose, cuboid, prediction);
                let Ok(Some(hit)) = found else { continue };
                let distance = hit.dist - capsule.radius;
                if distance >= margin {
                    continue;
                }
                let normal = -nalgebra(hit.normal1);
                let on_segment = nalgebra(hit.point1);
                let point_on_link = on_segment - normal * capsule.radius;
                robot.jacobian_unchecked(&out.frames, capsule.link, &on_segment, &mut out.jacobian);
                // d(distance)/dq_j = n . (linear velocity of the witness point per unit q_j).
                out.gradients.extend(
                    out.jacobian
                        .chunks_exact(6)
                        .map(|col| normal.x * col[0] + normal.y * col[1] + normal.z * col[2]),
                );
                out.contacts.push(Contact {
                    capsule: c,
                    link: capsule.link,
                    obstacle: o,
                    distance,
                    point_on_link,
                    point_on_obstacle: nalgebra(hit.point2),
                    normal,
                });
            }
        }
        Ok(())
    }
}

impl Scene {
    /// The collision model of this scene's solid boxes (table, solid laptop, solid objects).
    pub fn collision_model(&self) -> CollisionModel {
        CollisionModel::new(self.obstacles())
    }
}
