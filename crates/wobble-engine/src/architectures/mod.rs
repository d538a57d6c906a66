//! The architectures that run one and the same physics, so that their speed can be compared
//! (the dissertation's research question): the object-oriented version, its "master script"
//! variant, the ECS with an entity per point, and a packed data-oriented layout on the same ECS.
//!
//! Every architecture calls the same formula functions of the pipeline's stage modules in the same
//! order for every point, so all of them give the same trajectories to the bit.

mod oop;
mod oop_master;
pub(crate) mod pipeline;
mod soa;

use std::fmt;
use std::str::FromStr;

pub use soa::{BodySprings, Columns, Masses, NextVelocities, PackedBody, Positions, Radii, Velocities};

use oop::ObjectOriented;
use oop_master::MasterScript;
use pipeline::Driven;
use soa::PackedEcs;

use crate::collision::{ColliderContacts, DriveError, Pose, SceneShapeCollider};
use crate::diagnostics::{FrameMetrics, FrameReport, MemoryUse, SceneState, SimulationError};
use crate::ecs::{Simulation, SimulationOptions};
use crate::forces::{Pull, PullError, Push, PushError, Wind, WindError};
use crate::model::SceneModel;

/// A running simulation of a scene, whatever its data layout.
pub trait Architecture {
    /// Runs one frame (topology once, then `substeps` steps).
    fn step_frame(&mut self) -> Result<FrameReport, SimulationError>;
    /// Every point's position and velocity, per body, in index order.
    fn state(&self) -> SceneState;
    /// Momentum, energies and extents, summed in scene order.
    fn metrics(&self) -> FrameMetrics;
    /// Pulls one point towards a target with a spring in every step from now on (a mouse grab);
    /// `None` releases it. A pull naming a point that does not exist, or with non-finite or
    /// negative values, is refused and the previous pull stays.
    fn set_pull(&mut self, pull: Option<Pull>) -> Result<(), PullError>;
    /// Moves the shaped collider `index` (in scene order) from where it is to `target` over the
    /// next frame, moving linearly and turning by slerp, and holds it there: a kinematic pose
    /// set from outside, such as a game object's, before every frame. Replaces the collider's
    /// scripted motion. An index past the end or a pose that is not finite (or whose rotation is
    /// not a unit quaternion) is refused and nothing changes.
    fn drive_shaped_collider(&mut self, index: usize, target: Pose) -> Result<(), DriveError>;
    /// The scene's shaped colliders as they move now (scripted, or driven from outside).
    fn shaped_colliders(&self) -> &[SceneShapeCollider];
    /// Pushes points from outside over the next frame: an impulse at its first step, or a
    /// force through all its steps, on a point, a region of a body or a whole body, shared by
    /// the unpinned points in proportion to their mass (each gains the same velocity, and the
    /// points' momentum changes by the impulse). A push naming a point that does not exist or
    /// with values that are not finite is refused and nothing changes.
    fn push(&mut self, push: Push) -> Result<(), PushError>;
    /// Sets the air the bodies move through from the next step on (`None`: none, and no
    /// aerodynamic force): its drag and lift act on every body's triangles. A wind with values
    /// out of range is refused and nothing changes.
    fn set_wind(&mut self, wind: Option<Wind>) -> Result<(), WindError>;
    /// Turns each collider's contact report on or off from the next frame on (off by default:
    /// it costs a little on every contact); see [`Self::collider_contacts`].
    fn set_contact_reports(&mut self, on: bool);
    /// With contact reports on, each collider's contacts over the last frame: how many points
    /// touched it in the frame's last step, and the mean force they put on it (the same bits in
    /// every architecture and on any number of threads). `None` when reports are off or before
    /// the first frame with them.
    fn collider_contacts(&self) -> Option<&ColliderContacts>;
    /// Springs in the scene now.
    fn spring_count(&self) -> usize;
    /// Every spring now, per body, as `[lower, higher]` point indices in the order of the spring lists (for drawing).
    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>>;
    /// Mass points in the scene.
    fn point_count(&self) -> usize;
    /// Simulated time, seconds.
    fn time(&self) -> f64;
    /// Bytes of simulation state and of topology held now.
    fn memory(&self) -> MemoryUse;
}

/// Which architecture to run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Arch {
    /// Each mass point a heap object behind a trait, holding references to its neighbours, its
    /// body and the scene's colliders; single-threaded (dissertation section 4.3).
    Oop,
    /// One object owning an array of mass-point structs; single-threaded (section 5.5).
    OopMaster,
    /// An entity per mass point, parallel systems (sections 4.4 and 4.5).
    Ecs,
    /// An entity per body whose components are packed arrays, parallel over points. The default:
    /// the fastest layout in the measurements of `docs/results.md`.
    #[default]
    Soa,
}

impl Arch {
    /// Every architecture.
    pub const ALL: [Arch; 4] = [Arch::Oop, Arch::OopMaster, Arch::Ecs, Arch::Soa];

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Arch::Oop => "oop",
            Arch::OopMaster => "oop-master",
            Arch::Ecs => "ecs",
            Arch::Soa => "soa",
        }
    }

    /// Builds the architecture as one that can move to another thread (a Bevy resource, a worker):
    /// every architecture but `oop`, whose objects share `Rc`s and so never leave their thread.
    pub fn build_send(self, model: &SceneModel, options: SimulationOptions) -> Option<Box<dyn Architecture + Send>> {
        match self {
            Arch::Oop => None,
            Arch::OopMaster => Some(Box::new(Driven::new(MasterScript::new(model), model))),
            Arch::Ecs => Some(Box::new(Simulation::with_options(model, options))),
            Arch::Soa => Some(Box::new(Driven::new(PackedEcs::new(model, options), model))),
        }
    }

    /// Builds a simulation of `model` in this architecture.
    pub fn build(self, model: &SceneModel, options: SimulationOptions) -> Box<dyn Architecture> {
        match self {
            Arch::Oop => Box::new(Driven::new(ObjectOriented::new(model), model)),
            Arch::OopMaster => Box::new(Driven::new(MasterScript::new(model), model)),
            Arch::Ecs => Box::new(Simulation::with_options(model, options)),
            Arch::Soa => Box::new(Driven::new(PackedEcs::new(model, options), model)),
        }
    }
}

impl fmt::Display for Arch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An architecture name that is not one of [`Arch::ALL`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unknown architecture `{0}`: choose oop, oop-master, ecs or soa")]
pub struct UnknownArch(pub String);

impl FromStr for Arch {
    type Err = UnknownArch;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Arch::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| UnknownArch(s.to_string()))
    }
}

impl Architecture for Simulation {
    fn step_frame(&mut self) -> Result<FrameReport, SimulationError> {
        Simulation::step_frame(self)
    }
    fn state(&self) -> SceneState {
        Simulation::state(self)
    }
    fn metrics(&self) -> FrameMetrics {
        Simulation::metrics(self)
    }
    fn set_pull(&mut self, pull: Option<Pull>) -> Result<(), PullError> {
        Simulation::set_pull(self, pull)
    }
    fn drive_shaped_collider(&mut self, index: usize, target: Pose) -> Result<(), DriveError> {
        Simulation::drive_shaped_collider(self, index, target)
    }
    fn shaped_colliders(&self) -> &[SceneShapeCollider] {
        Simulation::shaped_colliders(self)
    }
    fn push(&mut self, push: Push) -> Result<(), PushError> {
        Simulation::push(self, push)
    }
    fn set_wind(&mut self, wind: Option<Wind>) -> Result<(), WindError> {
        Simulation::set_wind(self, wind)
    }
    fn set_contact_reports(&mut self, on: bool) {
        Simulation::set_contact_reports(self, on)
    }
    fn collider_contacts(&self) -> Option<&ColliderContacts> {
        Simulation::collider_contacts(self)
    }
    fn spring_count(&self) -> usize {
        Simulation::spring_count(self)
    }
    fn spring_pairs(&self) -> Vec<Vec<[u32; 2]>> {
        Simulation::spring_pairs(self)
    }
    fn point_count(&self) -> usize {
        Simulation::point_count(self)
    }
    fn time(&self) -> f64 {
        Simulation::time(self)
    }
    fn memory(&self) -> MemoryUse {
        Simulation::memory(self)
    }
}
