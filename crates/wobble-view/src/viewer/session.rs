//! The viewer's scene: the description being edited live, and how an edit becomes a running
//! simulation (resumed from the current state, so the scene does not restart).

use bevy::prelude::*;
use wobble_engine::architectures::Arch;
use wobble_engine::diagnostics::SceneState;
use wobble_engine::scene::format::{ShapeDesc, SpringsDesc};
use wobble_engine::scene::{self, SceneError, SceneFile, SceneOrigin};

use crate::plugin::WobbleScene;

/// The scene the viewer shows, as a description it can edit and rebuild.
#[derive(Resource, Clone, Debug)]
pub struct ViewerSession {
    /// Where the scene came from (a built-in name or a file).
    pub origin: SceneOrigin,
    /// The description now running, edits included.
    pub file: SceneFile,
    /// The architecture now running.
    pub arch: Arch,
    /// The warnings of the last build (for example a step too long for the springs).
    pub warnings: Vec<String>,
    /// Why the last edit was refused, if it was.
    pub refusal: Option<String>,
    /// Counts the scenes built: changes whenever the running description does.
    pub generation: u64,
}

/// How a body's springs can be rebuilt from the panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TopologyChoice {
    /// Triangle edges (mesh and cloth bodies).
    MeshEdges,
    /// Triangle edges and bending springs (mesh and cloth bodies).
    MeshBending,
    /// Every pair within a radius, rebuilt every frame.
    ClosestPoints,
    /// Each point's K nearest, rebuilt every frame.
    NearestNeighbours,
    /// Every pair within a radius, built once.
    FixedRadius,
    /// Each point's K nearest, built once.
    FixedNearest,
}

impl TopologyChoice {
    /// Every choice.
    pub const ALL: [TopologyChoice; 6] = [
        TopologyChoice::MeshEdges,
        TopologyChoice::MeshBending,
        TopologyChoice::ClosestPoints,
        TopologyChoice::NearestNeighbours,
        TopologyChoice::FixedRadius,
        TopologyChoice::FixedNearest,
    ];

    /// Name in the panel.
    pub fn label(self) -> &'static str {
        match self {
            TopologyChoice::MeshEdges => "mesh edges",
            TopologyChoice::MeshBending => "mesh edges + bending",
            TopologyChoice::ClosestPoints => "closest points (every frame)",
            TopologyChoice::NearestNeighbours => "nearest neighbours (every frame)",
            TopologyChoice::FixedRadius => "fixed neighbours, radius",
            TopologyChoice::FixedNearest => "fixed neighbours, K nearest",
        }
    }

    /// Whether the choice needs triangles.
    pub fn needs_triangles(self) -> bool {
        matches!(self, TopologyChoice::MeshEdges | TopologyChoice::MeshBending)
    }

    /// Whether the choice is set by K (else by a radius, or by nothing).
    pub fn uses_k(self) -> bool {
        matches!(self, TopologyChoice::NearestNeighbours | TopologyChoice::FixedNearest)
    }

    /// Whether the choice is set by a radius.
    pub fn uses_radius(self) -> bool {
        matches!(self, TopologyChoice::ClosestPoints | TopologyChoice::FixedRadius)
    }

    /// The scene-file springs for this choice with `k` or `radius`.
    pub fn springs(self, k: u32, radius: f32) -> SpringsDesc {
        match self {
            TopologyChoice::MeshEdges => SpringsDesc::MeshEdges,
            TopologyChoice::MeshBending => SpringsDesc::MeshBending,
            TopologyChoice::ClosestPoints => SpringsDesc::ClosestPoints { radius },
            TopologyChoice::NearestNeighbours => SpringsDesc::NearestNeighbours { k: i64::from(k) },
            TopologyChoice::FixedRadius => SpringsDesc::FixedRadius { radius },
            TopologyChoice::FixedNearest => SpringsDesc::FixedNearest { k: i64::from(k) },
        }
    }

    /// The choice a scene file's springs are, with their K and radius (`None` for explicit pairs
    /// or springs left to the shape's default).
    pub fn of(springs: &SpringsDesc) -> Option<(TopologyChoice, Option<u32>, Option<f32>)> {
        Some(match *springs {
            SpringsDesc::MeshEdges => (TopologyChoice::MeshEdges, None, None),
            SpringsDesc::MeshBending => (TopologyChoice::MeshBending, None, None),
            SpringsDesc::ClosestPoints { radius } => (TopologyChoice::ClosestPoints, None, Some(radius)),
            SpringsDesc::NearestNeighbours { k } => (TopologyChoice::NearestNeighbours, Some(k.max(0) as u32), None),
            SpringsDesc::FixedRadius { radius } => (TopologyChoice::FixedRadius, None, Some(radius)),
            SpringsDesc::FixedNearest { k } => (TopologyChoice::FixedNearest, Some(k.max(0) as u32), None),
            SpringsDesc::Explicit(_) => return None,
        })
    }
}

/// Whether a shape has triangles for mesh-edge springs.
pub fn has_triangles(shape: &ShapeDesc) -> bool {
    matches!(shape, ShapeDesc::Cloth { .. } | ShapeDesc::Mesh { .. })
}

/// The spacing of a shape's points, where the shape says it.
pub fn shape_spacing(shape: &ShapeDesc) -> Option<f32> {
    match *shape {
        ShapeDesc::Lattice { spacing, .. } | ShapeDesc::Sphere { spacing, .. } | ShapeDesc::Cloth { spacing, .. } => {
            Some(spacing)
        }
        ShapeDesc::Mesh { .. } | ShapeDesc::Points(_) => None,
    }
}

impl ViewerSession {
    /// Reads a scene (a file or a built-in name) and builds it once to check it.
    pub fn open(arg: &str, arch: Arch) -> Result<(Self, WobbleScene), SceneError> {
        let origin = SceneOrigin::resolve(arg)?;
        let file = scene::read_scene_file(&origin)?;
        let mut session = Self {
            origin,
            file,
            arch,
            warnings: Vec::new(),
            refusal: None,
            generation: 0,
        };
        let scene = session.build(None)?;
        Ok((session, scene))
    }

    /// The scene's name.
    pub fn name(&self) -> String {
        match &self.origin {
            SceneOrigin::Builtin(b) => b.name.to_string(),
            SceneOrigin::File(p) => p.display().to_string(),
        }
    }

    /// Builds the description; with `resume`, the new scene continues from that state.
    fn build(&mut self, resume: Option<&SceneState>) -> Result<WobbleScene, SceneError> {
        let loaded = scene::build_scene_file(&self.file, &self.origin)?;
        let mut model = loaded.model;
        self.warnings = loaded.warnings.iter().map(|w| w.to_string()).collect();
        if let Some(state) = resume
            && let Err(e) = model.resume_from(state)
        {
            // Only an edit that changes the points could get here; start afresh instead.
            let why = format!("cannot carry the running state over ({e}); the scene restarted");
            warn!("{why}");
            self.warnings.push(why);
        }
        self.generation += 1;
        Ok(WobbleScene { model, arch: self.arch })
    }

    /// Applies an edit to the description and arch, and returns the scene to run (resumed from
    /// `resume` when given). A description that does not build is refused: the session keeps
    /// the one running, and [`Self::refusal`] says why.
    pub fn apply(
        &mut self,
        resume: Option<&SceneState>,
        edit: impl FnOnce(&mut SceneFile, &mut Arch),
    ) -> Option<WobbleScene> {
        let (old_file, old_arch) = (self.file.clone(), self.arch);
        edit(&mut self.file, &mut self.arch);
        if self.arch == Arch::Oop {
            self.refusal = Some(
                "the oop architecture cannot run inside Bevy: its objects share Rc pointers and cannot leave their \
                 thread; choose soa, ecs or oop-master"
                    .into(),
            );
            self.file = old_file;
            self.arch = old_arch;
            // The panel shows the running values again.
            self.generation += 1;
            return None;
        }
        match self.build(resume) {
            Ok(scene) => {
                self.refusal = None;
                Some(scene)
            }
            Err(e) => {
                self.refusal = Some(e.to_string());
                self.file = old_file;
                self.arch = old_arch;
                self.generation += 1;
                None
            }
        }
    }

    /// Switches to another scene (a file or a built-in name), keeping the architecture.
    pub fn switch(&mut self, arg: &str) -> Option<WobbleScene> {
        match Self::open(arg, self.arch) {
            Ok((mut session, scene)) => {
                // Keep counting, so a new scene never looks like the old one.
                session.generation += self.generation;
                *self = session;
                Some(scene)
            }
            Err(e) => {
                self.refusal = Some(e.to_string());
                None
            }
        }
    }
}
