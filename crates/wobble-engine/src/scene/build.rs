//! From a parsed scene file to a [`SceneModel`]: validation of every field, then construction.

use glam::Vec3;

use super::SceneOrigin;
use super::colliders::{build_attachments, build_collider, build_rotation, build_shaped_collider};
use super::error::Problem;
use super::format::{AttachmentDesc, BodyDesc, RestLengthDesc, SceneFile, ShapeDesc, SpringsDesc, WindDesc};
use super::layers::build_layers;
use super::shapes::{self, ShapePoints};
use crate::collision::{CollisionLayers, SceneCollider, SceneShapeCollider};
use crate::forces::{AirCoefficients, Wind};
use crate::model::{BodyModel, BodySettings, SceneModel};
use crate::topology::{
    MAX_RADIUS_NEIGHBOURS, MAX_RADIUS_REACH, NeighbourQuery, RestLength, SearchScratch, Topology, build_springs,
};

/// Most neighbours a K-nearest topology may ask for.
pub const MAX_K: i64 = 64;
/// Most mass points a scene may have, over all its bodies.
pub const MAX_SCENE_POINTS: usize = 10_000_000;
/// Most springs a scene may have at creation, over all its bodies.
pub const MAX_SCENE_SPRINGS: usize = 50_000_000;
/// Shortest integration step, seconds.
pub const MIN_STEP: f32 = 1e-9;

/// What is left of the scene's point and spring budgets while bodies are built.
struct Budget {
    points: usize,
    springs: usize,
}

/// A warning about a scene that can run but probably not as intended.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneWarning {
    /// Where.
    pub field: String,
    /// What to expect and what to change.
    pub message: String,
}

impl std::fmt::Display for SceneWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// Collects problems while checking a scene.
pub(super) struct Checker {
    problems: Vec<Problem>,
}

impl Checker {
    /// How many problems are noted so far (to tell whether an item added any).
    pub(super) fn problem_count(&self) -> usize {
        self.problems.len()
    }

    pub(super) fn fail(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.problems.push(Problem {
            field: field.into(),
            message: message.into(),
        });
    }

    pub(super) fn finite(&mut self, field: &str, value: f32) -> bool {
        if value.is_finite() {
            true
        } else {
            self.fail(field, format!("must be a finite number, got {value}"));
            false
        }
    }

    pub(super) fn finite_vec(&mut self, field: &str, value: Vec3) -> bool {
        if value.is_finite() {
            true
        } else {
            self.fail(
                field,
                format!(
                    "must be three finite numbers, got ({}, {}, {})",
                    value.x, value.y, value.z
                ),
            );
            false
        }
    }

    pub(super) fn positive(&mut self, field: &str, value: f32) -> bool {
        if self.finite(field, value) && value <= 0.0 {
            self.fail(field, format!("must be greater than zero, got {value}"));
            return false;
        }
        value.is_finite()
    }

    pub(super) fn non_negative(&mut self, field: &str, value: f32) -> bool {
        if self.finite(field, value) && value < 0.0 {
            self.fail(field, format!("must be zero or more, got {value}"));
            return false;
        }
        value.is_finite()
    }
}

/// Validates a parsed scene and builds its model. On failure, returns every problem found.
pub fn build_scene(file: &SceneFile, origin: &SceneOrigin) -> Result<(SceneModel, Vec<SceneWarning>), Vec<Problem>> {
    let mut check = Checker { problems: Vec::new() };
    check.finite_vec("gravity", file.gravity);
    check.non_negative("drag", file.drag);
    check.positive("frame_time", file.frame_time);
    if !(1..=100_000).contains(&file.substeps) {
        check.fail(
            "substeps",
            format!("must be a whole number from 1 to 100000, got {}", file.substeps),
        );
    }
    if file.frame_time.is_finite() && (1..=100_000).contains(&file.substeps) {
        let dt = file.frame_time / file.substeps as f32;
        if file.frame_time > 0.0 && dt < MIN_STEP {
            check.fail(
                "frame_time",
                format!("frame_time / substeps is {dt:e} s, below the shortest step of {MIN_STEP:e} s"),
            );
        }
    }
    if file.bodies.is_empty() {
        check.fail("bodies", "the scene has no bodies; add at least one");
    }

    let mut budget = Budget {
        points: MAX_SCENE_POINTS,
        springs: MAX_SCENE_SPRINGS,
    };
    let mut bodies = Vec::new();
    for (index, desc) in file.bodies.iter().enumerate() {
        if let Some(body) = build_body(index, desc, origin, &mut check, &mut budget) {
            bodies.push(body);
        }
    }
    let mut colliders: Vec<SceneCollider> = file
        .colliders
        .iter()
        .enumerate()
        .filter_map(|(i, c)| build_collider(i, c, &mut check))
        .collect();
    let mut shaped_colliders: Vec<SceneShapeCollider> = file
        .shaped_colliders
        .iter()
        .enumerate()
        .filter_map(|(i, c)| build_shaped_collider(i, c, origin, &mut check))
        .collect();
    let attachments = build_attachments(file, &mut bodies, &colliders, &shaped_colliders, &mut check);
    let wind = file.wind.as_ref().and_then(|w| build_wind(w, &mut check));
    let layers = build_layers(file, &mut check);
    if !check.problems.is_empty() {
        return Err(check.problems);
    }
    // Without problems every body and collider was built, one per entry of the file.
    for (body, layers) in bodies.iter_mut().zip(layers.bodies) {
        body.settings.layers = layers;
    }
    for (collider, layers) in colliders.iter_mut().zip(layers.colliders) {
        collider.layers = layers;
    }
    for (collider, layers) in shaped_colliders.iter_mut().zip(layers.shaped_colliders) {
        collider.layers = layers;
    }

    let model = SceneModel {
        name: file.name.clone().unwrap_or_else(|| origin.default_name()),
        // `+ 0.0` turns a written `-0.0` into `+0`: see `forces::external_force_of`.
        gravity: file.gravity + Vec3::ZERO,
        drag: file.drag,
        frame_time: file.frame_time,
        substeps: file.substeps.clamp(1, 100_000) as u32,
        bodies,
        colliders,
        shaped_colliders,
        attachments,
        wind,
        start: Default::default(),
    };
    let warnings = stability_warnings(&model);
    Ok((model, warnings))
}

pub(super) fn body_label(index: usize, desc: &BodyDesc) -> String {
    match &desc.name {
        Some(name) => format!("bodies[{index}] \"{name}\""),
        None => format!("bodies[{index}]"),
    }
}

fn build_shape(
    label: &str,
    desc: &BodyDesc,
    origin: &SceneOrigin,
    check: &mut Checker,
) -> Option<(ShapePoints, Option<f32>)> {
    let field = format!("{label}.shape");
    match &desc.shape {
        ShapeDesc::Lattice { counts, spacing } => {
            let ok = check.positive(&format!("{field}.spacing"), *spacing);
            let (x, y, z) = *counts;
            let total = x as u64 * y as u64 * z as u64;
            (point_count_fits(
                &field,
                total,
                &format!("every count must be at least 1, got {counts:?}"),
                check,
            ) && ok)
                .then(|| (shapes::lattice(*counts, *spacing), Some(*spacing)))
        }
        ShapeDesc::Sphere { radius, spacing } => sphere_shape(&field, *radius, *spacing, check),
        ShapeDesc::Cloth { counts, spacing } => {
            let ok = check.positive(&format!("{field}.spacing"), *spacing);
            let total = counts.0 as u64 * counts.1 as u64;
            (point_count_fits(
                &field,
                total,
                &format!("both counts must be at least 1, got {counts:?}"),
                check,
            ) && ok)
                .then(|| (shapes::cloth(*counts, *spacing), Some(*spacing)))
        }
        ShapeDesc::Mesh { path, scale } => mesh_shape(&field, path, *scale, origin, check),
        ShapeDesc::Points(points) => {
            for (i, p) in points.iter().enumerate() {
                check.finite_vec(&format!("{field}[{i}]"), *p);
            }
            Some((
                ShapePoints {
                    positions: points.clone(),
                    ..ShapePoints::default()
                },
                None,
            ))
        }
    }
}

/// Whether a lattice or cloth of `total` points is neither empty (`empty` says which counts must
/// grow) nor more than a scene may have; records the problem otherwise.
fn point_count_fits(field: &str, total: u64, empty: &str, check: &mut Checker) -> bool {
    if total == 0 {
        check.fail(format!("{field}.counts"), format!("the body is empty: {empty}"));
        return false;
    }
    if total > MAX_SCENE_POINTS as u64 {
        check.fail(
            format!("{field}.counts"),
            format!("{total} points is more than the {MAX_SCENE_POINTS} a scene may have"),
        );
        return false;
    }
    true
}

fn sphere_shape(field: &str, radius: f32, spacing: f32, check: &mut Checker) -> Option<(ShapePoints, Option<f32>)> {
    if !(check.positive(&format!("{field}.radius"), radius) & check.positive(&format!("{field}.spacing"), spacing)) {
        return None;
    }
    if (radius / spacing) > 130.0 {
        check.fail(
            format!("{field}.spacing"),
            format!(
                "radius / spacing is {}; at most 130 is allowed (about 9,200,000 points)",
                radius / spacing
            ),
        );
        return None;
    }
    Some((shapes::sphere(radius, spacing), Some(spacing)))
}

fn mesh_shape(
    field: &str,
    path: &str,
    scale: f32,
    origin: &SceneOrigin,
    check: &mut Checker,
) -> Option<(ShapePoints, Option<f32>)> {
    if !check.positive(&format!("{field}.scale"), scale) {
        return None;
    }
    let text = match origin.read_asset(path) {
        Ok(text) => text,
        Err(reason) => {
            check.fail(
                format!("{field}.path"),
                format!("cannot read OBJ file `{path}`: {reason}"),
            );
            return None;
        }
    };
    match shapes::obj_mesh(&text, scale) {
        Ok(shape) => Some((shape, None)),
        Err(reason) => {
            check.fail(format!("{field}.path"), format!("`{path}`: {reason}"));
            None
        }
    }
}

/// Records every number of `desc` that is out of range.
fn check_body_numbers(label: &str, desc: &BodyDesc, check: &mut Checker) {
    check.finite_vec(&format!("{label}.position"), desc.position);
    check.finite_vec(&format!("{label}.velocity"), desc.velocity);
    check.positive(&format!("{label}.mass"), desc.mass);
    check.non_negative(&format!("{label}.stiffness"), desc.stiffness);
    check.non_negative(&format!("{label}.damping"), desc.damping);
    check.non_negative(&format!("{label}.friction"), desc.friction);
    if let Some(r) = desc.radius {
        // Zero is a bare point: it touches a box when its centre reaches the face.
        check.non_negative(&format!("{label}.radius"), r);
    }
    if let RestLengthDesc::Constant(r) = desc.rest_length {
        check.non_negative(&format!("{label}.rest_length"), r);
    }
    check.non_negative(&format!("{label}.air.drag"), desc.air.drag);
    check.non_negative(&format!("{label}.air.lift"), desc.air.lift);
    if let AttachmentDesc::Spring { stiffness, damping } = desc.attachment {
        check.positive(&format!("{label}.attachment.stiffness"), stiffness);
        check.non_negative(&format!("{label}.attachment.damping"), damping);
        if desc.attached_to.is_none() {
            check.fail(
                format!("{label}.attachment"),
                "a spring attachment needs a collider to hang from: name it with `attached_to`",
            );
        }
    }
}

/// The scene's wind, its problems noted in `check`.
fn build_wind(desc: &WindDesc, check: &mut Checker) -> Option<Wind> {
    let ok = check.finite_vec("wind.velocity", desc.velocity)
        & check.finite("wind.sway", desc.sway)
        & check.positive("wind.period", desc.period)
        & check.non_negative("wind.density", desc.density);
    if !(0.0..=1.0).contains(&desc.gust) {
        check.fail(
            "wind.gust",
            format!(
                "must be between 0 and 1 (a fraction of the mean speed), got {}",
                desc.gust
            ),
        );
        return None;
    }
    ok.then(|| Wind {
        velocity: desc.velocity,
        gust: desc.gust,
        sway: desc.sway.to_radians(),
        period: desc.period,
        density: desc.density,
    })
}

/// Which points are pinned: those `desc.pinned` names (a problem for each index out of range) and
/// those inside `desc.pinned_region`, given the points where the body is placed.
fn pinned_points(label: &str, desc: &BodyDesc, positions: &[Vec3], check: &mut Checker) -> Vec<bool> {
    let n = positions.len();
    let mut pinned = vec![false; n];
    for (k, &i) in desc.pinned.iter().enumerate() {
        if i as usize >= n {
            check.fail(
                format!("{label}.pinned[{k}]"),
                format!(
                    "point index {i} is out of range: the body has {n} points (0 to {})",
                    n - 1
                ),
            );
        } else {
            pinned[i as usize] = true;
        }
    }
    if let Some(region) = desc.pinned_region
        && check.finite_vec(&format!("{label}.pinned_region.min"), region.min)
            & check.finite_vec(&format!("{label}.pinned_region.max"), region.max)
    {
        for (i, world) in positions.iter().enumerate() {
            if world.cmpge(region.min).all() && world.cmple(region.max).all() {
                pinned[i] = true;
            }
        }
    }
    pinned
}

/// The shape's points placed (turned and moved); a problem if one is not finite there.
fn placed_positions(label: &str, positions: Vec<Vec3>, check: &mut Checker) -> Option<Vec<Vec3>> {
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        check.fail(
            format!("{label}.shape"),
            format!(
                "point {i} is not a finite number once placed ({}): the spacing, scale or position is too large",
                positions[i]
            ),
        );
        return None;
    }
    Some(positions)
}

/// The body's shared settings.
fn body_settings(desc: &BodyDesc, topology: Topology) -> BodySettings {
    BodySettings {
        stiffness: desc.stiffness,
        damping: desc.damping,
        friction: desc.friction,
        topology,
        rest_length: match desc.rest_length {
            RestLengthDesc::Initial => RestLength::Initial,
            RestLengthDesc::Constant(r) => RestLength::Constant(r),
        },
        collides_with_bodies: desc.collide_with_bodies,
        air: AirCoefficients {
            drag: desc.air.drag,
            lift: desc.air.lift,
        },
        // Set from the scene's layer names once every body is built.
        layers: CollisionLayers::ALL,
    }
}

fn build_body(
    index: usize,
    desc: &BodyDesc,
    origin: &SceneOrigin,
    check: &mut Checker,
    budget: &mut Budget,
) -> Option<BodyModel> {
    let label = body_label(index, desc);
    let before = check.problems.len();
    check_body_numbers(&label, desc, check);
    let (shape, spacing) = build_shape(&label, desc, origin, check)?;
    let n = shape.positions.len();
    if n == 0 {
        check.fail(format!("{label}.shape"), "the body is empty: its shape has no points");
        return None;
    }
    if n > budget.points {
        check.fail(
            format!("{label}.shape"),
            format!("its {n} points take the scene past the {MAX_SCENE_POINTS} points a scene may have"),
        );
        return None;
    }

    let topology = resolve_topology(&label, desc, &shape, spacing, check)?;
    let turn = build_rotation(&format!("{label}.rotation"), &desc.rotation, check);
    let placed: Vec<Vec3> = shape.positions.iter().map(|p| turn * *p + desc.position).collect();
    let pinned = pinned_points(&label, desc, &placed, check);
    if check.problems.len() > before {
        return None;
    }

    let positions = placed_positions(&label, placed, check)?;
    if let Err(problem) = check_spring_budget(&positions, &shape.triangles, &topology, budget.springs) {
        check.fail(format!("{label}.springs"), problem);
        return None;
    }
    let radius = desc
        .radius
        .unwrap_or_else(|| 0.5 * spacing.unwrap_or_else(|| typical_spacing(&positions)));
    let velocities = pinned
        .iter()
        .map(|&p| if p { Vec3::ZERO } else { desc.velocity })
        .collect();
    let settings = body_settings(desc, topology);
    let springs = build_springs(
        &positions,
        &shape.triangles,
        &settings.topology,
        settings.spring_rule(),
        None,
    );
    if springs.spring_count() > budget.springs {
        check.fail(
            format!("{label}.springs"),
            format!(
                "{} springs, more than the {} the scene has left of its {MAX_SCENE_SPRINGS}: make fewer springs per point",
                springs.spring_count(),
                budget.springs
            ),
        );
        return None;
    }
    budget.points -= n;
    budget.springs -= springs.spring_count();
    Some(BodyModel {
        name: desc.name.clone().unwrap_or_else(|| format!("body{index}")),
        settings,
        velocities,
        masses: vec![desc.mass; n],
        radii: vec![radius.max(1e-6); n],
        pinned,
        triangles: shape.triangles,
        surface: shape.surface,
        springs,
        positions,
    })
}

fn resolve_topology(
    label: &str,
    desc: &BodyDesc,
    shape: &ShapePoints,
    spacing: Option<f32>,
    check: &mut Checker,
) -> Option<Topology> {
    let n = shape.positions.len();
    let field = format!("{label}.springs");
    let springs = match &desc.springs {
        Some(s) => s.clone(),
        None if !shape.triangles.is_empty() => SpringsDesc::MeshEdges,
        None => match spacing {
            // The 26-neighbour lattice: face, edge and corner diagonals.
            Some(h) => SpringsDesc::FixedRadius { radius: 1.75 * h },
            None => {
                check.fail(field, "required for a body made from explicit points: choose MeshEdges, MeshBending, ClosestPoints, NearestNeighbours, FixedRadius, FixedNearest or Explicit");
                return None;
            }
        },
    };
    let check_k = |check: &mut Checker, k: i64| -> bool {
        if !(1..=MAX_K).contains(&k) {
            check.fail(format!("{field}.k"), format!("must be between 1 and {MAX_K}, got {k}"));
            false
        } else if k as usize > n - 1 {
            check.fail(format!("{field}.k"), format!("K = {k} is more than the body's points minus one ({}): a point cannot have more neighbours than there are other points", n - 1));
            false
        } else {
            true
        }
    };
    let topology = match springs {
        SpringsDesc::MeshEdges | SpringsDesc::MeshBending => {
            if shape.triangles.is_empty() {
                check.fail(
                    field,
                    "MeshEdges and MeshBending need a shape with triangles (Mesh or Cloth)",
                );
                return None;
            }
            if springs == SpringsDesc::MeshEdges {
                Topology::MeshEdges
            } else {
                Topology::MeshBending
            }
        }
        SpringsDesc::ClosestPoints { radius } => check
            .positive(&format!("{field}.radius"), radius)
            .then_some(Topology::ClosestPoints { radius })?,
        SpringsDesc::FixedRadius { radius } => check
            .positive(&format!("{field}.radius"), radius)
            .then_some(Topology::FixedRadius { radius })?,
        SpringsDesc::NearestNeighbours { k } => {
            check_k(check, k).then_some(Topology::NearestNeighbours { k: k as usize })?
        }
        SpringsDesc::FixedNearest { k } => check_k(check, k).then_some(Topology::FixedNearest { k: k as usize })?,
        SpringsDesc::Explicit(pairs) => {
            explicit_springs_fit(&field, &pairs, n, check).then_some(Topology::Explicit(pairs))?
        }
    };
    Some(topology)
}

/// Whether every explicit spring joins two different points of the body's `n`; records a
/// problem for each that does not.
fn explicit_springs_fit(field: &str, pairs: &[(u32, u32)], n: usize, check: &mut Checker) -> bool {
    let mut ok = true;
    for (k, &(a, b)) in pairs.iter().enumerate() {
        if a as usize >= n || b as usize >= n {
            check.fail(
                format!("{field}[{k}]"),
                format!(
                    "spring ({a}, {b}) refers to a point out of range: the body has {n} points (0 to {})",
                    n - 1
                ),
            );
            ok = false;
        } else if a == b {
            check.fail(
                format!("{field}[{k}]"),
                format!("spring ({a}, {b}) joins a point to itself"),
            );
            ok = false;
        }
    }
    ok
}

/// Refuses, before building it, a topology whose springs could not fit in what the scene has left
/// (`left`) or whose neighbour queries would cost far too much. The exact count is checked again
/// once the springs are built.
fn check_spring_budget(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    topology: &Topology,
    left: usize,
) -> Result<(), String> {
    let n = positions.len();
    let too_many = |what: String| {
        Err(format!(
            "{what}, more than the {left} springs the scene has left of its {MAX_SCENE_SPRINGS}: make fewer springs per point"
        ))
    };
    match topology {
        Topology::MeshEdges | Topology::MeshBending => {
            // At most three edges per triangle, and one bending spring per shared edge.
            let upper = triangles
                .len()
                .saturating_mul(if matches!(topology, Topology::MeshEdges) { 3 } else { 6 });
            if upper / 2 > left {
                too_many(format!("{} triangles make up to {upper} springs", triangles.len()))
            } else {
                Ok(())
            }
        }
        Topology::Explicit(pairs) if pairs.len() > left => too_many(format!("{} pairs are listed", pairs.len())),
        Topology::Explicit(_) => Ok(()),
        Topology::NearestNeighbours { k } | Topology::FixedNearest { k } => {
            // Symmetrised K-nearest graphs have between n·K/2 and n·K springs.
            let lower = n.saturating_mul(*k) / 2;
            if lower > left {
                too_many(format!("{n} points with K = {k} make at least {lower} springs"))
            } else {
                Ok(())
            }
        }
        Topology::ClosestPoints { radius } | Topology::FixedRadius { radius } => {
            if matches!(topology, Topology::ClosestPoints { .. }) && n.saturating_mul(MAX_RADIUS_NEIGHBOURS) / 2 > left
            {
                // Rebuilt every frame: a body that bunches up may reach the per-point cap anywhere.
                return too_many(format!(
                    "rebuilt every frame, {n} points may make up to {} springs ({MAX_RADIUS_NEIGHBOURS} per point)",
                    n.saturating_mul(MAX_RADIUS_NEIGHBOURS) / 2
                ));
            }
            let reach_limit = n.saturating_mul(MAX_RADIUS_REACH);
            let spring_limit = left.saturating_mul(2);
            match NeighbourQuery::count_in_radius_up_to(positions, *radius, reach_limit.min(spring_limit)) {
                Ok(_) => Ok(()),
                Err(_) if reach_limit <= spring_limit => Err(format!(
                    "radius {radius} m reaches more than {MAX_RADIUS_REACH} points from each point on average (each \
                     point keeps only its {MAX_RADIUS_NEIGHBOURS} nearest): use a smaller radius"
                )),
                Err(pairs) => too_many(format!("radius {radius} m joins more than {} pairs", pairs / 2)),
            }
        }
    }
}

/// Median distance from a point to its nearest neighbour: the default collision size for shapes
/// without a lattice spacing.
fn typical_spacing(positions: &[Vec3]) -> f32 {
    if positions.len() < 2 {
        return 0.05;
    }
    let query = NeighbourQuery::Nearest(1);
    let grid = query.build_grid(positions);
    let (mut out, mut scratch) = (Vec::new(), SearchScratch::default());
    let mut d: Vec<f32> = (0..positions.len())
        .map(|i| {
            query.picks(&grid, positions, i, 0.0, &mut out, &mut scratch);
            positions[i].distance(positions[out[0] as usize])
        })
        .filter(|d| *d > 0.0)
        .collect();
    if d.is_empty() {
        return 0.05;
    }
    d.sort_by(f32::total_cmp);
    d[d.len() / 2]
}

/// Largest stable step of semi-implicit Euler for `x'' = -ω² x - γ x'`: stable while
/// `ω² dt² + 2 γ dt ≤ 4`.
pub fn max_stable_step(omega_squared: f32, gamma: f32) -> f32 {
    if omega_squared <= 0.0 {
        return if gamma > 0.0 { 2.0 / gamma } else { f32::INFINITY };
    }
    (-gamma + (gamma * gamma + 4.0 * omega_squared).sqrt()) / omega_squared
}

/// Warns where the step is beyond the explicit integrator's stability bound. The fastest mode
/// of a point is bounded (Gershgorin) by `ω² ≤ 2 Σk / m` and its damping rate by
/// `γ ≤ 2 Σc / m + drag`.
fn stability_warnings(model: &SceneModel) -> Vec<SceneWarning> {
    let dt = model.step_time();
    let mut warnings = Vec::new();
    for (index, body) in model.bodies.iter().enumerate() {
        let g = &body.springs;
        let mut omega_sq: f32 = 0.0;
        let mut gamma: f32 = 0.0;
        for i in 0..body.point_count() {
            let row = g.springs_of(i);
            let k: f32 = row.iter().map(|l| l.stiffness).sum();
            omega_sq = omega_sq.max(2.0 * k / body.masses[i]);
            gamma = gamma.max(2.0 * body.settings.damping * row.len() as f32 / body.masses[i] + model.drag);
        }
        let limit = max_stable_step(omega_sq, gamma);
        if dt > limit {
            let needed = (model.frame_time / limit).ceil() as u64;
            warnings.push(SceneWarning {
                field: format!("bodies[{index}] \"{}\"", body.name),
                message: format!(
                    "the time step {dt:.3e} s is beyond the explicit integrator's stability bound {limit:.3e} s for its springs \
                     (stiffness {} N/m, damping {} N·s/m, mass {} kg per point); expect it to explode: use substeps >= {needed}, \
                     or lower the stiffness or damping",
                    body.settings.stiffness, body.settings.damping, body.masses[0]
                ),
            });
        }
    }
    warnings
}
