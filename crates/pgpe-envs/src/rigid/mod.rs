//! # A small rigid-scene layer on rapier3d
//!
//! What the biped ([`biped`]) and the grasping arm ([`arm`]) share: rigid bodies made of
//! boxes and capsules, hinge joints with limits and saturated PD-to-target motors,
//! joint angle / velocity / torque sensors, contact force sensors, body orientation and
//! point velocities, and thrown projectiles as external pushes. One [`Scene::step`] is
//! one fixed physics step of rapier3d 0.36 (`enhanced-determinism`, one thread), so a
//! scene built the same way and driven by the same targets gives bitwise-equal
//! trajectories.
//!
//! ## Conventions
//!
//! * y is up, gravity (0, −9.81, 0) (the ODE world of the authors, reference spec
//!   §3.4.1). Every body starts with the identity rotation; shapes lie along the world
//!   axes ([`Shape`]).
//! * Robots are reduced-coordinate multibodies (rapier's `MultibodyJointSet`): a
//!   joint limit is exact rather than a soft constraint, and robot links never collide
//!   with each other (rapier's default for a multibody; the authors' "passpairs"
//!   disabled self-collision of the biped and of neighbouring arm links too).
//! * A hinge is given as in an XODE file: world anchor, world axis, stops. Its angle q is
//!   0 in the built pose and follows ODE's sign convention (positive torque increases
//!   q, and a positive q is the child turning about −axis relative to its parent — the
//!   reading under which the authors' stops bend knees backwards and lift the arm
//!   towards the table).
//! * Actuation is the authors' saturated servo τ = τ_max·sat(G·(q* − q − D·q̇)) with
//!   G = [`SERVO_GAIN`] = 16 and a rate coefficient D per joint ([`Servo`]; reference
//!   spec §3.4.2–3: `tanh`), here with rapier's implicit motor (stiffness G·τ_max,
//!   damping G·τ_max·D, force cap τ_max): a clamp instead of tanh,
//!   and stable at the stiff gains where an explicit torque would chatter.
//!   [`Scene::joint_torque`] reports τ/τ_max of the servo at the current state.
//! * Bodies never sleep (`can_sleep(false)`): a sleeping body ignores its motors.
//!
//! ## References
//!
//! 1. rapier3d 0.36, <https://rapier.rs> (multibody joints, joint motors, contact pairs).
//! 2. F. Sehnke et al. (2010). Parameter-exploring policy gradients. *Neural Networks*
//!    23(4), Sections 3.3 and 3.5 (ODE robots); reference spec §3.4.

pub mod arm;
pub mod biped;

use rapier3d::prelude::*;

/// Proportional and derivative gain of the servo, per unit of τ_max (the authors' 16).
pub const SERVO_GAIN: f64 = 16.0;

/// A collision shape in its body's frame, axis-aligned in the start pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// A box with these half extents (x, y, z).
    Cuboid([f64; 3]),
    /// A capsule along y: half length of the cylindrical part, radius.
    CapsuleY(f64, f64),
    /// A capsule along x: half length of the cylindrical part, radius.
    CapsuleX(f64, f64),
    /// A cylinder along y: half height, radius.
    CylinderY(f64, f64),
    /// A ball of this radius.
    Ball(f64),
}

/// One part of a body: a shape at an offset from the body's origin.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Part {
    /// The shape.
    pub shape: Shape,
    /// Its centre relative to the body's origin (world axes, start pose).
    pub offset: [f64; 3],
    /// Its mass (spread uniformly over the shape).
    pub mass: f64,
}

/// A rigid body of a scene: handle and parts (for drawing).
#[derive(Clone, Debug)]
pub struct Body {
    handle: RigidBodyHandle,
    colliders: Vec<ColliderHandle>,
    parts: Vec<Part>,
}

/// What kind of body to add.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Never moves (table, floor, a bolted torso).
    Fixed,
    /// Moved by forces, contacts and joints.
    Dynamic,
}

/// A hinge's saturated PD servo τ = τ_max·sat(G·(q* − q − D·q̇)), G = [`SERVO_GAIN`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Servo {
    /// Strength τ_max (the torque cap).
    pub tau_max: f64,
    /// Rate coefficient D in seconds: the servo's time constant (the biped's 1; the
    /// grasping arm's 0.9·τ_max/100, reference spec §3.4.3).
    pub rate: f64,
}

/// A hinge: a revolute multibody joint with stops and a servo.
#[derive(Clone, Debug)]
struct Hinge {
    parent: usize,
    child: usize,
    handle: MultibodyJointHandle,
    /// The joint data, for the angle (`RevoluteJoint::angle`).
    joint: RevoluteJoint,
    /// The joint's rapier axis (−the given axis) in the parent's frame.
    axis: Vector,
    servo: Servo,
    target: f64,
}

/// A physics scene: rapier's world, the bodies and the hinges, in insertion order.
pub struct Scene {
    world: PhysicsWorld,
    bodies: Vec<Body>,
    hinges: Vec<Hinge>,
}

/// The sole contact material: Coulomb friction coefficient `friction`, no bounce.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Coulomb friction coefficient.
    pub friction: f64,
}

impl Servo {
    /// rapier's motor stiffness G·τ_max and damping G·τ_max·D.
    fn gains(&self) -> (f32, f32) {
        let k = SERVO_GAIN * self.tau_max;
        (k as f32, (k * self.rate) as f32)
    }
}

fn vec3(v: [f64; 3]) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}

fn arr(v: Vector) -> [f64; 3] {
    [f64::from(v.x), f64::from(v.y), f64::from(v.z)]
}

impl Scene {
    /// An empty scene with gravity (0, −9.81, 0) and physics step `dt` seconds.
    pub fn new(dt: f64) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, -9.81, 0.0);
        world.integration_parameters.dt = dt as f32;
        Scene {
            world,
            bodies: Vec::new(),
            hinges: Vec::new(),
        }
    }

    /// Adds a body with its origin at `position` made of `parts`; returns its index.
    pub fn add_body(
        &mut self,
        motion: Motion,
        position: [f64; 3],
        parts: &[Part],
        material: Material,
    ) -> usize {
        let builder = match motion {
            Motion::Fixed => RigidBodyBuilder::fixed(),
            Motion::Dynamic => RigidBodyBuilder::dynamic(),
        };
        let handle = self
            .world
            .bodies
            .insert(builder.translation(vec3(position)).can_sleep(false));
        let colliders = parts
            .iter()
            .map(|p| {
                let c = match p.shape {
                    Shape::Cuboid(h) => {
                        ColliderBuilder::cuboid(h[0] as f32, h[1] as f32, h[2] as f32)
                    }
                    Shape::CapsuleY(h, r) => ColliderBuilder::capsule_y(h as f32, r as f32),
                    Shape::CapsuleX(h, r) => ColliderBuilder::capsule_x(h as f32, r as f32),
                    Shape::CylinderY(h, r) => ColliderBuilder::cylinder(h as f32, r as f32),
                    Shape::Ball(r) => ColliderBuilder::ball(r as f32),
                }
                .translation(vec3(p.offset))
                .mass(p.mass as f32)
                .friction(material.friction as f32)
                .restitution(0.0);
                self.world
                    .colliders
                    .insert_with_parent(c, handle, &mut self.world.bodies)
            })
            .collect();
        self.bodies.push(Body {
            handle,
            colliders,
            parts: parts.to_vec(),
        });
        self.bodies.len() - 1
    }

    /// Joins `child` to `parent` by a hinge at the world point `anchor` about the world
    /// `axis` with stops `limits` (rad, ODE's sign convention, see the module docs) and
    /// `servo`, target 0; returns the hinge index.
    ///
    /// # Panics
    ///
    /// If the joint would close a kinematic loop (rapier refuses it).
    pub fn add_hinge(
        &mut self,
        parent: usize,
        child: usize,
        anchor: [f64; 3],
        axis: [f64; 3],
        limits: [f64; 2],
        servo: Servo,
    ) -> usize {
        let p0 = self.world.bodies[self.bodies[parent].handle].translation();
        let c0 = self.world.bodies[self.bodies[child].handle].translation();
        let a = vec3(anchor);
        // ODE's convention: q > 0 is the child turning about −axis.
        let axis = -vec3(axis).normalize();
        let (k, d) = servo.gains();
        let joint = RevoluteJointBuilder::new(axis)
            .local_anchor1(a - p0)
            .local_anchor2(a - c0)
            .limits([limits[0] as f32, limits[1] as f32])
            .motor_model(MotorModel::ForceBased)
            .motor_position(0.0, k, d)
            .motor_max_force(servo.tau_max as f32)
            .build();
        let handle = self
            .world
            .multibody_joints
            .insert(
                self.bodies[parent].handle,
                self.bodies[child].handle,
                joint,
                true,
            )
            .expect("a hinge must not close a kinematic loop");
        if let Some((mb, _)) = self.world.multibody_joints.get_mut(handle) {
            mb.set_self_contacts_enabled(false);
        }
        self.hinges.push(Hinge {
            parent,
            child,
            handle,
            joint,
            axis,
            servo,
            target: 0.0,
        });
        self.hinges.len() - 1
    }

    /// Sets the servo target angle q* of every hinge (`targets[j]` for hinge j).
    pub fn set_targets(&mut self, targets: &[f64]) {
        for (h, &q) in self.hinges.iter_mut().zip(targets) {
            h.target = q;
            let (k, d) = h.servo.gains();
            if let Some((mb, link)) = self.world.multibody_joints.get_mut(h.handle) {
                let joint = &mut mb
                    .link_mut(link)
                    .expect("the link of a live joint exists")
                    .joint
                    .data;
                joint.set_motor_position(JointAxis::AngX, q as f32, k, d);
            }
        }
    }

    /// Advances the scene by one physics step.
    pub fn step(&mut self) {
        self.world.step();
    }

    /// The physics step in seconds.
    pub fn dt(&self) -> f64 {
        f64::from(self.world.integration_parameters.dt)
    }

    /// Number of hinges.
    pub fn num_hinges(&self) -> usize {
        self.hinges.len()
    }

    fn rb(&self, body: usize) -> &RigidBody {
        &self.world.bodies[self.bodies[body].handle]
    }

    /// Angle q of hinge `j` (rad, 0 in the built pose, ODE's sign).
    pub fn joint_angle(&self, j: usize) -> f64 {
        let h = &self.hinges[j];
        let (r1, r2) = (self.rb(h.parent).rotation(), self.rb(h.child).rotation());
        f64::from(h.joint.angle(r1, r2))
    }

    /// Rate q̇ of hinge `j` (rad/s).
    pub fn joint_velocity(&self, j: usize) -> f64 {
        let h = &self.hinges[j];
        let (p, c) = (self.rb(h.parent), self.rb(h.child));
        let axis = *p.rotation() * h.axis;
        f64::from((c.angvel() - p.angvel()).dot(axis))
    }

    /// The servo's torque at the current state over its strength:
    /// clamp(G·(q* − q − D·q̇), −1, 1) ∈ [−1, 1].
    pub fn joint_torque(&self, j: usize) -> f64 {
        let h = &self.hinges[j];
        let error = h.target - self.joint_angle(j) - h.servo.rate * self.joint_velocity(j);
        (SERVO_GAIN * error).clamp(-1.0, 1.0)
    }

    /// The summed normal force (contact impulses of the last step over dt) on the
    /// colliders of `body` from every other collider.
    pub fn contact_force(&self, body: usize) -> f64 {
        self.contact_force_with(body, None)
    }

    /// The summed normal force on `body` from `other` only (`None`: from anything).
    pub fn contact_force_with(&self, body: usize, other: Option<usize>) -> f64 {
        let dt = self.dt();
        let mut total = 0.0;
        for &c in &self.bodies[body].colliders {
            for pair in self.world.narrow_phase.contact_pairs_with(c) {
                let o = if pair.collider1 == c {
                    pair.collider2
                } else {
                    pair.collider1
                };
                if other.is_none_or(|b| self.bodies[b].colliders.contains(&o)) {
                    total += f64::from(pair.total_impulse_magnitude()) / dt;
                }
            }
        }
        total
    }

    /// World position of `body`'s origin.
    pub fn position(&self, body: usize) -> [f64; 3] {
        arr(self.rb(body).translation())
    }

    /// World position of a point given in `body`'s start-pose frame (relative to its
    /// origin).
    pub fn point(&self, body: usize, local: [f64; 3]) -> [f64; 3] {
        arr(self.rb(body).position().transform_point(vec3(local)))
    }

    /// World velocity of a point given in `body`'s start-pose frame.
    pub fn point_velocity(&self, body: usize, local: [f64; 3]) -> [f64; 3] {
        let rb = self.rb(body);
        arr(rb.velocity_at_point(rb.position().transform_point(vec3(local))))
    }

    /// The rotation of `body` from its start pose as the unit quaternion (x, y, z, w).
    pub fn rotation(&self, body: usize) -> [f64; 4] {
        let q = self.rb(body).rotation();
        [q.x, q.y, q.z, q.w].map(f64::from)
    }

    /// Orientation of `body` as three angles in radians, each 0 in the start pose:
    /// atan2(−u_z, u_y) and atan2(u_x, u_y), the tilt of its up axis u towards −z and
    /// towards +x, and atan2(f_x, f_z), the heading of its forward (+z) axis f.
    pub fn orientation(&self, body: usize) -> [f64; 3] {
        let r = *self.rb(body).rotation();
        let u = arr(r * Vector::Y);
        let f = arr(r * Vector::Z);
        [(-u[2]).atan2(u[1]), u[0].atan2(u[1]), f[0].atan2(f[2])]
    }

    /// Puts `body` at `position` (rotation reset) with linear velocity `velocity` and no
    /// spin: how a projectile is thrown.
    pub fn throw(&mut self, body: usize, position: [f64; 3], velocity: [f64; 3]) {
        let rb = &mut self.world.bodies[self.bodies[body].handle];
        rb.set_position(Pose::from_translation(vec3(position)), true);
        rb.set_linvel(vec3(velocity), true);
        rb.set_angvel(Vector::ZERO, true);
    }

    /// The parts of `body` with their world centres and the body's rotation, for
    /// drawing: (part, centre, quaternion (x, y, z, w)).
    pub fn parts(&self, body: usize) -> Vec<(Part, [f64; 3], [f64; 4])> {
        let rot = self.rotation(body);
        self.bodies[body]
            .parts
            .iter()
            .map(|p| (*p, self.point(body, p.offset), rot))
            .collect()
    }

    /// Number of bodies.
    pub fn num_bodies(&self) -> usize {
        self.bodies.len()
    }
}
