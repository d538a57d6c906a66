//! Collision filtering: which bodies meet which colliders, and which bodies meet each other.
//!
//! Every body and collider is in some of 32 layers and collides with some of them
//! ([`CollisionLayers`], Rapier's interaction groups). Two objects meet when each is in a layer
//! the other collides with. The stages never test a pair that does not meet: bodies that pass
//! through each other are told apart before the soft-soft broad phase ([`BodyPairFilter`]), and a
//! body that ignores some colliders goes through a pose list of the others only
//! ([`ColliderFilter`]), so a filtered scene costs what the same scene without those pairs costs.

use std::sync::Arc;

use glam::Vec3;

use super::colliders::BoxCollider;
use super::reports::{ColliderTally, ContactRecorder, PointTally, SceneIndices};
use super::response::collide_point_with_boxes_recorded;
use super::shapes::{ShapeCollider, collide_point_with_shapes_recorded};
use crate::model::SceneModel;

/// The layers an object is in and the layers it collides with, as bit sets: bit `i` for layer
/// `i`. Every object is in every layer and collides with every layer unless told otherwise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CollisionLayers {
    /// The layers the object is in.
    pub memberships: u32,
    /// The layers whose objects it collides with.
    pub filter: u32,
}

impl CollisionLayers {
    /// In every layer, colliding with every layer: the default.
    pub const ALL: Self = Self {
        memberships: u32::MAX,
        filter: u32::MAX,
    };

    /// In the layers `memberships`, colliding with the layers `filter`.
    pub const fn new(memberships: u32, filter: u32) -> Self {
        Self { memberships, filter }
    }

    /// Whether two objects meet: each is in a layer the other collides with.
    #[inline]
    pub const fn interacts_with(self, other: Self) -> bool {
        self.memberships & other.filter != 0 && other.memberships & self.filter != 0
    }
}

impl Default for CollisionLayers {
    fn default() -> Self {
        Self::ALL
    }
}

/// Which pairs of bodies may touch: any two different bodies whose layers meet.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BodyPairFilter {
    /// Each body's layers, by body index; `None` when every two bodies meet.
    layers: Option<Arc<[CollisionLayers]>>,
}

impl BodyPairFilter {
    /// The filter of bodies with these layers (by body index).
    pub fn from_layers(layers: &[CollisionLayers]) -> Self {
        let mut distinct: Vec<CollisionLayers> = layers.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        let every_pair_meets = distinct
            .iter()
            .enumerate()
            .all(|(i, a)| distinct[i..].iter().all(|b| a.interacts_with(*b)));
        Self {
            layers: (!every_pair_meets).then(|| layers.into()),
        }
    }

    /// The filter of a scene's bodies.
    pub fn of(model: &SceneModel) -> Self {
        let layers: Vec<CollisionLayers> = model.bodies.iter().map(|b| b.settings.layers).collect();
        Self::from_layers(&layers)
    }

    /// Whether some pair of different bodies never meets.
    pub fn filters_any(&self) -> bool {
        self.layers.is_some()
    }

    /// Whether bodies `a` and `b` may touch: they differ and their layers meet (a body the
    /// filter was not made for meets every body).
    #[inline]
    pub fn allows(&self, a: u32, b: u32) -> bool {
        a != b
            && self
                .layers
                .as_ref()
                .is_none_or(|layers| match (layers.get(a as usize), layers.get(b as usize)) {
                    (Some(la), Some(lb)) => la.interacts_with(*lb),
                    _ => true,
                })
    }
}

/// The colliders each body meets, where some body ignores some collider: each distinct choice of
/// colliders is a selection, and the step's poses are kept per selection, in scene order, so a
/// body goes through the colliders it meets in the order it would meet them without the filter.
#[derive(Clone, Debug, Default)]
pub struct ColliderFilter {
    /// Per body index: its selection, or `None` for every collider.
    by_body: Vec<Option<u32>>,
    /// Per selection: the indices of its boxes and of its shaped colliders, ascending.
    selections: Vec<(Vec<u32>, Vec<u32>)>,
    /// Per selection: this step's box poses and shape poses.
    poses: Vec<(Vec<BoxCollider>, Vec<ShapeCollider>)>,
}

impl ColliderFilter {
    /// The filter of a scene: which of its boxes and shaped colliders each body meets.
    pub fn of(model: &SceneModel) -> Self {
        let box_layers: Vec<CollisionLayers> = model.colliders.iter().map(|c| c.layers).collect();
        let shape_layers: Vec<CollisionLayers> = model.shaped_colliders.iter().map(|c| c.layers).collect();
        let mut filter = Self::default();
        for body in &model.bodies {
            let meets = |layers: &[CollisionLayers]| -> Vec<u32> {
                (0..layers.len() as u32)
                    .filter(|&c| body.settings.layers.interacts_with(layers[c as usize]))
                    .collect()
            };
            let (boxes, shapes) = (meets(&box_layers), meets(&shape_layers));
            let selection = (boxes.len() < box_layers.len() || shapes.len() < shape_layers.len()).then(|| {
                let chosen = (boxes, shapes);
                match filter.selections.iter().position(|s| *s == chosen) {
                    Some(k) => k as u32,
                    None => {
                        filter.selections.push(chosen);
                        filter.selections.len() as u32 - 1
                    }
                }
            });
            filter.by_body.push(selection);
        }
        filter.poses.resize_with(filter.selections.len(), Default::default);
        filter
    }

    /// Whether some body ignores some collider.
    pub fn filters_any(&self) -> bool {
        !self.selections.is_empty()
    }

    /// How many distinct choices of colliders the bodies make (0 where every body meets every
    /// collider).
    pub fn selection_count(&self) -> usize {
        self.selections.len()
    }

    /// The selection of body `body`, `None` where it meets every collider.
    #[inline]
    pub fn selection_of(&self, body: usize) -> Option<usize> {
        self.by_body.get(body).copied().flatten().map(|k| k as usize)
    }

    /// Takes this step's poses of every collider (`boxes` and `shapes` in scene order) into each
    /// selection's lists.
    pub fn update(&mut self, boxes: &[BoxCollider], shapes: &[ShapeCollider]) {
        for ((box_indices, shape_indices), (box_poses, shape_poses)) in self.selections.iter().zip(&mut self.poses) {
            box_poses.clear();
            box_poses.extend(box_indices.iter().filter_map(|&b| boxes.get(b as usize)).copied());
            shape_poses.clear();
            shape_poses.extend(shape_indices.iter().filter_map(|&s| shapes.get(s as usize)).cloned());
        }
    }

    /// The poses of the step that selection `selection` meets, as [`Self::update`] took them.
    pub fn poses_of(&self, selection: usize) -> (&[BoxCollider], &[ShapeCollider]) {
        let (boxes, shapes) = &self.poses[selection];
        (boxes, shapes)
    }

    /// The colliders body `body` meets this step: `boxes` and `shapes` (every collider's pose)
    /// where it meets every collider, else its selection's.
    #[inline]
    pub fn for_body<'a>(
        &'a self,
        body: usize,
        boxes: &'a [BoxCollider],
        shapes: &'a [ShapeCollider],
    ) -> (&'a [BoxCollider], &'a [ShapeCollider]) {
        match self.selection_of(body) {
            None => (boxes, shapes),
            Some(selection) => self.poses_of(selection),
        }
    }

    /// One point of body `body` through the boxes and then the shaped colliders it meets (of
    /// the step's `boxes` and `shapes`), as the point-at-a-time architectures take each point;
    /// with a `tally`, its contacts recorded there. Returns the contacts.
    pub fn collide_point(
        &self,
        body: usize,
        (position, velocity, radius, inverse_mass): (&mut Vec3, &mut Vec3, f32, f32),
        friction: f32,
        (boxes, shapes): (&[BoxCollider], &[ShapeCollider]),
        tally: Option<&ColliderTally>,
        dt: f32,
    ) -> u32 {
        let (boxes, shapes) = self.for_body(body, boxes, shapes);
        let Some(tally) = tally else {
            return collide_point_with_boxes_recorded(position, velocity, radius, friction, (boxes, 0), dt, &mut ())
                + collide_point_with_shapes_recorded(position, velocity, radius, friction, (shapes, 0), dt, &mut ());
        };
        let mut recorder = PointTally::new(tally, self.scene_indices(body));
        recorder.point(inverse_mass);
        collide_point_with_boxes_recorded(position, velocity, radius, friction, (boxes, 0), dt, &mut recorder)
            + collide_point_with_shapes_recorded(position, velocity, radius, friction, (shapes, 0), dt, &mut recorder)
    }

    /// Where the lists body `body` goes through index the scene's colliders.
    pub fn scene_indices(&self, body: usize) -> SceneIndices<'_> {
        match self.selection_of(body) {
            Some(k) => {
                let (boxes, shapes) = self.indices_of(k);
                SceneIndices {
                    boxes: Some(boxes),
                    shapes: Some(shapes),
                }
            }
            None => SceneIndices::default(),
        }
    }

    /// The indices (into the scene's boxes and shaped colliders) that selection `selection`
    /// meets.
    pub fn indices_of(&self, selection: usize) -> (&[u32], &[u32]) {
        let (boxes, shapes) = &self.selections[selection];
        (boxes, shapes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objects_meet_when_each_is_in_a_layer_the_other_collides_with() {
        let (world, ghost) = (1u32, 2u32);
        let ground = CollisionLayers::new(world, u32::MAX);
        let ghost_body = CollisionLayers::new(ghost, world);
        assert!(ground.interacts_with(ghost_body) && ghost_body.interacts_with(ground));
        assert!(!ghost_body.interacts_with(ghost_body));
        assert!(CollisionLayers::ALL.interacts_with(ghost_body));
        assert!(!CollisionLayers::new(0, u32::MAX).interacts_with(CollisionLayers::ALL));
    }

    #[test]
    fn the_pair_filter_is_off_where_every_pair_meets_and_never_pairs_a_body_with_itself() {
        let all = BodyPairFilter::from_layers(&[CollisionLayers::ALL; 3]);
        assert!(!all.filters_any());
        assert!(all.allows(0, 2) && !all.allows(1, 1));
        let ghosts = CollisionLayers::new(2, 1);
        let some = BodyPairFilter::from_layers(&[ghosts, ghosts, CollisionLayers::ALL]);
        assert!(some.filters_any());
        assert!(!some.allows(0, 1) && !some.allows(1, 0));
        assert!(some.allows(0, 2) && some.allows(2, 1));
        assert!(some.allows(0, 7), "a body the filter does not know meets every body");
    }
}
