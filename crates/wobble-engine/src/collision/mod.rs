//! Stage 3 of the pipeline: collisions.
//!
//! Each mass point carries an axis-aligned box (its radius as half extent), as in the
//! dissertation's sections 4.2 and 4.5. Points collide with the scene's boxes, static or moving on
//! a scripted path, with its shaped colliders (planes, spheres, capsules, turned boxes, convex
//! hulls, triangle meshes and heightfields; moving and turning), and with the points of other bodies. Collisions edit velocity (and push
//! points out of overlap) between the force stage and the position update.

mod batch;
mod broad_phase;
mod colliders;
mod filter;
mod hulls;
mod meshes;
mod reports;
mod response;
mod shapes;
mod soft;

pub use batch::{collide_points_with_scene, collide_points_with_shapes, misses_box};
pub use broad_phase::{BROAD_PHASE_FROM_BOXES, BoxGrid, ColliderGrid, Gridded, ShapeGrid};
pub use colliders::{
    Attachment, AttachmentHold, BoxCollider, ColliderId, ColliderMotion, ColliderTurning, DriveError, Pose,
    SceneCollider, SceneShapeCollider, drive_collider,
};
pub use filter::{BodyPairFilter, ColliderFilter, CollisionLayers};
pub use hulls::{ConvexHull, HullError};
pub use meshes::{MeshError, MeshSides, Triangle, TriangleMesh, TriangleTree};
pub use reports::{
    ColliderContact, ColliderContacts, ColliderKind, ColliderTally, ContactRecorder, FrameContacts, LocalTally,
    PointTally, SceneIndices,
};
pub use response::{
    PointContact, collide_point_with_box, collide_point_with_boxes_recorded, collide_point_with_scene,
    combine_friction, point_contact, soft_contact_response,
};
pub use shapes::{
    BOUNCE_THRESHOLD, Shape, ShapeCollider, collide_point_with_shape, collide_point_with_shape_of,
    collide_point_with_shapes, collide_point_with_shapes_recorded,
};
pub use soft::{
    CollectedBodies, ContactBody, ContactPoint, SharedCells, SoftContactResponse, SoftContacts, body_bounds,
    body_bounds_and_largest_radius, near_another_body, point_box, points_near, points_near_in_cells,
};
