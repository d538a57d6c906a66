//! Each collider's contact report: a body at rest puts exactly its weight on what holds it, the
//! counts are the points that touch, the reports are the same bits in every architecture, and
//! turning them on changes no state.

use std::path::PathBuf;

use wobble_engine::architectures::Arch;
use wobble_engine::collision::ColliderContacts;
use wobble_engine::diagnostics::StateHash;
use wobble_engine::ecs::SimulationOptions;
use wobble_engine::model::SceneModel;
use wobble_engine::scene::{SceneOrigin, parse_scene};

fn model(text: &str) -> SceneModel {
    parse_scene(text, &SceneOrigin::File(PathBuf::from("contacts.ron")))
        .unwrap_or_else(|e| panic!("{e}"))
        .model
}

/// Two 5 × 3 × 5 lattices of 0.01 kg points (0.75 kg each) settling: one on a box, one on a
/// ground plane beside it, and a shaped ball above both that nothing touches.
const RESTING: &str = "Scene(substeps: 10, bodies: [\
    Body(shape: Lattice(counts: (5, 3, 5), spacing: 0.05), position: (-0.5, 0.3, 0.0), stiffness: 400.0, damping: 0.4), \
    Body(shape: Lattice(counts: (5, 3, 5), spacing: 0.05), position: (0.5, 0.1, 0.0), stiffness: 400.0, damping: 0.4)], \
    colliders: [Collider(name: \"block\", center: (-0.5, 0.0, 0.0), half_extents: (0.3, 0.2, 0.3))], \
    shaped_colliders: [ShapedCollider(name: \"ground\", shape: Plane(normal: (0.0, 1.0, 0.0), offset: 0.0)), \
    ShapedCollider(name: \"ball\", shape: Sphere(radius: 0.1), position: (0.0, 2.0, 0.0))])";

/// Runs `frames` frames with reports on; returns every frame's report and the final state's
/// hash.
fn reported(arch: Arch, model: &SceneModel, frames: usize) -> (Vec<ColliderContacts>, StateHash) {
    let mut sim = arch.build(model, SimulationOptions::default());
    assert!(sim.collider_contacts().is_none(), "reports are off by default");
    sim.set_contact_reports(true);
    let mut reports = Vec::new();
    for _ in 0..frames {
        sim.step_frame().unwrap();
        reports.push(sim.collider_contacts().expect("reports are on").clone());
    }
    (reports, sim.state().hash())
}

#[test]
fn a_body_at_rest_puts_its_weight_on_what_holds_it_in_every_architecture() {
    let model = model(RESTING);
    let (reports, hash) = reported(Arch::Ecs, &model, 240);
    let last = reports.last().unwrap();
    let weight = 75.0 * 0.01 * 9.81;
    for (name, contact) in [("block", last.boxes[0]), ("ground", last.shapes[0])] {
        // The bottom layer touches; the mean force over the last frame is the weight, downwards.
        assert_eq!(contact.contacts, 25, "{name}: {contact:?}");
        assert!((contact.force.y + weight).abs() < 0.01 * weight, "{name}: {contact:?}");
        assert!(
            contact.force.x.abs() < 1e-3 && contact.force.z.abs() < 1e-3,
            "{name}: {contact:?}"
        );
    }
    assert_eq!(last.shapes[1], Default::default(), "nothing touches the ball");
    // Every architecture reports the same bits, frame after frame.
    for arch in Arch::ALL {
        let (other, other_hash) = reported(arch, &model, 240);
        assert_eq!(other_hash, hash, "{arch}: the state differs");
        assert!(other == reports, "{arch}: the reports differ from the ecs's");
    }
}

#[test]
fn reports_change_no_state() {
    let model = model(RESTING);
    for arch in [Arch::Soa, Arch::Ecs] {
        let mut plain = arch.build(&model, SimulationOptions::default());
        for _ in 0..60 {
            plain.step_frame().unwrap();
        }
        let (_, hash) = reported(arch, &model, 60);
        assert_eq!(plain.state().hash(), hash, "{arch}");
    }
}

/// While a body falls onto the ground, the momentum the ground takes away over the frames is the
/// body's: the sum of the forces times the frame time is the change of its momentum less
/// gravity's impulse.
#[test]
fn the_forces_over_a_landing_account_for_the_bodys_change_of_momentum() {
    let model = model(
        "Scene(substeps: 10, bodies: [Body(shape: Lattice(counts: (4, 4, 4), spacing: 0.05), \
         position: (0.0, 0.4, 0.0), velocity: (0.5, -2.0, 0.0), friction: 0.3, stiffness: 300.0)], \
         shaped_colliders: [ShapedCollider(name: \"ground\", shape: Plane(normal: (0.0, 1.0, 0.0), offset: 0.0), friction: 0.5)])",
    );
    let mut sim = Arch::Soa.build(&model, SimulationOptions::default());
    sim.set_contact_reports(true);
    let start = sim.metrics().momentum;
    let mut impulse = glam::Vec3::ZERO;
    let frames = 90;
    for _ in 0..frames {
        sim.step_frame().unwrap();
        impulse -= sim.collider_contacts().unwrap().shapes[0].force * model.frame_time;
    }
    let mass = 64.0 * 0.01;
    let gravity_impulse = model.gravity * mass * model.frame_time * frames as f32;
    let change = sim.metrics().momentum - start - gravity_impulse;
    assert!(impulse.y > 1.0, "the ground stopped the fall: {impulse}");
    assert!(
        (impulse - change).length() < 1e-3 * impulse.length(),
        "ground {impulse}, body {change}"
    );
}

/// A body that ignores the block and a ball falls through the block to the ground: the block
/// and the ball report no contact, the ground both bodies' weight under its own index in every
/// architecture. The ball comes first, so the ground is the body's first collider but the
/// scene's second: the packed architecture maps the body's own list back to the scene's.
#[test]
fn an_ignored_collider_reports_no_contact() {
    let model = model(
        "Scene(substeps: 10, bodies: [\
         Body(shape: Lattice(counts: (5, 3, 5), spacing: 0.05), position: (-0.5, 0.3, 0.0), stiffness: 400.0, damping: 0.4, \
              collides_with: [\"ground\"]), \
         Body(shape: Lattice(counts: (5, 3, 5), spacing: 0.05), position: (0.5, 0.1, 0.0), stiffness: 400.0, damping: 0.4)], \
         colliders: [Collider(name: \"block\", center: (-0.5, 0.0, 0.0), half_extents: (0.3, 0.2, 0.3), layers: [\"props\"])], \
         shaped_colliders: [ShapedCollider(name: \"ball\", shape: Sphere(radius: 0.1), position: (0.5, 0.3, 0.0), layers: [\"props\"]), \
         ShapedCollider(name: \"ground\", shape: Plane(normal: (0.0, 1.0, 0.0), offset: 0.0), layers: [\"ground\"])])",
    );
    let (reports, _) = reported(Arch::Soa, &model, 240);
    let last = reports.last().unwrap();
    assert_eq!(last.boxes[0], Default::default(), "{last:?}");
    // The second body meets the ball (it rolls off it), the first never does.
    assert_eq!(last.shapes[1].contacts, 50, "{last:?}");
    let weight = 2.0 * 75.0 * 0.01 * 9.81;
    assert!((last.shapes[1].force.y + weight).abs() < 0.01 * weight, "{last:?}");
    for arch in Arch::ALL {
        assert!(reported(arch, &model, 240).0 == reports, "{arch}");
    }
}

/// A body of 2400 points runs in pieces on the packed architecture's crew (each piece's
/// contacts flushed on its own): the reports are those of the object-per-point architecture,
/// which takes one point at a time on one thread.
#[test]
fn reports_of_a_body_in_pieces_are_those_of_one_point_at_a_time() {
    let model = model(
        "Scene(substeps: 10, bodies: [Body(shape: Lattice(counts: (20, 6, 20), spacing: 0.05), position: (0.0, 0.2, 0.0), \
         velocity: (0.3, -1.0, 0.1), stiffness: 200.0)], \
         colliders: [Collider(name: \"ground\", center: (0.0, -0.5, 0.0), half_extents: (2.0, 0.5, 2.0))], \
         shaped_colliders: [ShapedCollider(name: \"ball\", shape: Sphere(radius: 0.2), position: (0.1, 0.0, 0.0))])",
    );
    let (packed, _) = reported(Arch::Soa, &model, 40);
    let (one_at_a_time, _) = reported(Arch::OopMaster, &model, 40);
    let last = packed.last().unwrap();
    assert!(last.boxes[0].contacts > 0 && last.shapes[0].contacts > 0, "{last:?}");
    assert!(packed == one_at_a_time);
}
