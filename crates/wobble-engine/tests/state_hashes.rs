//! The results of every built-in scene, pinned: each scene's state after [`FRAMES`] frames is
//! hashed in every architecture, the architectures must agree, and the hash must be the one
//! committed in `state_hashes.txt`. A change that moves one bit of one point of any scene fails
//! here and is seen in review.
//!
//! When a change of results is intended, regenerate the file and say why in the commit:
//!
//! ```sh
//! UPDATE_EXPECT=1 cargo test -p wobble-engine --test state_hashes
//! ```
//!
//! The command-line tests check the same file at one and two threads (`wobble hash`).

use std::fmt::Write;

use wobble_engine::architectures::Arch;
use wobble_engine::ecs::SimulationOptions;
use wobble_engine::scene::{BUILTIN_SCENES, SceneOrigin, load_scene};

/// Frames each scene runs before its state is hashed (two simulated seconds at 60 frames a second).
const FRAMES: u64 = 120;

#[test]
fn every_builtin_scene_ends_in_its_committed_state_in_every_architecture() {
    let mut table = String::from(
        "# scene, frames, hash of the state after them (every architecture and thread count).\n\
         # Regenerate: UPDATE_EXPECT=1 cargo test -p wobble-engine --test state_hashes\n",
    );
    for builtin in BUILTIN_SCENES {
        let model = load_scene(&SceneOrigin::Builtin(builtin)).unwrap().model;
        let hashes: Vec<(Arch, String)> = Arch::ALL
            .iter()
            .map(|&arch| {
                let mut sim = arch.build(&model, SimulationOptions::default());
                for _ in 0..FRAMES {
                    sim.step_frame()
                        .unwrap_or_else(|e| panic!("{}: {arch}: {e}", builtin.name));
                }
                (arch, sim.state().hash().to_string())
            })
            .collect();
        let (_, reference) = &hashes[0];
        for (arch, hash) in &hashes {
            assert_eq!(
                hash, reference,
                "{}: {arch} ends in another state than {}",
                builtin.name, hashes[0].0
            );
        }
        let _ = writeln!(table, "{} {FRAMES} {reference}", builtin.name);
    }
    expect_test::expect_file!["state_hashes.txt"].assert_eq(&table);
}
