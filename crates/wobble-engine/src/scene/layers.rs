//! Collision layers by name: each name a scene's bodies and colliders use becomes one bit of
//! [`CollisionLayers`], in the order the names first appear in the file.

use super::build::{Checker, body_label};
use super::format::SceneFile;
use crate::collision::CollisionLayers;

/// Most distinct layer names a scene may use (one bit each).
pub const MAX_LAYERS: usize = 32;

/// The layers of every body, box collider and shaped collider of a scene file, in file order.
pub(super) struct SceneLayers {
    pub(super) bodies: Vec<CollisionLayers>,
    pub(super) colliders: Vec<CollisionLayers>,
    pub(super) shaped_colliders: Vec<CollisionLayers>,
}

/// Gives each layer name its bit and each object its layers, its problems noted in `check` (an
/// empty name, more than [`MAX_LAYERS`] names).
pub(super) fn build_layers(file: &SceneFile, check: &mut Checker) -> SceneLayers {
    let mut names = LayerNames::default();
    let mut layers_of = |label: String, layers: &Option<Vec<String>>, collides_with: &Option<Vec<String>>| {
        let memberships = names.bits(&format!("{label}.layers"), layers.as_deref(), check);
        let filter = names.bits(&format!("{label}.collides_with"), collides_with.as_deref(), check);
        CollisionLayers::new(memberships, filter)
    };
    let bodies = (file.bodies.iter().enumerate())
        .map(|(i, b)| layers_of(body_label(i, b), &b.layers, &b.collides_with))
        .collect();
    let colliders = (file.colliders.iter().enumerate())
        .map(|(i, c)| layers_of(collider_label("colliders", i, &c.name), &c.layers, &c.collides_with))
        .collect();
    let shaped_colliders = (file.shaped_colliders.iter().enumerate())
        .map(|(i, c)| {
            layers_of(
                collider_label("shaped_colliders", i, &c.name),
                &c.layers,
                &c.collides_with,
            )
        })
        .collect();
    SceneLayers {
        bodies,
        colliders,
        shaped_colliders,
    }
}

/// How a collider is named in messages: `list[index]`, with its name where it has one.
pub(super) fn collider_label(list: &str, index: usize, name: &Option<String>) -> String {
    match name {
        Some(name) => format!("{list}[{index}] \"{name}\""),
        None => format!("{list}[{index}]"),
    }
}

/// The layer names met so far, bit `i` for the `i`-th.
#[derive(Default)]
struct LayerNames {
    names: Vec<String>,
}

impl LayerNames {
    /// The bits of `names` (every bit where `None`), new names taking the next free bits.
    fn bits(&mut self, field: &str, names: Option<&[String]>, check: &mut Checker) -> u32 {
        let Some(names) = names else {
            return u32::MAX;
        };
        let mut bits = 0;
        for name in names {
            if name.trim().is_empty() {
                check.fail(field, "a layer name must not be empty");
                continue;
            }
            let bit = match self.names.iter().position(|n| n == name) {
                Some(bit) => bit,
                None if self.names.len() < MAX_LAYERS => {
                    self.names.push(name.clone());
                    self.names.len() - 1
                }
                None => {
                    check.fail(
                        field,
                        format!(
                            "layer `{name}` is one more than the {MAX_LAYERS} distinct layer names a scene may use \
                             ({}); share layers between objects",
                            self.names.join(", ")
                        ),
                    );
                    continue;
                }
            };
            bits |= 1 << bit;
        }
        bits
    }
}
